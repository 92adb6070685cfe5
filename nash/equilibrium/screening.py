"""Start points of the equilibrium methods.

Every equilibrium is a zero of the natural residual of the first-order map
(:mod:`nash.kkt`), so each lies in the basin of some local minimum of that
residual on a grid.  One vectorised evaluation of ``F`` on an n×n grid and
the admissible local minima, best first, replace many blind starts; seeded
random points of the admissible set are the fallback.

The default grid is 11×11 (step 0.1): the Newton predictor and IPOPT that
start from it converge from far wider basins than a grid cell, so the grid
only has to separate distinct equilibria.  Two equilibria closer than about a
grid step may share a start, and ``screen=21`` (or more) is then the finer
search.  The grid evaluation is one ``Function.map`` call, whose cost grows
with the number of points, but far less than as many separate evaluations.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from model import ErrorModel, OptionError, admissible_intervals
from model.admissible import admissible_points
from model.validation import check_probability

from ..kkt import KKTSystem, natural_residuals
from ..names import SCREEN_GRID, SCREEN_GRID_LARGE, SCREEN_LARGE_N

__all__ = [
    "SCREEN_GRID",
    "admissible_extent",
    "choose_starts",
    "random_admissible",
    "screen_grid",
    "screened_starts",
]


def screen_grid(n: int) -> int:
    """Points per axis of the default screening grid for a game with ``n`` states.

    :data:`~nash.names.SCREEN_GRID` (step 0.1), and :data:`~nash.names.SCREEN_GRID_LARGE`
    (step 0.2) above :data:`~nash.names.SCREEN_LARGE_N` states, where the grid was half of a
    certified solve.  The certificate of what is found does not depend on the grid; two
    equilibria closer than a grid step may share a start (pass ``screen`` to refine).

    Parameters
    ----------
    n : int
        Dimension of the plant state.

    Returns
    -------
    int
    """
    return SCREEN_GRID_LARGE if n > SCREEN_LARGE_N else SCREEN_GRID


def _local_minima(res: np.ndarray) -> np.ndarray:
    """Mask of the grid points no 8-neighbour is below (ties count as minima)."""
    n = res.shape[0]
    padded = np.pad(res, 1, constant_values=np.inf)
    lowest = np.full_like(res, np.inf)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            lowest = np.minimum(lowest, padded[1 + di : 1 + di + n, 1 + dj : 1 + dj + n])
    return np.isfinite(res) & (res <= lowest)


def _groups(is_min: np.ndarray) -> list[list[tuple[int, int]]]:
    """8-connected groups of marked grid points."""
    n = is_min.shape[0]
    seen = np.zeros_like(is_min)
    groups = []
    for i, j in zip(*np.nonzero(is_min)):
        if seen[i, j]:
            continue
        stack, group = [(int(i), int(j))], []
        seen[i, j] = True
        while stack:
            a, b = stack.pop()
            group.append((a, b))
            for u in range(max(0, a - 1), min(n, a + 2)):
                for v in range(max(0, b - 1), min(n, b + 2)):
                    if is_min[u, v] and not seen[u, v]:
                        seen[u, v] = True
                        stack.append((u, v))
        groups.append(group)
    return groups


def screened_starts(system: KKTSystem, k: int, n: int = SCREEN_GRID) -> list[tuple[float, float]]:
    """Up to ``k`` starts: the admissible local minima of the natural residual on an n×n grid, best first.

    Adjacent minima (a flat valley of the residual) lead to the same
    equilibrium: the lowest of each 8-connected group is kept.

    Parameters
    ----------
    system : KKTSystem
        The first-order map of the game.
    k : int
        Starts at most.
    n : int
        Grid points per axis.

    Returns
    -------
    list of (float, float)
        Admissible grid points, lowest residual first; possibly empty.

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    g = np.linspace(0.0, 1.0, n)
    P, Q = np.meshgrid(g, g, indexing="ij")
    F, _ = system.grid(P.ravel(), Q.ravel(), f"the screening grid of {n} x {n} points", "a smaller --screen")
    x = np.vstack([P.ravel(), Q.ravel()])
    with np.errstate(invalid="ignore"):
        res = natural_residuals(x, F).max(axis=0).reshape(n, n)
    res = np.where(np.isfinite(res), res, np.inf)
    minima = []
    for group in _groups(_local_minima(res)):
        a, b = min(group, key=lambda ab: res[ab])
        minima.append((res[a, b], (float(g[a]), float(g[b]))))
    # Outside D the residual is meaningless: keep only admissible minima.
    if minima:
        inside = admissible_points(
            system.cm.error_model, np.array([m[1][0] for m in minima]), np.array([m[1][1] for m in minima])
        )
        minima = [m for m, ok in zip(minima, inside) if ok]
    minima.sort(key=lambda m: m[0])
    return [pt for _, pt in minima[:k]]


def random_admissible(model: ErrorModel, n: int, seed: int | None) -> list[tuple[float, float]]:
    """``n`` seeded random points of the admissible set ``D``.

    Each point lies on a line ``q = c`` (or ``p = c``) with ``c`` drawn from the
    admissible part of the other axis, and is drawn uniformly from that line's
    admissible intervals (:func:`model.admissible_intervals`, exact).  ``(0, c)``
    is then always admissible, so every line has a point: a small ``D`` — a
    large ``h`` leaves only a thin cross along the axes — is sampled as well
    as a large one.  ``D`` always holds ``(0, 0)``, where ``ρ = 0``.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.
    n : int
        Number of points.
    seed : int or None
        Seed of the generator (``None``: not reproducible).

    Returns
    -------
    list of (float, float)
        ``n`` admissible points, alternating lines of constant ``q`` and ``p``.
    """
    rng = np.random.default_rng(seed)
    axes = {player: admissible_intervals(model, 3 - player, 0.0) for player in (1, 2)}

    def draw(intervals: list[tuple[float, float]]) -> float:
        widths = np.array([hi - lo for lo, hi in intervals])
        k = int(rng.choice(len(intervals), p=widths / widths.sum())) if widths.sum() > 0 else 0
        lo, hi = intervals[k]
        return float(lo + (hi - lo) * rng.random())

    pts: list[tuple[float, float]] = []
    for k in range(n):
        player = 1 + k % 2
        other = draw(axes[player]) if axes[player] else 0.0
        x = draw(admissible_intervals(model, player, other) or [(0.0, 0.0)])
        pts.append((x, other) if player == 1 else (other, x))
    return pts


def admissible_extent(model: ErrorModel) -> str:
    """How far ``D`` reaches along both axes, in words (for messages).

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.

    Returns
    -------
    str
        The largest admissible ``p`` along ``q = 0`` and ``q`` along ``p = 0``.
    """
    p_max = max((hi for _, hi in admissible_intervals(model, 1, 0.0)), default=0.0)
    q_max = max((hi for _, hi in admissible_intervals(model, 2, 0.0)), default=0.0)
    return f"along q = 0 the admissible set reaches p = {p_max:.3g}, along p = 0 it reaches q = {q_max:.3g}"


def choose_starts(
    system: KKTSystem, starts: Any, seed: int | None, default: int, grid: int = SCREEN_GRID
) -> list[tuple[float, float]]:
    """Start points: screened grid minima of the KKT residual (else seeded random points), or the given ones.

    Parameters
    ----------
    system : KKTSystem
        The first-order map of the game.
    starts : int, sequence of (p, q), or None
        A number of screened starts, the start points themselves, or ``None``
        for ``default``.
    seed : int or None
        Seed of the random fallback.
    default : int
        Number of starts when ``starts`` is ``None``.
    grid : int
        Points per axis of the screening grid.

    Returns
    -------
    list of (float, float)

    Raises
    ------
    OptionError
        ``starts`` is a number below 1, an empty list, or not a list of pairs.
    ProbabilityError
        A given start is not in ``[0, 1]²``.
    """
    if starts is None:
        starts = default
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, bool):
        if starts < 1:
            raise OptionError(f"starts must be >= 1 or a list of (p, q) points, got {starts!r}")
        pts = screened_starts(system, int(starts), grid)
        if not pts:
            pts = random_admissible(system.cm.error_model, int(starts), seed)
        return pts
    try:
        pts = [(check_probability("start p", s[0]), check_probability("start q", s[1])) for s in starts]
    except (TypeError, IndexError, KeyError):
        raise OptionError(f"starts must be an integer or a list of (p, q) pairs, got {starts!r}") from None
    if not pts:
        raise OptionError("starts must not be empty")
    return pts
