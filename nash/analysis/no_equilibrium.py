"""When a game has no pure equilibrium: why, and what to play instead.

Three answers, each from its own computation:

1. **Where each best response jumps or fails to exist, and why.**  Both
   players' best-response curves (:func:`nash.best_response.best_response_curve`:
   the global best response on a grid of the opponent's probability, and its
   kind); between neighbours whose answers differ by more than a grid step,
   or whose kind changes, bisection on the opponent's probability locates the
   event.  A best response fails to exist when nothing is admissible against
   the opponent, or when the objective keeps improving towards an edge of
   ``D``; there the objective is probed along a geometric approach to the
   edge (1e-2 … 1e-8 of the interval,
   :func:`nash.best_response.objective_unbounded`) to tell a *bounded*
   supremum that is not attained from an *unbounded* objective (Σ∞ grows like
   ``1/(1 − ρ)``, so the improvement per decade grows instead of shrinking).
2. **The pure ε-equilibrium with the smallest ε**, ``ε(p, q) = max(g1, g2)``
   with the deviation gains of :mod:`nash.certificate`: on the grid, then on
   zoomed grids around the best point, and finally certified (the reported ε
   is the certificate's largest gain).  The closest approach of the two
   best-response curves is reported with it.
3. **The mixed equilibrium of the game restricted to a grid** of ``(p, q)``.
   ``J1 − J2 = c((λ11 + λ21)(1 − p) + (λ12 + λ22)(1 − q))``, so on a grid the
   bimatrix game ``(−J1, J2)`` differs from the zero-sum game with the payoff
   ``Z = −E − cλ11(1 − p) + cλ22(1 − q)`` to the row player (``E`` the
   estimation part) only by terms that depend on one player's own
   opponent's strategy: both players' best responses, hence the equilibria,
   are the same.  The mixed equilibrium is therefore the minimax solution of
   ``Z``, a linear program (``nashpy``'s ``linear_program``), with a unique
   value; it is solved on grids of increasing size to show how it moves.  The
   grid covers the box that holds ``D`` (:func:`admissible_box`) and keeps
   the largest product set of its points inside ``D`` that the search finds.
   Where a player's objective is unbounded at an edge of ``D`` the result
   says so: on grids that approach that edge the payoffs, and possibly the
   mixed equilibrium's values, grow without bound as the grid is refined —
   the largest payoff on each grid is reported beside its equilibrium, so
   that the growth shows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from model import Game, admissible_intervals, cost_model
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
from ..bimatrix import zero_sum_mixed
from ..certificate import certify
from ..equilibrium import solve
from ..names import DEFAULT_CURVE_POINTS, DEFAULT_MIXED_GRIDS, MAX_MIXED_GRID
from .grid import check_grid, cost_grid
from .results import (
    BestResponseEvent,
    EpsilonEquilibrium,
    MixedEquilibrium,
    NoEquilibriumResult,
)

__all__ = [
    "DEFAULT_CURVE_POINTS",
    "DEFAULT_MIXED_GRIDS",
    "MAX_MIXED_GRID",
    "MERGE_TOL",
    "admissible_box",
    "grid_mixed_equilibrium",
    "merge_events",
    "no_equilibrium",
    "objective_unbounded",
]

_MIXED_LIMIT = (
    f"the fixed limit of a mixed-equilibrium grid: its linear program has {MAX_MIXED_GRID**2:,} payoffs "
    "at the limit"
)
#: Bisection steps that locate a jump of a best response.
BISECTION_STEPS = 30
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


def _state(game: Game, player: int, y: float, sigma: str, truncation: int | None) -> tuple[str, float]:
    br = best_response(game, player, float(y), "newton", sigma, truncation)
    return best_response_kind(game, br, sigma, truncation), br.x


_WHY = {
    "exists": "a best response exists",
    "unbounded": "the objective grows without bound towards the edge of D (Sigma_inf ~ 1/(1 - rho)): no best "
    "response",
    "not_attained": "the objective improves up to the edge of D without reaching its supremum: no best response",
    "none_admissible": "no probability is admissible against this opponent",
    "failed": "the best response could not be verified",
}


_NO_BR = {"unbounded", "not_attained"}


def _same(a: str, b: str) -> bool:
    return a == b or {a, b} <= _NO_BR


def _differs(s_a: str, x_a: float, s_b: str, x_b: float, step: float) -> bool:
    """Whether two best-response states differ: in existence, or (both existing) by a jump."""
    if s_a == s_b == "exists":
        return abs(x_b - x_a) > max(3 * step, 0.02)
    return not _same(s_a, s_b)


#: Events located within one grid cell at most (each bisection finds the first change in what is left): a
#: sliver where the opponent's best response sits within rounding of the edge of D can hold several.
MAX_EVENTS_PER_CELL = 16


def _events(
    game: Game, curve: BestResponseCurve, sigma: str, truncation: int | None
) -> list[BestResponseEvent]:
    """Jumps and changes of existence between neighbouring grid points, located by bisection.

    Unbounded and merely not attained count as the same state (no best response either way; next to
    where nothing is admissible the interval is too narrow for the probe to tell them apart).  A
    cell can hold several changes: after the first is located, the rest of the cell is searched again.
    """
    ys, xs, kinds = curve.against, curve.x, curve.kind
    step = float(ys[1] - ys[0]) if len(ys) > 1 else 1.0
    out = []
    for k in range(len(ys) - 1):
        if not _differs(kinds[k], float(xs[k]), kinds[k + 1], float(xs[k + 1]), step):
            continue
        left, s_left, x_left = float(ys[k]), kinds[k], float(xs[k])
        right, s_right, x_right = float(ys[k + 1]), kinds[k + 1], float(xs[k + 1])
        for _ in range(MAX_EVENTS_PER_CELL):
            lo, s_lo, x_lo = left, s_left, x_left
            hi, s_hi, x_hi = right, s_right, x_right
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                s, x = _state(game, curve.player, mid, sigma, truncation)
                same_as_lo = _same(s, s_lo) and (s != "exists" or abs(x - x_lo) <= abs(x - x_hi))
                if same_as_lo:
                    lo, x_lo = mid, x
                else:
                    hi, s_hi, x_hi = mid, s, x
            if not (
                s_lo == s_hi == "exists"
                and abs(x_hi - x_lo) <= 1e-4
                or _same(s_lo, s_hi)
                and s_lo != "exists"
            ):
                kind = "jump" if s_lo == s_hi == "exists" else "existence"
                why = (
                    f"the best of two local optima of its objective switches, from {x_lo:.6g} to {x_hi:.6g}"
                    if kind == "jump"
                    else f"{_WHY[s_lo]} below, {_WHY[s_hi]} above"
                )
                out.append(
                    BestResponseEvent(
                        player=curve.player,
                        at=0.5 * (lo + hi),
                        width=hi - lo,
                        before=s_lo,
                        after=s_hi,
                        x_before=x_lo,
                        x_after=x_hi,
                        kind=kind,
                        reason=why,
                    )
                )
            left, s_left, x_left = hi, s_hi, x_hi
            if not _differs(s_left, x_left, s_right, x_right, step) or right - left <= 1e-12:
                break
        else:
            # More changes in one cell than are located: say where the rest lie rather than drop them.
            out.append(
                BestResponseEvent(
                    player=curve.player,
                    at=0.5 * (left + right),
                    width=right - left,
                    before=s_left,
                    after=s_right,
                    x_before=x_left,
                    x_after=x_right,
                    kind="existence",
                    reason=f"more than {MAX_EVENTS_PER_CELL} changes in one "
                    "grid cell: the rest are somewhere in this interval, not located",
                )
            )
    return merge_events(out)


#: Events of one player closer than this are one: a sliver of states, told as one change.
MERGE_TOL = 1e-7


_SHORT = {
    "exists": "exists",
    "unbounded": "unbounded",
    "not_attained": "not attained",
    "none_admissible": "nothing admissible",
    "failed": "unverified",
}


def merge_events(events: list[BestResponseEvent]) -> list[BestResponseEvent]:
    """Changes of one player within :data:`MERGE_TOL` of each other, told as one event with every state between.

    Parameters
    ----------
    events : list of BestResponseEvent
        Located events, in order along the opponent's axis, player by player.

    Returns
    -------
    list of BestResponseEvent
        The same, each run of close events of one player merged into one
        ``"existence"`` event whose ``states`` lists every state seen.
    """
    out: list[BestResponseEvent] = []
    for e in events:
        last = out[-1] if out else None
        if last is not None and last.player == e.player and abs(e.at - last.at) <= MERGE_TOL:
            lo = min(last.at - last.width / 2, e.at - e.width / 2)
            hi = max(last.at + last.width / 2, e.at + e.width / 2)
            states = (last.states or ((last.before, last.x_before), (last.after, last.x_after))) + (
                (e.after, e.x_after),
            )
            out[-1] = BestResponseEvent(
                player=e.player,
                at=0.5 * (lo + hi),
                width=hi - lo,
                before=last.before,
                after=e.after,
                x_before=last.x_before,
                x_after=e.x_after,
                kind="existence",
                reason=_sliver_reason(e.player, states, hi - lo),
                states=states,
            )
        else:
            out.append(e)
    return out


def _sliver_reason(player: int, states: tuple[tuple[str, float], ...], width: float) -> str:
    own = "p" if player == 1 else "q"
    seq = " -> ".join(f"{_SHORT[k]} ({own} = {x:.6g})" if k == "exists" else _SHORT[k] for k, x in states)
    kinds = {k for k, _ in states}
    notes = [
        f"{_SHORT[k]}: {_WHY[k]}"
        for k in ("unbounded", "not_attained", "none_admissible", "failed")
        if k in kinds
    ]
    return (
        f"{len(states) - 1} changes within {width:.1g}, told as one with every state the bisection saw, in "
        f"order: {seq} (" + "; ".join(notes) + ")"
    )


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
    """The mixed equilibrium of the game restricted to ``points × points`` probabilities (see the module docstring).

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
    k = check_grid("mixed grid", points, maximum=MAX_MIXED_GRID, minimum=3, reason=_MIXED_LIMIT)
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
            reason=_MIXED_LIMIT,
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
    events = tuple(_events(game, c1, sigma, truncation) + _events(game, c2, sigma, truncation))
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
