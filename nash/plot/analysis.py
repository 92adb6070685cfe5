"""The analyses' figures (:mod:`nash.analysis`).

:func:`plot_efficiency` — the cost plane with the attainable set, the Pareto
frontier, the equilibrium, the set that dominates it and the points chosen in
it, and (with a sweep) how the inefficiency moves with the prices;
:func:`plot_no_equilibrium` — both best-response curves with where they jump
or stop existing, the smallest pure ε-equilibrium and the mixed equilibrium
of the finest grid; :func:`plot_design` — the rates the prices can reach, the
target and the outer iterates (the rates from
:func:`nash.analysis.design.reachable_rates`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from model import Game

from ..analysis import DesignResult, EfficiencyResult, EfficiencySweep, NoEquilibriumResult, cost_grid
from ..analysis.design import reachable_rates
from ..output import check_output_path
from .base import new_figure, save_figure

__all__ = ["plot_design", "plot_efficiency", "plot_no_equilibrium"]


def plot_efficiency(game: Game, result: EfficiencyResult, path: str | os.PathLike,
                    sweep: EfficiencySweep | None = None, title: str | None = None) -> Path:
    """The cost plane (``J1`` right is worse for player 1, ``J2`` up is better for player 2), and the sweep."""
    path = check_output_path(path, "plot file", plot=True)
    g = cost_grid(game, result.grid)
    fig = new_figure(11.0 if sweep is not None else 6.5, 5.0)
    ax = fig.add_subplot(1, 2 if sweep is not None else 1, 1)
    ok = g.admissible
    J1, J2 = g.J1[ok], g.J2[ok]
    # The costs blow up towards the edge of D: show the part of the plane around the equilibrium.
    pts = [(result.J1, result.J2)] + [(t.J1, t.J2) for t in (result.dominating, result.utilitarian,
                                                              result.bargaining) if t is not None]
    pts += [(f.J1, f.J2) for f in result.frontier]
    xs, ys = np.array([a for a, _ in pts]), np.array([b for _, b in pts])
    span = max(np.ptp(xs), np.ptp(ys), 0.05 * max(1.0, abs(result.J1)))
    xlim = (xs.min() - 0.3 * span, xs.max() + 0.3 * span)
    ylim = (ys.min() - 0.3 * span, ys.max() + 0.3 * span)
    ax.scatter(J1, J2, s=3, color="0.8", label=f"attainable (J1, J2), {result.grid}x{result.grid} grid", zorder=1)
    with np.errstate(invalid="ignore"):
        dom = ok & (g.J1 <= result.J1) & (g.J2 >= result.J2)
    # The zoom grid around the equilibrium and the points found (it sees a set narrower than the box grid's spacing).
    p0, p1, q0, q1 = result.zoom
    z = cost_grid(game, p=np.linspace(p0, p1, result.grid), q=np.linspace(q0, q1, result.grid))
    with np.errstate(invalid="ignore"):
        zdom = z.admissible & (z.J1 <= result.J1) & (z.J2 >= result.J2)
    J1d = np.concatenate([g.J1[dom], z.J1[zdom]])
    J2d = np.concatenate([g.J2[dom], z.J2[zdom]])
    if J1d.size:
        ax.scatter(J1d, J2d, s=6, color="C2", alpha=0.6, zorder=2,
                   label="check-grid points dominating the equilibrium (box and zoom grids)")
    if result.frontier:
        ax.plot([f.J1 for f in result.frontier], [f.J2 for f in result.frontier], "k-", lw=1.6,
                label="Pareto frontier (min J1 s.t. J2 >= t)", zorder=3)
    ax.plot(result.J1, result.J2, "ko", ms=8, mfc="gold", zorder=5,
            label=f"equilibrium ({result.p:.3f}, {result.q:.3f})")
    for t, mk, colour, name in ((result.dominating, "s", "C0", "common gain"),
                                (result.utilitarian, "^", "C1", "total gain"),
                                (result.bargaining, "*", "C3", "Nash bargaining")):
        if t is not None:
            ax.plot(t.J1, t.J2, mk, color=colour, ms=10 if mk == "*" else 7, zorder=6,
                    label=f"{name} ({t.p:.3f}, {t.q:.3f}): gains {t.gain1:.3g}, {t.gain2:.3g}")
    ax.axvline(result.J1, color="0.5", lw=0.6, ls=":")
    ax.axhline(result.J2, color="0.5", lw=0.6, ls=":")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("J1 (player 1 minimises)")
    ax.set_ylabel("J2 (player 2 maximises)")
    ax.set_title(title or "cost plane: better for both is up and to the left")
    ax.legend(fontsize=7, loc="upper left")  # above the frontier nothing is attainable: the corner is free
    ax.grid(True, alpha=0.3)
    if sweep is not None:
        ax2 = fig.add_subplot(1, 2, 2)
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
        ax2.set_title("inefficiency along a sweep of the prices"
                      + (f" (no equilibrium at x{', x'.join(missing)})" if missing else ""))
        ax2.grid(True, alpha=0.3)
    save_figure(fig, path)
    return path


def plot_no_equilibrium(game: Game, result: NoEquilibriumResult, path: str | os.PathLike,
                        title: str | None = None) -> Path:
    """Both best-response curves, their jumps, the ε-equilibrium and the grid's mixed equilibrium."""
    path = check_output_path(path, "plot file", plot=True)
    fig = new_figure(6.5, 5.6)
    ax = fig.add_subplot()
    g = cost_grid(game, 121)
    P, Q = np.meshgrid(g.p, g.q, indexing="ij")
    if (~g.admissible).any():
        ax.contourf(P, Q, (~g.admissible).astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        if np.isfinite(g.rho).any():
            ax.contour(P, Q, g.rho, levels=[1.0], colors="0.3", linewidths=1.0)
        else:                                   # above n = 8 the grid has the verdict, not ρ
            ax.contour(P, Q, g.admissible.astype(float), levels=[0.5], colors="0.3", linewidths=1.0)
    for c in result.curves:
        kinds = np.array(c.kind)
        exists = kinds == "exists"
        unb = kinds == "unbounded"
        x = np.where(exists, c.x, np.nan)
        if c.player == 1:
            ax.plot(x, c.against, "-", color="C0", lw=1.8, label="player 1: p = BR1(q)")
            if unb.any():
                ax.plot(c.x[unb], c.against[unb], "x", color="C0", ms=4, label="player 1: no BR, unbounded at the edge")
        else:
            ax.plot(c.against, x, ".", color="C3", ms=3, label="player 2: q = BR2(p)")
            if unb.any():
                ax.plot(c.against[unb], c.x[unb], "x", color="C3", ms=4,
                        label="player 2: no BR (objective unbounded at this edge of D)")
    for e in result.events:
        if e.player == 2:
            ax.axvline(e.at, color="C3", ls="--", lw=0.8)
        else:
            ax.axhline(e.at, color="C0", ls="--", lw=0.8)
    eps = result.epsilon
    if eps is not None:
        ax.plot(eps.p, eps.q, "k*", ms=12, mfc="gold", zorder=6, label=f"smallest pure eps = {eps.epsilon:.3g}")
    for p, q, _ in result.rejected:
        ax.plot(p, q, "kx", ms=9, mew=2, label="KKT point set aside")
    solved = [m for m in result.mixed if not m.degenerate]
    if solved:
        m = solved[-1]
        s1, s2 = m.support(1), m.support(2)
        for pv, w1 in s1:
            for qv, w2 in s2:
                ax.scatter(pv, qv, s=20 + 400 * w1 * w2, facecolors="none", edgecolors="C2", zorder=5)
        ax.scatter([], [], s=60, facecolors="none", edgecolors="C2",
                   label=f"mixed equilibrium, {m.points}x{m.points} grid (area ~ weight)")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("p: player 1's probability of not transmitting")
    ax.set_ylabel("q: player 2's probability of not transmitting")
    ax.set_title(title or "no pure equilibrium: the best responses never meet (hatched: outside D)")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(True, alpha=0.3)
    save_figure(fig, path)
    return path


def plot_design(game: Game, result: DesignResult, path: str | os.PathLike, bounds: tuple[float, float] | None = None,
                points: int = 12, title: str | None = None) -> Path:
    """The rates a grid of prices reaches, the target, the outer iterates and the designed point.

    The grid spans ``bounds``, by default the bounds the design itself used (``result.bounds``).
    """
    path = check_output_path(path, "plot file", plot=True)
    bounds = tuple(result.bounds) if bounds is None else bounds
    reach = reachable_rates(game, result.free, bounds, points)
    fig = new_figure(6.5, 5.6)
    ax = fig.add_subplot()
    if reach:
        r = np.array([b for _, b in reach])
        c = np.log10([a[0] for a, _ in reach])
        sc = ax.scatter(r[:, 0], r[:, 1], c=c, s=14, cmap="viridis",
                        label=f"equilibrium rates, {result.free[0]}"
                              + (f", {result.free[1]}" if len(result.free) > 1 else "")
                              + f" on a log grid [{bounds[0]:g}, {bounds[1]:g}]")
        fig.colorbar(sc, ax=ax, label=f"log10 {result.free[0]}")
    if result.path:
        rp = np.array([b for _, b in result.path])
        ax.plot(rp[:, 0], rp[:, 1], "-", color="0.4", lw=0.8, marker=".", ms=3, label="outer iterates (inner solves)")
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
    save_figure(fig, path)
    return path
