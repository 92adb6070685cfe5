"""The mixed equilibrium of the game restricted to a grid of ``(p, q)`` (:func:`nash.analysis.no_equilibrium`).

``J1 − J2 = c((λ11 + λ21)(1 − p) + (λ12 + λ22)(1 − q))``, so on a grid the
bimatrix game ``(−J1, J2)`` differs from the zero-sum game with the payoff
``Z = −E − cλ11(1 − p) + cλ22(1 − q)`` to the row player (``E`` the
estimation part) only by terms that depend on one player's own
opponent's strategy: both players' best responses, hence the equilibria,
are the same.  The mixed equilibrium is therefore the minimax solution of
``Z``, a linear program (``nashpy``'s ``linear_program``), with a unique
value; :func:`nash.analysis.no_equilibrium` solves it on grids of increasing
size to show how it moves.  The grid covers the box that holds ``D``
(:func:`admissible_box`) and keeps the largest product set of its points
inside ``D`` that the search finds.  Where a player's objective is unbounded
at an edge of ``D`` the payoffs, and possibly the mixed equilibrium's values,
grow without bound as the grid is refined towards that edge: the largest
payoff on each grid is reported beside its equilibrium, so that the growth
shows.
"""

from __future__ import annotations

import math

import numpy as np

from model import Game, admissible_intervals, cost_model
from model.sigma import resolve_sigma, resolve_truncation

from ..bimatrix import zero_sum_mixed
from ..names import MAX_MIXED_GRID
from .grid import check_grid, cost_grid
from .results import MixedEquilibrium

__all__ = ["MAX_MIXED_GRID", "admissible_box", "grid_mixed_equilibrium"]

#: Why a mixed-equilibrium grid has a largest size (quoted by the error of a larger one).
MIXED_LIMIT_REASON = (
    f"the fixed limit of a mixed-equilibrium grid: its linear program has {MAX_MIXED_GRID**2:,} payoffs "
    "at the limit"
)
#: Weights below this are not in a mixed strategy's support.
SUPPORT_TOL = 1e-9


#: Values of the other probability at which the reach of ``D`` along an axis is sampled ...
BOX_SAMPLES = 41
#: ... and the margin added to the reach found, as a fraction of it, for what lies between the samples.
BOX_MARGIN = 0.05


def admissible_box(game: Game, sigma: str = "auto", truncation: int | None = None) -> tuple[float, float]:
    """``(p_max, q_max)``: a box ``[0, p_max] × [0, q_max]`` that holds the admissible set ``D``.

    ``ρ`` is not monotone in ``q`` (nor ``p``): the errors are coupled, and in
    examples/no_equilibrium.toml ``(0.6, 0.9)`` is admissible while ``(0.6, 0)`` is not.  So the
    reach along each axis is the largest admissible end over :data:`BOX_SAMPLES` values of the other
    probability (exact on each line, :func:`model.admissible_intervals`), plus :data:`BOX_MARGIN` of
    the axis for what lies between the samples.  The grids of this module cover that box, so that a
    game whose ``D`` is a corner 0.01 wide is still resolved.

    Parameters
    ----------
    game : Game
        The game.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.

    Returns
    -------
    p_max, q_max : float
        The box's corner, in ``(0, 1]``.
    """
    em = cost_model(game, sigma, truncation).error_model
    others = np.linspace(0.0, 1.0, BOX_SAMPLES)
    reach = []
    for player in (1, 2):
        hi = max((b for y in others for _, b in admissible_intervals(em, player, float(y))), default=0.0)
        reach.append(1.0 if hi >= 1.0 else min(1.0, hi + BOX_MARGIN * max(hi, 1e-12)))
    return reach[0], reach[1]


def _product_grid(admissible: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns to keep so that every kept pair is admissible, with as many pairs as the search finds.

    Columns in decreasing order of their admissible count; for each prefix of ``k`` columns the rows
    admissible in all of them (a cumulative AND); the prefix with the largest ``k × rows`` wins, and
    the same over rows.  For a staircase-shaped ``D`` this is the largest product set of the grid.
    """

    def best(A: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
        order = np.argsort(-A.sum(axis=0), kind="stable")
        ok = np.logical_and.accumulate(A[:, order], axis=1)  # ok[i, k]: row i admissible in the first k+1
        area = ok.sum(axis=0) * np.arange(1, A.shape[1] + 1)
        k = int(np.argmax(area))
        cols = np.zeros(A.shape[1], dtype=bool)
        cols[order[: k + 1]] = True
        return int(area[k]), ok[:, k], cols

    if not admissible.any():
        return np.zeros(admissible.shape[0], dtype=bool), np.zeros(admissible.shape[1], dtype=bool)
    a1, rows1, cols1 = best(admissible)
    a2, cols2, rows2 = best(admissible.T)
    return (rows1, cols1) if a1 >= a2 else (rows2, cols2)


def grid_mixed_equilibrium(
    game: Game, points: int, sigma: str = "auto", truncation: int | None = None
) -> MixedEquilibrium:
    """The mixed equilibrium of the game restricted to ``points × points`` probabilities (module docstring).

    The grid is uniform on the box :func:`admissible_box` that contains ``D``.

    Parameters
    ----------
    game : Game
        The game.
    points : int
        Points per axis.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.

    Returns
    -------
    MixedEquilibrium
        The strategies on the kept grid points, their payoffs and checks
        (empty strategies when fewer than two points of an axis are kept).

    Raises
    ------
    OptionError
        ``points`` below 3 or above :data:`MAX_MIXED_GRID`.
    """
    k = check_grid("mixed grid", points, maximum=MAX_MIXED_GRID, minimum=3, reason=MIXED_LIMIT_REASON)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    p_max, q_max = admissible_box(game, sigma, truncation)
    g = cost_grid(
        game, sigma=sigma, truncation=truncation, p=np.linspace(0, p_max, k), q=np.linspace(0, q_max, k)
    )
    rows, cols = _product_grid(g.admissible & np.isfinite(g.J1) & np.isfinite(g.J2))
    ps, qs = g.p[rows], g.q[cols]
    if len(ps) < 2 or len(qs) < 2:
        # No pair, or one player with a single strategy: a decision problem at most, no game to solve.
        return MixedEquilibrium(
            points=k,
            p=ps,
            q=qs,
            x=np.array([]),
            y=np.array([]),
            J1=math.nan,
            J2=math.nan,
            gap=math.nan,
            lower=math.nan,
            upper=math.nan,
            largest=math.nan,
        )
    J1, J2 = g.J1[np.ix_(rows, cols)], g.J2[np.ix_(rows, cols)]
    c = cost_model(game, sigma, truncation).theta[4]
    E = J1 - c * (game.lambda11 * (1 - ps)[:, None] + game.lambda12 * (1 - qs)[None, :])
    sol = zero_sum_mixed(E, c * game.lambda11 * (1 - ps), c * game.lambda22 * (1 - qs), J1, J2)
    x, y = sol.x, sol.y
    cut = tuple(
        (player, float(axis[i]))
        for player, axis, kept, w in ((1, g.p, rows, x), (2, g.q, cols, y))
        for i in _cut_support(kept, w)
    )
    return MixedEquilibrium(
        points=k,
        p=ps,
        q=qs,
        x=x,
        y=y,
        J1=sol.J1,
        J2=sol.J2,
        gap=sol.gap,
        lower=sol.lower,
        upper=sol.upper,
        largest=float(max(np.max(np.abs(J1)), np.max(np.abs(J2)))),
        cut=cut,
    )


def _cut_support(kept: np.ndarray, weights: np.ndarray) -> list[int]:
    """Indices (on the full grid axis) of support points next to a grid point that was dropped.

    Such a point may be played only because the strategies beyond it were removed (a pair with them
    leaves ``D``): the restriction, not the game, makes it a best response.
    """
    full = np.flatnonzero(kept)
    out = []
    for i, w in zip(full, weights):
        if w > SUPPORT_TOL and any(0 <= j < len(kept) and not kept[j] for j in (i - 1, i + 1)):
            out.append(int(i))
    return out
