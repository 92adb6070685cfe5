"""When a game has no pure equilibrium: why, and what to play instead.

Three answers, each from its own computation:

1. **Where each best response jumps or fails to exist, and why**
   (:mod:`.best_response_events`): both players' best-response curves
   (:func:`nash.best_response.best_response_curve`), and between neighbours
   whose answers differ, the event located by bisection on the opponent's
   probability; an objective that keeps improving towards an edge of ``D`` is
   told *unbounded* or merely *not attained*.
2. **The pure ε-equilibrium with the smallest ε**, ``ε(p, q) = max(g1, g2)``
   with the deviation gains of :mod:`nash.certificate`: on the grid, then on
   zoomed grids around the best point, and finally certified (the reported ε
   is the certificate's largest gain).  The closest approach of the two
   best-response curves is reported with it.  This module.
3. **The mixed equilibrium of the game restricted to a grid** of ``(p, q)``
   (:mod:`.mixed_equilibrium`): the minimax solution of a zero-sum game with
   the same equilibria, on grids of increasing size to show how it moves, the
   largest payoff of each grid beside it so that an objective unbounded at an
   edge of ``D`` shows as growth.

The curves and the grids cover the box that holds ``D`` (:func:`admissible_box`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from model import Game, cost_model
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_int

from ..best_response import best_response
from ..best_response.curves import (
    CURVE_LIMIT_REASON,
    DEFAULT_EDGE_POINTS,
    MAX_CURVE_POINTS,
    BestResponseCurve,
    admissible_grid,
    best_response_curve,
    best_response_kind,
    objective_unbounded,
)
from ..certificate import certify
from ..equilibrium import solve
from ..names import DEFAULT_CURVE_POINTS, DEFAULT_MIXED_GRIDS, MAX_MIXED_GRID
from .best_response_events import (
    BISECTION_STEPS,
    MAX_EVENTS_PER_CELL,
    MERGE_TOL,
    locate_events,
    merge_events,
)
from .grid import check_grid, cost_grid
from .mixed_equilibrium import (
    BOX_MARGIN,
    BOX_SAMPLES,
    MIXED_LIMIT_REASON,
    SUPPORT_TOL,
    admissible_box,
    grid_mixed_equilibrium,
)
from .results import EpsilonEquilibrium, NoEquilibriumResult

# Also exported: the names of the events and mixed-equilibrium steps that callers import from here.
__all__ = [
    "BISECTION_STEPS",
    "BOX_MARGIN",
    "BOX_SAMPLES",
    "DEFAULT_CURVE_POINTS",
    "DEFAULT_MIXED_GRIDS",
    "MAX_EVENTS_PER_CELL",
    "MAX_MIXED_GRID",
    "MERGE_TOL",
    "SUPPORT_TOL",
    "admissible_box",
    "grid_mixed_equilibrium",
    "merge_events",
    "no_equilibrium",
    "objective_unbounded",
]


def _epsilon_grid(
    game: Game,
    ps: np.ndarray,
    qs: np.ndarray,
    V1: np.ndarray,
    V2: np.ndarray,
    sigma: str,
    truncation: int | None,
) -> tuple[np.ndarray, Any]:
    """``ε = max(J1 − V1(q), V2(p) − J2)`` on the grid ``ps × qs`` (``inf`` where a value is unbounded)."""
    g = cost_grid(game, sigma=sigma, truncation=truncation, p=ps, q=qs)
    with np.errstate(invalid="ignore"):
        eps = np.maximum(g.J1 - V1[None, :], V2[:, None] - g.J2)
    eps = np.where(g.admissible & ~np.isnan(eps), eps, np.inf)
    return eps, g


def _values(game: Game, player: int, ys: np.ndarray, sigma: str, truncation: int | None) -> np.ndarray:
    """Each opponent value's best value of the player's own cost (``∓inf`` when unbounded, NaN when undefined)."""
    out = []
    for y in ys:
        br = best_response(game, player, float(y), "newton", sigma, truncation)
        kind = best_response_kind(game, br, sigma, truncation)
        if kind in ("exists", "not_attained"):
            out.append(br.J)
        elif kind == "unbounded":
            out.append(-math.inf if player == 1 else math.inf)
        else:
            out.append(math.nan)
    return np.array(out, dtype=float)


def _epsilon(
    game: Game, c1: BestResponseCurve, c2: BestResponseCurve, sigma: str, truncation: int | None
) -> EpsilonEquilibrium | None:
    ps, qs = c2.against, c1.against
    V1 = np.where(
        [k in ("exists", "not_attained") for k in c1.kind],
        c1.J,
        np.where([k == "unbounded" for k in c1.kind], -np.inf, np.nan),
    )
    V2 = np.where(
        [k in ("exists", "not_attained") for k in c2.kind],
        c2.J,
        np.where([k == "unbounded" for k in c2.kind], np.inf, np.nan),
    )
    eps, _ = _epsilon_grid(game, ps, qs, V1, V2, sigma, truncation)
    if not np.isfinite(eps).any():
        return None
    history = []
    for _ in range(4):
        i, j = np.unravel_index(int(np.argmin(eps)), eps.shape)
        p0, q0 = float(ps[i]), float(qs[j])
        history.append(float(eps[i, j]))
        dp = float(ps[1] - ps[0]) if len(ps) > 1 else 0.1
        dq = float(qs[1] - qs[0]) if len(qs) > 1 else 0.1
        ps = np.unique(np.clip(np.linspace(p0 - dp, p0 + dp, 11), 0.0, 1.0))
        qs = np.unique(np.clip(np.linspace(q0 - dq, q0 + dq, 11), 0.0, 1.0))
        V1 = _values(game, 1, qs, sigma, truncation)
        V2 = _values(game, 2, ps, sigma, truncation)
        eps, _ = _epsilon_grid(game, ps, qs, V1, V2, sigma, truncation)
        if not np.isfinite(eps).any():
            break
    i, j = np.unravel_index(int(np.argmin(eps)), eps.shape)
    p, q = (float(ps[i]), float(qs[j])) if np.isfinite(eps[i, j]) else (p0, q0)
    cert = certify(game, p, q, sigma, truncation)
    gains = tuple(max(float(g), 0.0) if not math.isnan(g) else math.inf for g in cert.deviation_gain)
    history.append(max(gains))
    return EpsilonEquilibrium(
        p=p,
        q=q,
        epsilon=max(gains),
        gain1=gains[0],
        gain2=gains[1],
        J1=cert.J1,
        J2=cert.J2,
        refinements=tuple(history),
        certified=cert.certified,
    )


def _closest_approach(c1: BestResponseCurve, c2: BestResponseCurve) -> tuple[float, float, float]:
    """Smallest max-norm distance between the points ``(BR1(q), q)`` and ``(p, BR2(p))``, and where."""
    a = np.array([(x, y) for x, y in zip(c1.x, c1.against) if math.isfinite(x)])
    b = np.array([(y, x) for x, y in zip(c2.x, c2.against) if math.isfinite(x)])
    if not len(a) or not len(b):
        return math.inf, math.nan, math.nan
    d = np.max(np.abs(a[:, None, :] - b[None, :, :]), axis=2)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    mid = 0.5 * (a[i] + b[j])
    return float(d[i, j]), float(mid[0]), float(mid[1])


def no_equilibrium(
    game: Game,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    points: int = DEFAULT_CURVE_POINTS,
    mixed_grids: Sequence[int] = DEFAULT_MIXED_GRIDS,
) -> NoEquilibriumResult:
    """Why ``game`` has no pure equilibrium, and what to play instead (see the module docstring).

    Parameters
    ----------
    game : Game
        The game.
    sigma, truncation
        Σ∞ backend.
    points : int
        Opponent probabilities at which both best responses are computed (at most 1001), uniform
        on the reach of ``D`` along the opponent's axis (:func:`admissible_box`).
    mixed_grids : sequence of int
        Points per axis of the grids the mixed equilibrium is solved on (each at most
        :data:`MAX_MIXED_GRID`); empty for none.

    Returns
    -------
    NoEquilibriumResult
        With ``equilibria`` non-empty when the game has a certified pure
        equilibrium after all (nothing else is computed then).

    Raises
    ------
    OptionError
        A grid too fine or too coarse.
    """
    t0 = time.perf_counter()
    n = check_grid("points", points, maximum=MAX_CURVE_POINTS, reason=CURVE_LIMIT_REASON)
    grids = [
        check_grid(
            "mixed grid",
            int(k) if isinstance(k, (int, np.integer)) else k,
            maximum=MAX_MIXED_GRID,
            minimum=3,
            reason=MIXED_LIMIT_REASON,
        )
        for k in mixed_grids
    ]
    check_int("number of mixed grids", len(grids), 0)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    res = solve(game, sigma=sigma, truncation=truncation)
    certified = tuple((e.p, e.q, e.J1, e.J2) for e in res.equilibria if e.certified)
    rejected = tuple((e.p, e.q, e.certificate.reason) for e in res.rejected)
    if certified:
        return NoEquilibriumResult(
            equilibria=certified,
            rejected=rejected,
            curves=(),
            events=(),
            epsilon=None,
            closest=(math.nan, math.nan, math.nan),
            unbounded=(),
            mixed=(),
            wall_time_s=time.perf_counter() - t0,
        )
    p_max, q_max = admissible_box(game, sigma, truncation)
    c1 = best_response_curve(game, 1, np.linspace(0.0, q_max, n), sigma, truncation)
    c2 = best_response_curve(game, 2, np.linspace(0.0, p_max, n), sigma, truncation)
    events = tuple(locate_events(game, c1, sigma, truncation) + locate_events(game, c2, sigma, truncation))
    unbounded = tuple(c.player for c in (c1, c2) if "unbounded" in c.kind)
    eps = _epsilon(game, c1, c2, sigma, truncation)
    closest = _closest_approach(c1, c2)
    mixed = tuple(grid_mixed_equilibrium(game, k, sigma, truncation) for k in grids)
    box = np.linspace(0.0, 1.0, DEFAULT_EDGE_POINTS)
    edge = admissible_grid(cost_model(game, sigma, truncation).error_model, box, box)
    return NoEquilibriumResult(
        equilibria=(),
        rejected=rejected,
        curves=(c1, c2),
        events=events,
        epsilon=eps,
        closest=closest,
        unbounded=unbounded,
        mixed=mixed,
        wall_time_s=time.perf_counter() - t0,
        edge=edge,
    )
