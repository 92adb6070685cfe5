"""The paper's figures: best-response curves, cost landscapes, one simulated closed-loop path.

Each draws a result it is given and computes nothing:

* :func:`plot_best_responses` — a :class:`nash.best_response.BestResponseCurves`
  (:func:`nash.best_response.best_response_curves`): both curves and the
  equilibria where they cross, against the edge of ``D``;
* :func:`plot_landscape` — a :class:`nash.analysis.CostLandscape`
  (:func:`nash.analysis.cost_landscape`): heat maps of both costs with the
  edge of ``D``;
* :func:`plot_trajectories` — a :class:`model.SimulationResult` with kept
  trajectories (``model.simulate(..., keep_trajectories=True)``): state,
  estimates, errors, transmissions, controls of one path.

Each takes ``ax`` (the axes to draw into; ``None`` for a new figure) and returns
the figure; :func:`nash.plot.save_figure` writes it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from model import OptionError

from .base import figure_axes

if TYPE_CHECKING:
    from model import SimulationResult

    from ..analysis import CostLandscape
    from ..best_response import BestResponseCurves

__all__ = [
    "TRAJECTORY_POINTS",
    "draw_edge",
    "plot_best_responses",
    "plot_landscape",
    "plot_trajectories",
    "trajectory_thin",
]

#: Fine steps of a path a trajectory figure needs at most: more blur into the width of the line.
TRAJECTORY_POINTS = 20_000
#: Share of the admissible costs the landscape's colours cover (from the 1st percentile up): the costs
#: blow up towards the edge of D, and the valley around the equilibrium must show.
LANDSCAPE_PERCENTILES = (1, 75)
#: Contour lines of a landscape panel.
LANDSCAPE_CONTOURS = 12
#: Share of a trajectory panel's data range added above it for the legend.
LEGEND_HEADROOM = 0.3


def trajectory_thin(horizon: float, h: float, substeps: int) -> int:
    """The ``thin`` of :func:`model.simulate` that keeps at most about :data:`TRAJECTORY_POINTS` fine steps.

    Parameters
    ----------
    horizon, h : float
        Simulated time and the scheduling step, seconds.
    substeps : int
        Fine steps per scheduling step.

    Returns
    -------
    int
    """
    return max(1, round(horizon / h) * substeps // TRAJECTORY_POINTS)


def draw_edge(ax: Any, p: np.ndarray, q: np.ndarray, rho: np.ndarray, inside: np.ndarray) -> None:
    """Draw the edge of D on the grid ``p × q`` (arrays ``[i, j]``) and hatch what lies outside it.

    The edge is the contour ``ρ = 1``, or above ``n = 8`` (``rho`` all NaN) the edge of ``inside``.

    Parameters
    ----------
    ax : matplotlib Axes
        Drawn into.
    p, q : ndarray
        The grid's axes.
    rho : ndarray
        ``ρ`` on the grid (NaN where not computed).
    inside : ndarray of bool
        Whether each point is admissible.
    """
    P, Q = np.meshgrid(p, q, indexing="ij")
    outside = ~inside
    if outside.any():
        ax.contourf(P, Q, outside.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        if np.isfinite(rho).any():
            ax.contour(P, Q, rho, levels=[1.0], colors="0.3", linewidths=1.0)
        else:
            ax.contour(P, Q, inside.astype(float), levels=[0.5], colors="0.3", linewidths=1.0)


def plot_best_responses(curves: BestResponseCurves, ax: Any = None, title: str | None = None) -> Any:
    """Both players' best-response curves, the certified equilibria where they cross, the edge of ``D``.

    Parameters
    ----------
    curves : BestResponseCurves
        From :func:`nash.best_response.best_response_curves`.
    ax : matplotlib Axes, optional
        Drawn into; a new figure (5 × 4.4 in) if not given.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from nash.best_response import best_response_curves       # doctest: +SKIP
    >>> fig = plot_best_responses(best_response_curves(game))     # doctest: +SKIP
    >>> save_figure(fig, "br.png")                                 # doctest: +SKIP
    """
    fig, (ax,), _ = figure_axes(ax, 1, 1, 5.0, 4.4)
    c1, c2 = curves.player1, curves.player2
    br1 = np.where(np.array(c1.kind) == "exists", c1.x, np.nan)
    br2 = np.where(np.array(c2.kind) == "exists", c2.x, np.nan)
    ax.plot(br1, c1.against, color="C0", lw=1.8, label=r"player 1: $p = \mathrm{BR}_1(q)$")
    ax.plot(c2.against, br2, color="C3", lw=1.8, ls="--", label=r"player 2: $q = \mathrm{BR}_2(p)$")
    e = curves.edge
    draw_edge(ax, e.p, e.q, e.rho, e.inside)
    for k, (p, q, _, _) in enumerate(curves.equilibria or ()):
        ax.plot(
            p, q, "ko", ms=7, mfc="gold", zorder=5, label=f"equilibrium ({p:.4f}, {q:.4f})" if k < 3 else None
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel(r"$p$: player 1's probability of not transmitting")
    ax.set_ylabel(r"$q$: player 2's probability of not transmitting")
    ax.set_title(title or "best responses (hatched: outside the admissible set)")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


def plot_landscape(landscape: CostLandscape, ax: Any = None, title: str | None = None) -> Any:
    """Heat maps of ``J1`` and ``J2`` over the box, the edge of ``D`` and the certified equilibria.

    Parameters
    ----------
    landscape : CostLandscape
        From :func:`nash.analysis.cost_landscape`.
    ax : sequence of two matplotlib Axes, optional
        The ``J1`` and ``J2`` panels; a new figure (9 × 4 in, side by side) if not given.
    title : str, optional
        The new figure's title (with ``ax`` given, the panels keep their own titles).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes, new = figure_axes(ax, 1, 2, 9.0, 4.0)
    g = landscape.grid
    P, Q = g.P, g.Q
    for a, J, name, goal in (
        (axes[0], g.J1, "J_1", "player 1 minimises"),
        (axes[1], g.J2, "J_2", "player 2 maximises"),
    ):
        Z = np.where(g.admissible, J, np.nan)
        finite = Z[np.isfinite(Z)]
        lo, hi = np.percentile(finite, LANDSCAPE_PERCENTILES) if finite.size else (0.0, 1.0)
        im = a.pcolormesh(P, Q, np.clip(Z, lo, hi), shading="auto", cmap="viridis")
        if hi > lo:
            a.contour(
                P,
                Q,
                Z,
                levels=np.linspace(lo, hi, LANDSCAPE_CONTOURS),
                colors="white",
                linewidths=0.4,
                alpha=0.7,
            )
        fig.colorbar(im, ax=a, label=f"${name}$ (colours up to its {LANDSCAPE_PERCENTILES[1]}th percentile)")
        draw_edge(a, g.p, g.q, g.rho, g.admissible)
        for p, q, _, _ in landscape.equilibria:
            a.plot(p, q, "ko", ms=6, mfc="gold")
        a.set_xlabel(r"$p$ (player 1 does not transmit)")
        a.set_ylabel(r"$q$ (player 2 does not transmit)")
        a.set_title(f"${name}(p, q)$: {goal}")
    if title and new:
        fig.suptitle(title)
    return fig


def plot_trajectories(
    result: SimulationResult, ax: Any = None, path_index: int = 0, title: str | None = None
) -> Any:
    """One simulated path: state and estimates, errors, transmissions, controls (first state component).

    Parameters
    ----------
    result : SimulationResult
        From ``model.simulate(..., keep_trajectories=True)``; its ``p``, ``q`` and ``h`` label the
        expected transmission rates.
    ax : sequence of four matplotlib Axes, optional
        The panels, top to bottom; a new figure (9 × 8 in, shared time axis) if not given.
    path_index : int
        Which kept path to draw.
    title : str, optional
        The new figure's title (default: the point simulated).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    OptionError
        ``result`` has no trajectories, or no path ``path_index``.
    """
    tr = result.trajectories
    if tr is None:
        raise OptionError("result has no trajectories to draw: simulate with keep_trajectories=True")
    kept = tr.x.shape[0]
    if (
        isinstance(path_index, bool)
        or not isinstance(path_index, (int, np.integer))
        or not 0 <= path_index < kept
    ):
        raise OptionError(
            f"path_index must be an integer in [0, {kept - 1}] (the kept paths), got {path_index!r}"
        )
    fig, axes, new = figure_axes(ax, 4, 1, 9.0, 8.0, sharex=True)
    i, h, p, q = int(path_index), result.h, result.p, result.q
    t = tr.t
    axes[0].plot(t, tr.x[i, :, 0], color="k", lw=0.8, label=r"state $x$")
    axes[0].plot(t, tr.xhat1[i, :, 0], color="C0", lw=0.6, label=r"$\hat x_1$ (player 1)")
    axes[0].plot(t, tr.xhat2[i, :, 0], color="C3", lw=0.6, label=r"$\hat x_2$ (player 2)")
    axes[0].set_ylabel("state")
    axes[1].plot(t, tr.e1[i, :, 0], color="C0", lw=0.6, label=r"$e_1 = x - \hat x_1$")
    axes[1].plot(t, tr.e2[i, :, 0], color="C3", lw=0.6, label=r"$e_2 = x - \hat x_2$")
    axes[1].set_ylabel("errors")
    # Over hundreds of seconds single transmissions (every h) blur into a band: show
    # them as counts per bin of 1 s (or h, if longer), beside the expected rates.
    width = max(1.0, h)
    per_bin = max(1, round(width / h))
    nb = len(tr.t_sched) // per_bin
    edges = np.arange(nb) * per_bin * h
    for sent, keep, colour, who, own in (
        (tr.transmit1[i], p, "C0", "player 1", "p"),
        (tr.transmit2[i], q, "C3", "player 2", "q"),
    ):
        counts = sent[: nb * per_bin].reshape(nb, per_bin).sum(axis=1) / width
        axes[2].step(edges, counts, where="post", color=colour, lw=0.6, label=who)
        axes[2].axhline((1 - keep) / h, color=colour, ls="--", lw=1.0, label=f"{who} expected, (1 - {own})/h")
    axes[2].set_ylabel(f"transmissions\nper second ({width:g} s bins)")
    axes[3].plot(t, tr.u1[i, :, 0], color="C0", lw=0.6, label=r"$u_1 = -K_1 \hat x_1$")
    axes[3].plot(t, tr.u2[i, :, 0], color="C3", lw=0.6, label=r"$u_2 = K_2 \hat x_2$")
    axes[3].set_ylabel("controls")
    axes[3].set_xlabel("time t [s]")
    for a in axes:
        # Headroom above the data, so that the legend sits in an empty band instead of on the traces.
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + LEGEND_HEADROOM * (hi - lo))
        a.legend(loc="upper right", fontsize=7, ncols=4)
        a.grid(True, alpha=0.3)
    if new:
        what = "" if tr.x.shape[2] == 1 else " (first state component)"
        fig.suptitle(title or f"closed loop at (p, q) = ({p:.4f}, {q:.4f}){what}")
    return fig
