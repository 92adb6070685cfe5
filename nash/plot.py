"""Figures, drawn with matplotlib on an Agg canvas (no window ever opens).

:func:`draw_comparison` and :func:`plot_comparison` draw a solver comparison
(:func:`nash.compare_solvers`): accuracy against time, one labelled marker per
row.  The paper's figures: :func:`plot_best_responses` (both best-response
curves and the equilibria where they cross), :func:`plot_trajectories` (one
simulated path: state, estimates, errors, transmissions, controls) and
:func:`plot_landscape` (heat maps of both costs with the edge of the
admissible set); and from a sweep's CSV, :func:`plot_surface` (``p*`` and
``q*`` over two swept parameters).  Every file is written through :func:`save_figure`, whose failures are
:class:`nash.output.OutputError` naming the path.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from model import Game, InadmissibleError, OptionError, cost_model, discretize, simulate, spectral_radii

from .best_response import best_response
from .compare import COMPARE_METHODS, CompareResult
from .equilibrium import solve
from .output import OutputError, check_output_path
from .sweeps import SweepFileError, read_rows

__all__ = ["ERROR_FLOOR", "best_response_curves", "draw_comparison", "plot_best_responses", "plot_comparison",
           "plot_landscape", "plot_surface", "plot_trajectories", "save_figure"]

#: Errors below this (zero for the reference's own row) are drawn at it on log axes.
ERROR_FLOOR = 1e-16
#: Resolution of every written figure (sizes are in inches, chosen for a page).
FIGURE_DPI = 110


def save_figure(fig: Any, path: str | os.PathLike) -> None:
    """``fig.savefig(path)``, with failures as :class:`OutputError` naming the path."""
    try:
        fig.savefig(path, dpi=FIGURE_DPI)
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise OutputError(f"cannot write the plot file {str(path)!r}: {reason}") from None


def draw_comparison(result: CompareResult, ax: Any, floor: float = ERROR_FLOOR) -> list[str]:
    """Draw accuracy against time on the matplotlib Axes ``ax``.

    ``error`` (log) over median ``wall_time_s`` (log), one labelled marker
    per row: colour by method, marker by backend, hollow when the point is
    not certified.  An error below ``floor`` (zero for the reference's own
    row) is drawn at ``floor``.

    Returns
    -------
    list of str
        The rows left out (no point, no error or no time), as labels.
    """
    markers: dict[str, str] = {}
    colours = {m: f"C{k}" for k, m in enumerate(COMPARE_METHODS)}
    used: dict[str, str] = {}
    left_out = []
    for r in result.rows:
        if not (math.isfinite(r.error) and math.isfinite(r.wall_time_s) and r.wall_time_s > 0):
            left_out.append(f"{r.method} ({r.backend})")
            continue
        mk = markers.setdefault(r.backend, "osD^vP*X"[len(markers) % 8])
        colour = used.setdefault(r.method, colours.get(r.method, "k"))
        y = max(r.error, floor)
        ax.scatter(r.wall_time_s, y, marker=mk, s=45, edgecolors=colour,
                   facecolors=colour if r.certified else "none")
        short = "ex" if r.truncation is None else str(r.truncation)
        ax.annotate(f"{r.method}/{short}", (r.wall_time_s, y), textcoords="offset points",
                    xytext=(4, 3), fontsize=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"median wall time over {result.repeat} repeat(s) [s] (build excluded)")
    ax.set_ylabel(f"error: max-norm distance to the reference (floor {floor:g})")
    title = "accuracy against time"
    if result.game:
        title += f": {Path(result.game).name}"
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker="o", color=c, label=m) for m, c in used.items()]
    handles += [Line2D([], [], ls="", marker=mk, color="k", label=f"{b} ({'ex' if b == 'exact' else b[10:]})")
                for b, mk in markers.items()]
    if handles:
        ax.legend(handles=handles, title="method / Sigma (label)\nhollow: not certified", fontsize=6,
                  title_fontsize=6, loc="best", ncols=2)
    return left_out

def plot_comparison(result: CompareResult, path: str | os.PathLike) -> Path:
    """Write :func:`draw_comparison`'s figure to ``path`` (format from the suffix, default PNG).

    Drawn on an Agg canvas without pyplot, so no window ever opens.

    Raises
    ------
    OutputError
        Unsupported file type or the file cannot be written (the message
        names the path).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = check_output_path(path, "plot file", plot=True)
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    left_out = draw_comparison(result, fig.add_subplot())
    if left_out:
        fig.text(0.01, 0.005, "not shown (no point or no time): " + ", ".join(left_out), fontsize=7)
    save_figure(fig, path)
    return path


# ----------------------------------------------------------------------------- the paper's figures


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _certified(game: Game) -> list[tuple[float, float]]:
    return [(e.p, e.q) for e in solve(game).equilibria if e.certified]


def best_response_curves(game: Game, points: int = 101) -> dict[str, np.ndarray]:
    """Both players' global best responses on a grid of the opponent's probability.

    Returns arrays ``q``, ``br1`` (player 1's ``p`` against each ``q``), ``p``,
    ``br2`` (player 2's ``q`` against each ``p``); NaN where no best response
    exists (the objective improves towards the edge of ``D``, or nothing is
    admissible).
    """
    ys = np.linspace(0.0, 1.0, points)
    br1 = np.array([_br(game, 1, y) for y in ys])
    br2 = np.array([_br(game, 2, y) for y in ys])
    return {"q": ys, "br1": br1, "p": ys, "br2": br2}


def _br(game: Game, player: int, y: float) -> float:
    r = best_response(game, player, float(y), "newton")
    return r.x if r.success else math.nan


def _admissible_boundary(ax: Any, game: Game, points: int = 121) -> None:
    """Draw the edge of D (rho = 1) and hatch the part of the box outside it."""
    em = discretize(game)
    g = np.linspace(0.0, 1.0, points)
    P, Q = np.meshgrid(g, g, indexing="xy")
    rho = spectral_radii(em, P.ravel(), Q.ravel()).reshape(P.shape)
    if (rho >= 1.0).any():
        ax.contourf(P, Q, (rho >= 1.0).astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        ax.contour(P, Q, rho, levels=[1.0], colors="0.3", linewidths=1.0)


def plot_best_responses(game: Game, path: str | os.PathLike, points: int = 101, title: str | None = None) -> Path:
    """Best-response curves of both players with the certified equilibria where they cross."""
    path = check_output_path(path, "plot file", plot=True)
    curves = best_response_curves(game, points)
    fig = _figure(5.0, 4.4)
    ax = fig.add_subplot()
    ax.plot(curves["br1"], curves["q"], color="C0", lw=1.8, label=r"player 1: $p = \mathrm{BR}_1(q)$")
    ax.plot(curves["p"], curves["br2"], color="C3", lw=1.8, ls="--", label=r"player 2: $q = \mathrm{BR}_2(p)$")
    _admissible_boundary(ax, game)
    for k, (p, q) in enumerate(_certified(game)):
        ax.plot(p, q, "ko", ms=7, mfc="gold", zorder=5,
                label=f"equilibrium ({p:.4f}, {q:.4f})" if k < 3 else None)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel(r"$p$: player 1's probability of not transmitting")
    ax.set_ylabel(r"$q$: player 2's probability of not transmitting")
    ax.set_title(title or "best responses (hatched: outside the admissible set)")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(True, alpha=0.3)
    save_figure(fig, path)
    return path


def plot_landscape(game: Game, path: str | os.PathLike, points: int = 101, title: str | None = None) -> Path:
    """Heat maps of ``J1`` and ``J2`` over the box, the edge of ``D`` and the equilibria."""
    path = check_output_path(path, "plot file", plot=True)
    cm = cost_model(game)
    g = np.linspace(0.0, 1.0, points)
    P, Q = np.meshgrid(g, g, indexing="xy")
    rho = spectral_radii(cm.error_model, P.ravel(), Q.ravel()).reshape(P.shape)
    J1 = np.array(cm.J1.map(P.size)(P.ravel()[None, :], Q.ravel()[None, :], cm.theta)).reshape(P.shape)
    J2 = np.array(cm.J2.map(P.size)(P.ravel()[None, :], Q.ravel()[None, :], cm.theta)).reshape(P.shape)
    eqs = _certified(game)
    fig = _figure(9.0, 4.0)
    for k, (J, name, goal) in enumerate(((J1, "J_1", "player 1 minimises"), (J2, "J_2", "player 2 maximises"))):
        ax = fig.add_subplot(1, 2, k + 1)
        Z = np.where(rho < 1.0, J, np.nan)
        finite = Z[np.isfinite(Z)]
        # The costs blow up towards the edge of D; the colours cover the lower 75 % of the
        # values so that the valley around the equilibrium shows, and contours follow it.
        lo, hi = (np.percentile(finite, [1, 75]) if finite.size else (0.0, 1.0))
        im = ax.pcolormesh(P, Q, np.clip(Z, lo, hi), shading="auto", cmap="viridis")
        ax.contour(P, Q, Z, levels=np.linspace(lo, hi, 12), colors="white", linewidths=0.4, alpha=0.7)
        fig.colorbar(im, ax=ax, label=f"${name}$ (colours up to its 75th percentile)")
        _admissible_boundary(ax, game)
        for p, q in eqs:
            ax.plot(p, q, "ko", ms=6, mfc="gold")
        ax.set_xlabel(r"$p$ (player 1 does not transmit)")
        ax.set_ylabel(r"$q$ (player 2 does not transmit)")
        ax.set_title(f"${name}(p, q)$: {goal}")
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    return path


def plot_trajectories(game: Game, path: str | os.PathLike, p: float | None = None, q: float | None = None,
                      horizon: float = 500.0, seed: int = 0, title: str | None = None,
                      progress: bool | None = None) -> Path:
    """One simulated path: state and estimates, errors, transmissions, controls (first state component)."""
    path = check_output_path(path, "plot file", plot=True)
    if p is None or q is None:
        eqs = _certified(game)
        if not eqs:
            raise InadmissibleError("no certified equilibrium to simulate at: give p and q")
        p, q = eqs[0]
    steps = round(horizon / game.h)
    thin = max(1, steps * 4 // 20_000)
    tr = simulate(game, p, q, horizon=horizon, paths=1, substeps=4, seed=seed, keep_trajectories=True,
                  thin=thin, burn_in=0.0, progress=progress).trajectories
    fig = _figure(9.0, 8.0)
    axes = fig.subplots(4, 1, sharex=True)
    t = tr.t
    axes[0].plot(t, tr.x[0, :, 0], color="k", lw=0.8, label=r"state $x$")
    axes[0].plot(t, tr.xhat1[0, :, 0], color="C0", lw=0.6, label=r"$\hat x_1$ (player 1)")
    axes[0].plot(t, tr.xhat2[0, :, 0], color="C3", lw=0.6, label=r"$\hat x_2$ (player 2)")
    axes[0].set_ylabel("state")
    axes[1].plot(t, tr.e1[0, :, 0], color="C0", lw=0.6, label=r"$e_1 = x - \hat x_1$")
    axes[1].plot(t, tr.e2[0, :, 0], color="C3", lw=0.6, label=r"$e_2 = x - \hat x_2$")
    axes[1].set_ylabel("errors")
    # Over hundreds of seconds single transmissions (every h) blur into a band: show
    # them as counts per bin of 1 s (or h, if longer), beside the expected rates.
    width = max(1.0, game.h)
    per_bin = max(1, round(width / game.h))
    nb = len(tr.t_sched) // per_bin
    edges = np.arange(nb) * per_bin * game.h
    for sent, keep, colour, who in ((tr.transmit1[0], p, "C0", "player 1"), (tr.transmit2[0], q, "C3", "player 2")):
        counts = sent[: nb * per_bin].reshape(nb, per_bin).sum(axis=1) / width
        axes[2].step(edges, counts, where="post", color=colour, lw=0.6, label=f"{who}")
        axes[2].axhline((1 - keep) / game.h, color=colour, ls="--", lw=1.0,
                        label=f"{who} expected, (1 - {'p' if who == 'player 1' else 'q'})/h")
    axes[2].set_ylabel(f"transmissions\nper second ({width:g} s bins)")
    axes[3].plot(t, tr.u1[0, :, 0], color="C0", lw=0.6, label=r"$u_1 = -K_1 \hat x_1$")
    axes[3].plot(t, tr.u2[0, :, 0], color="C3", lw=0.6, label=r"$u_2 = K_2 \hat x_2$")
    axes[3].set_ylabel("controls")
    axes[3].set_xlabel("time t [s]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=7, ncols=4)
        ax.grid(True, alpha=0.3)
    what = "" if game.n == 1 else " (first state component)"
    fig.suptitle(title or f"closed loop at (p, q) = ({p:.4f}, {q:.4f}){what}")
    save_figure(fig, path)
    return path


# ----------------------------------------------------------------------------- sweeps

SURFACE_STYLES = ("surface", "heatmap")


def plot_surface(sweep_csv: str | os.PathLike, path: str | os.PathLike, style: str = "surface") -> Path:
    """``p*`` and ``q*`` over the swept parameters of a sweep CSV (:func:`nash.sweep`), as in the paper.

    Two swept parameters give two surfaces (or heat maps) over their grid;
    one gives two curves.  Each point shows its first equilibrium (the
    smallest ``p*``, ``k = 0``); points with more than one equilibrium are
    marked, and points with none or that failed are left blank.

    Raises
    ------
    SweepFileError
        Not a sweep CSV, or no point with an equilibrium.
    OptionError
        Three or more swept parameters, or an unknown ``style``.
    OutputError
        The image cannot be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure


    if style not in SURFACE_STYLES:
        raise OptionError(f"style must be one of {list(SURFACE_STYLES)}, got {style!r}")
    path = check_output_path(path, "plot file", plot=True)
    names, rows = read_rows(sweep_csv)
    if len(names) not in (1, 2):
        raise OptionError(f"a surface needs one or two swept parameters; {sweep_csv} sweeps {len(names)} "
                          f"({', '.join(names)})")
    first = [r for r in rows if r["k"] == 0]
    if not any(math.isfinite(r["p"]) for r in first):
        raise SweepFileError(f"{sweep_csv} has no point with a certified equilibrium to draw")
    axes_values = [sorted({r[n] for r in first}) for n in names]
    title = f"equilibrium over {' and '.join(names)}: {Path(sweep_csv).name}"
    fig = Figure(figsize=(10.0, 4.3), layout="constrained")
    FigureCanvasAgg(fig)
    if len(names) == 1:
        x = np.array(axes_values[0])
        by = {r[names[0]]: r for r in first}
        ax = fig.add_subplot()
        for key, label in (("p", "p* (player 1 does not transmit)"), ("q", "q* (player 2 does not transmit)")):
            ax.plot(x, [by[v][key] for v in x], marker=".", label=label)
        multi = [v for v in x if by[v]["n_equilibria"] > 1]
        if multi:
            ax.plot(multi, [by[v]["p"] for v in multi], "kx", label="more than one equilibrium")
        ax.set_xlabel(names[0])
        ax.set_ylabel("probability of not transmitting")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        fig.suptitle(title, fontsize=10)
        save_figure(fig, path)
        return path
    xs, ys = (np.array(v) for v in axes_values)
    grids = {key: np.full((len(ys), len(xs)), np.nan) for key in ("p", "q", "n")}
    ix, iy = {v: i for i, v in enumerate(xs)}, {v: i for i, v in enumerate(ys)}
    for r in first:
        i, j = iy[r[names[1]]], ix[r[names[0]]]
        grids["p"][i, j], grids["q"][i, j], grids["n"][i, j] = r["p"], r["q"], r["n_equilibria"]
    X, Y = np.meshgrid(xs, ys)
    for k, (key, label) in enumerate((("p", "p*"), ("q", "q*"))):
        Z = grids[key]
        if style == "surface":
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            ax.plot_surface(X, Y, np.ma.masked_invalid(Z), cmap="viridis", linewidth=0.2, edgecolor="k",
                            antialiased=True)
            ax.set_zlabel(label)
            ax.view_init(elev=25, azim=-130)
        else:
            ax = fig.add_subplot(1, 2, k + 1)
            mesh = ax.pcolormesh(X, Y, Z, cmap="viridis", shading="nearest")
            fig.colorbar(mesh, ax=ax, label=label)
            multi = grids["n"] > 1
            if multi.any():
                ax.plot(X[multi], Y[multi], "kx", ms=3, label="more than one equilibrium")
                ax.legend(fontsize=7)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_title(label, fontsize=10)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return path
