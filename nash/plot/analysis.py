"""The analyses' figures (:mod:`nash.analysis`), each drawn from the analysis's results alone.

:func:`plot_efficiency` — an :class:`~nash.analysis.EfficiencyResult`: the cost
plane with the attainable set (its check grids), the Pareto frontier, the
equilibrium, the set that dominates it and the points chosen in it, and (with
an :class:`~nash.analysis.EfficiencySweep`) how the inefficiency moves with the
prices; :func:`plot_no_equilibrium` — a :class:`~nash.analysis.NoEquilibriumResult`:
both best-response curves with where they jump or stop existing, the smallest
pure ε-equilibrium and the mixed equilibrium of the finest grid;
:func:`plot_design` — a :class:`~nash.analysis.DesignResult`: the target, the
outer iterates and, with a :class:`~nash.analysis.ReachableRates`
(:func:`nash.analysis.reachable_rates`), the rates the prices can reach.

Each takes ``ax`` (the axes to draw into; ``None`` for a new figure) and returns
the figure; :func:`nash.plot.save_figure` writes it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..analysis import DesignResult, EfficiencyResult, EfficiencySweep, NoEquilibriumResult, ReachableRates
from .base import figure_axes
from .paper import draw_edge

__all__ = ["plot_design", "plot_efficiency", "plot_no_equilibrium"]

#: Margin around the points of interest of the cost plane, as a share of their spread.
PLANE_MARGIN = 0.3


def plot_efficiency(
    result: EfficiencyResult, sweep: EfficiencySweep | None = None, ax: Any = None, title: str | None = None
) -> Any:
    """The cost plane (``J1`` right is worse for player 1, ``J2`` up is better for player 2), and the sweep.

    Parameters
    ----------
    result : EfficiencyResult
        From :func:`nash.analysis.efficiency`; its check grids (``grid_costs``, ``zoom_costs``)
        are the attainable set drawn.
    sweep : EfficiencySweep, optional
        From :func:`nash.analysis.efficiency_sweep`: a second panel, gains and overpayment along it.
    ax : matplotlib Axes, or a sequence of two with a sweep, optional
        The cost plane (and the sweep's panel); a new figure (6.5 × 5 in, 11 × 5 with a sweep) if not given.
    title : str, optional
        The cost plane's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes, _ = figure_axes(ax, 1, 2 if sweep is not None else 1, 11.0 if sweep is not None else 6.5, 5.0)
    _draw_plane(axes[0], result, title)
    if sweep is not None:
        _draw_sweep(axes[1], sweep)
    return fig


def _draw_plane(ax: Any, result: EfficiencyResult, title: str | None) -> None:
    """The cost plane of :func:`plot_efficiency`."""
    # The costs blow up towards the edge of D: show the part of the plane around the equilibrium.
    pts = [(result.J1, result.J2)] + [
        (t.J1, t.J2) for t in (result.dominating, result.utilitarian, result.bargaining) if t is not None
    ]
    pts += [(f.J1, f.J2) for f in result.frontier]
    xs, ys = np.array([a for a, _ in pts]), np.array([b for _, b in pts])
    span = max(np.ptp(xs), np.ptp(ys), 0.05 * max(1.0, abs(result.J1)))
    xlim = (xs.min() - PLANE_MARGIN * span, xs.max() + PLANE_MARGIN * span)
    ylim = (ys.min() - PLANE_MARGIN * span, ys.max() + PLANE_MARGIN * span)
    grids = [g for g in (result.grid_costs, result.zoom_costs) if g is not None]
    if result.grid_costs is not None:
        g = result.grid_costs
        ax.scatter(
            g.J1[g.admissible],
            g.J2[g.admissible],
            s=3,
            color="0.8",
            label=f"attainable (J1, J2), {result.grid}x{result.grid} grid",
            zorder=1,
        )
    # Both check grids: the zoom sees a dominating set narrower than the box grid's spacing.
    with np.errstate(invalid="ignore"):
        dom = [g.admissible & (g.J1 <= result.J1) & (g.J2 >= result.J2) for g in grids]
    J1d = np.concatenate([g.J1[d] for g, d in zip(grids, dom)]) if grids else np.array([])
    J2d = np.concatenate([g.J2[d] for g, d in zip(grids, dom)]) if grids else np.array([])
    if J1d.size:
        ax.scatter(
            J1d,
            J2d,
            s=6,
            color="C2",
            alpha=0.6,
            zorder=2,
            label="check-grid points dominating the equilibrium (box and zoom grids)",
        )
    if result.frontier:
        ax.plot(
            [f.J1 for f in result.frontier],
            [f.J2 for f in result.frontier],
            "k-",
            lw=1.6,
            label="Pareto frontier (min J1 s.t. J2 >= t)",
            zorder=3,
        )
    ax.plot(
        result.J1,
        result.J2,
        "ko",
        ms=8,
        mfc="gold",
        zorder=5,
        label=f"equilibrium ({result.p:.3f}, {result.q:.3f})",
    )
    for t, mk, colour, name in (
        (result.dominating, "s", "C0", "common gain"),
        (result.utilitarian, "^", "C1", "total gain"),
        (result.bargaining, "*", "C3", "Nash bargaining"),
    ):
        if t is not None:
            ax.plot(
                t.J1,
                t.J2,
                mk,
                color=colour,
                ms=10 if mk == "*" else 7,
                zorder=6,
                label=f"{name} ({t.p:.3f}, {t.q:.3f}): gains {t.gain1:.3g}, {t.gain2:.3g}",
            )
    ax.axvline(result.J1, color="0.5", lw=0.6, ls=":")
    ax.axhline(result.J2, color="0.5", lw=0.6, ls=":")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("J1 (player 1 minimises)")
    ax.set_ylabel("J2 (player 2 maximises)")
    ax.set_title(title or "cost plane: better for both is up and to the left")
    ax.legend(fontsize=7, loc="upper left")  # above the frontier nothing is attainable: the corner is free
    ax.grid(True, alpha=0.3)


def _draw_sweep(ax2: Any, sweep: EfficiencySweep) -> None:
    """Gains and the overpayment ratio along a sweep of the prices (the second panel of :func:`plot_efficiency`)."""
    rows = [(f, r) for f, r in zip(sweep.factors, sweep.results) if isinstance(r, EfficiencyResult)]
    if rows:
        f = np.array([a for a, _ in rows])
        ax2.plot(f, [r.gain1 for _, r in rows], "o-", color="C0", label="common gain (each player)")
        tot = [r.utilitarian.gain1 + r.utilitarian.gain2 if r.utilitarian else 0.0 for _, r in rows]
        ax2.plot(f, tot, "^-", color="C1", label="total gain (bill saved)")
        ax2.set_xscale("log")
        ax2.set_xticks(f, [f"{v:g}" for v in f])
        ax2.minorticks_off()
        ax2.set_xlabel("factor on all four prices lambda")
        ax2.set_ylabel("gain over the equilibrium")
        ax3 = ax2.twinx()
        ratio = [r.overpayment if math.isfinite(r.overpayment) else np.nan for _, r in rows]
        ax3.plot(f, ratio, "s--", color="C3", label="overpayment ratio (right axis)")
        ax3.set_ylabel("bill at equilibrium / smallest bill dominating it")
        h1, l1 = ax2.get_legend_handles_labels()
        h2, l2 = ax3.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
    missing = [f"{a:g}" for a, r in zip(sweep.factors, sweep.results) if not isinstance(r, EfficiencyResult)]
    ax2.set_title(
        "inefficiency along a sweep of the prices"
        + (f" (no equilibrium at x{', x'.join(missing)})" if missing else "")
    )
    ax2.grid(True, alpha=0.3)


def plot_no_equilibrium(result: NoEquilibriumResult, ax: Any = None, title: str | None = None) -> Any:
    """Both best-response curves, their jumps, the ε-equilibrium and the grid's mixed equilibrium.

    Parameters
    ----------
    result : NoEquilibriumResult
        From :func:`nash.analysis.no_equilibrium`; its ``edge`` (when there) is hatched outside ``D``.
    ax : matplotlib Axes, optional
        Drawn into; a new figure (6.5 × 5.6 in) if not given.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax,), _ = figure_axes(ax, 1, 1, 6.5, 5.6)
    if result.edge is not None:
        e = result.edge
        draw_edge(ax, e.p, e.q, e.rho, e.inside)
    for c in result.curves:
        kinds = np.array(c.kind)
        exists = kinds == "exists"
        unb = kinds == "unbounded"
        x = np.where(exists, c.x, np.nan)
        if c.player == 1:
            ax.plot(x, c.against, "-", color="C0", lw=1.8, label="player 1: p = BR1(q)")
            if unb.any():
                ax.plot(
                    c.x[unb],
                    c.against[unb],
                    "x",
                    color="C0",
                    ms=4,
                    label="player 1: no BR, unbounded at the edge",
                )
        else:
            ax.plot(c.against, x, ".", color="C3", ms=3, label="player 2: q = BR2(p)")
            if unb.any():
                ax.plot(
                    c.against[unb],
                    c.x[unb],
                    "x",
                    color="C3",
                    ms=4,
                    label="player 2: no BR (objective unbounded at this edge of D)",
                )
    for e in result.events:
        if e.player == 2:
            ax.axvline(e.at, color="C3", ls="--", lw=0.8)
        else:
            ax.axhline(e.at, color="C0", ls="--", lw=0.8)
    eps = result.epsilon
    if eps is not None:
        ax.plot(
            eps.p, eps.q, "k*", ms=12, mfc="gold", zorder=6, label=f"smallest pure eps = {eps.epsilon:.3g}"
        )
    for p, q, _ in result.rejected:
        ax.plot(p, q, "kx", ms=9, mew=2, label="KKT point set aside")
    solved = [m for m in result.mixed if not m.degenerate]
    if solved:
        m = solved[-1]
        s1, s2 = m.support(1), m.support(2)
        for pv, w1 in s1:
            for qv, w2 in s2:
                ax.scatter(pv, qv, s=20 + 400 * w1 * w2, facecolors="none", edgecolors="C2", zorder=5)
        ax.scatter(
            [],
            [],
            s=60,
            facecolors="none",
            edgecolors="C2",
            label=f"mixed equilibrium, {m.points}x{m.points} grid (area ~ weight)",
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("p: player 1's probability of not transmitting")
    ax.set_ylabel("q: player 2's probability of not transmitting")
    ax.set_title(title or "no pure equilibrium: the best responses never meet (hatched: outside D)")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(True, alpha=0.3)
    return fig


def plot_design(
    result: DesignResult, reach: ReachableRates | None = None, ax: Any = None, title: str | None = None
) -> Any:
    """The target, the outer iterates, the designed point and (given) the rates a grid of prices reaches.

    Parameters
    ----------
    result : DesignResult
        From :func:`nash.analysis.design`.
    reach : ReachableRates, optional
        From :func:`nash.analysis.reachable_rates`, usually over the bounds the design used
        (``result.bounds``); coloured by the first free price.
    ax : matplotlib Axes, optional
        Drawn into; a new figure (6.5 × 5.6 in) if not given.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax,), _ = figure_axes(ax, 1, 1, 6.5, 5.6)
    if reach is not None and len(reach):
        r = np.array(reach.rates)
        c = np.log10([v[0] for v in reach.prices])
        lo, hi = reach.bounds
        sc = ax.scatter(
            r[:, 0],
            r[:, 1],
            c=c,
            s=14,
            cmap="viridis",
            label=f"equilibrium rates, {', '.join(reach.free)} on a log grid [{lo:g}, {hi:g}]",
        )
        fig.colorbar(sc, ax=ax, label=f"log10 {reach.free[0]}")
    if result.path:
        rp = np.array([b for _, b in result.path])
        ax.plot(
            rp[:, 0],
            rp[:, 1],
            "-",
            color="0.4",
            lw=0.8,
            marker=".",
            ms=3,
            label="outer iterates (inner solves)",
        )
    ax.plot(*result.target, "r+", ms=14, mew=2, label=f"target ({result.target[0]:g}, {result.target[1]:g})")
    if result.certified:
        ax.plot(*result.rates, "ko", ms=7, mfc="gold", label="designed equilibrium (re-solved, certified)")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("player 1's transmission rate 1 - p*")
    ax.set_ylabel("player 2's transmission rate 1 - q*")
    ax.set_title(title or ("design: target reached" if result.reached else "design: target NOT reachable"))
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, alpha=0.3)
    return fig
