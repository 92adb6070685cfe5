"""The paper's figures: best-response curves, cost landscapes, one simulated closed-loop path.

:func:`plot_best_responses` (both best-response curves and the equilibria
where they cross), :func:`plot_landscape` (heat maps of both costs with the
edge of the admissible set) and :func:`plot_trajectories` (one simulated path:
state, estimates, errors, transmissions, controls).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from model import Game, InadmissibleError, cost_model, discretize, simulate, spectral_radii

from ..best_response import best_response
from ..equilibrium import solve
from ..output import check_output_path
from .base import new_figure, save_figure

__all__ = ["best_response_curves", "plot_best_responses", "plot_landscape",
           "plot_trajectories"]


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
    fig = new_figure(5.0, 4.4)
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
    fig = new_figure(9.0, 4.0)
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
    fig = new_figure(9.0, 8.0)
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
