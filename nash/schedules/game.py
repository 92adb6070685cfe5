"""The game of scheduling policies: periods chosen by enumeration, a Bernoulli player's probability by a global search.

**Both players periodic.**  A strategy is a period ``k_i ∈ 1 … K_i`` and an
offset; the costs depend on the periods and on the relative phase only
(shifting time moves both offsets), i.e. on ``δ = (o2 − o1) mod gcd(k1, k2)``.
Every ``(k1, k2, δ)`` is evaluated exactly once (:mod:`model.periodic`).  A
player's best response to the other's policy is the best of its own periods and
offsets; the pure equilibria are the mutual best responses, each certified
over the whole range (no period in ``1 … K_i``, with any offset, gains more
than ``rtol · max(1, |J|)``).  Where there is none, the finite game's mixed
equilibrium (:mod:`nash.bimatrix`) is reported instead.

**One periodic, one Bernoulli player.**  The Bernoulli player's best response
to a period ``k`` is a global search over its probability: the admissible
interval (``ρ`` of the period map is monotone in the probability: the map grows
with the mask), a scan with a geometric approach to its edge, and a bounded
refinement of the best bracket; an objective that keeps improving towards the
edge has no best response.  The periodic player's best response to a
probability is the best of its periods.  The equilibria are the periods ``k``
that are best responses to the Bernoulli player's best response to ``k``.

The range ``K_i`` defaults to :data:`~nash.schedules.ranges.DEFAULT_INTERVALS` times the expected
interval between player ``i``'s transmissions at the Bernoulli game's certified
equilibrium; the answer says which range its certificate covers, and notes a
best deviation at the end of the range (a longer period is not checked).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from model import Game, cost_model
from model.admissible import EDGE_MARGIN
from model.errors import PolicyError
from model.names import GAME_POLICY_CLASSES, OPEN_LOOP_CLASSES
from model.periodic import PolicyEvaluation, check_schedule
from model.policies import Bernoulli, Periodic

from ..bimatrix import zero_sum_mixed
from ..certificate import DEFAULT_GAIN_RTOL
from .ranges import (
    DEFAULT_GAME_WORK,
    DEFAULT_INTERVALS,
    FALLBACK_MAX_PERIOD,
    MAX_GAME_WORK,
    MIN_MAX_PERIOD,
    PROBABILITY_SCAN,
    check_range,
    default_max_periods,
    game_work,
)
from .results import ScheduleEquilibrium, ScheduleMixed, ScheduleSolveResult

# The ranges' constants and estimate are nash.schedules.ranges'; they are named here too, where the
# enumeration that uses them is.
__all__ = [
    "DEFAULT_GAME_WORK",
    "DEFAULT_INTERVALS",
    "FALLBACK_MAX_PERIOD",
    "MAX_GAME_WORK",
    "MIN_MAX_PERIOD",
    "default_max_periods",
    "game_work",
    "solve_schedules",
]

#: Distances to the edge of ``D`` at which the scan looks, as shares of the interval (one a decade).
EDGE_OFFSETS = 10.0 ** -np.arange(2, 9)
#: The edge of a Bernoulli player's admissible interval is located to this.
EDGE_XTOL = 1e-12
#: The refinement of a Bernoulli player's best scanned bracket stops at this width.
REFINE_XTOL = 1e-11
#: Points per axis of a Bernoulli player's grid in the finite game of mixed classes.
MIXED_PROBABILITIES = 101
#: A mixed strategy's weight below this is not part of its support.
SUPPORT_TOL = 1e-9


@dataclass
class _Table:
    """Exact evaluations of schedule pairs, each computed once."""

    cm: Any
    values: dict[tuple, PolicyEvaluation] = field(default_factory=dict)

    def __call__(self, pol1, pol2) -> PolicyEvaluation:
        key = (pol1, pol2)
        ev = self.values.get(key)
        if ev is None:
            ev = self.values[key] = self.cm.evaluate_policies(pol1, pol2)
        return ev


def _tolerance(J: float, rtol: float) -> float:
    return rtol * max(1.0, abs(J)) if math.isfinite(J) else math.inf


def _periodic_pair(table: _Table, K1: int, K2: int, rtol: float):
    """Every (k1, k2, δ), the best responses, the equilibria."""
    J1, J2 = {}, {}
    for k1 in range(1, K1 + 1):
        for k2 in range(1, K2 + 1):
            for d in range(math.gcd(k1, k2)):
                ev = table(Periodic(k1), Periodic(k2, d))
                J1[k1, k2, d] = ev.J1 if ev.admissible else math.inf
                J2[k1, k2, d] = ev.J2 if ev.admissible else -math.inf
    best1 = {
        k2: min((J1[k1, k2, d], k1, d) for k1 in range(1, K1 + 1) for d in range(math.gcd(k1, k2)))
        for k2 in range(1, K2 + 1)
    }
    best2 = {
        k1: max((J2[k1, k2, d], k2, d) for k2 in range(1, K2 + 1) for d in range(math.gcd(k1, k2)))
        for k1 in range(1, K1 + 1)
    }
    found = []
    for (k1, k2, d), j1 in J1.items():
        j2 = J2[k1, k2, d]
        if not math.isfinite(j1):
            continue
        g1, g2 = j1 - best1[k2][0], best2[k1][0] - j2
        if g1 <= _tolerance(j1, rtol) and g2 <= _tolerance(j2, rtol):
            found.append((k1, k2, d, g1, g2, best1[k2], best2[k1]))
    return J1, J2, found


def _probability_edge(objective: Callable[[float], PolicyEvaluation]) -> float:
    """The largest admissible probability of the Bernoulli player (``ρ`` grows with it)."""
    if objective(1.0).rho < 1.0 - EDGE_MARGIN:
        return 1.0
    lo, hi = 0.0, 1.0
    while hi - lo > EDGE_XTOL:
        mid = 0.5 * (lo + hi)
        if objective(mid).rho < 1.0 - EDGE_MARGIN:
            lo = mid
        else:
            hi = mid
    return lo


def _bernoulli_best_response(evaluate: Callable[[float], PolicyEvaluation], player: int) -> dict[str, Any]:
    """A Bernoulli player's global best response to a fixed schedule of the other (see the module docstring)."""
    sign = 1.0 if player == 1 else -1.0  # the objective to minimise: J1, or -J2

    def f(x: float) -> float:
        ev = evaluate(x)
        return sign * (ev.J1 if player == 1 else ev.J2) if ev.admissible else math.inf

    edge = _probability_edge(evaluate)
    xs = np.unique(np.concatenate([np.linspace(0.0, edge, PROBABILITY_SCAN), edge * (1.0 - EDGE_OFFSETS)]))
    if edge == 1.0:
        xs = xs[xs <= 1.0]
    fs = np.array([f(float(x)) for x in xs])
    i = int(np.argmin(fs))
    if edge == 0.0:
        # Only p = 0 (transmitting at every step) can be admissible: it is the best response if it is.
        return {"x": 0.0, "f": float(fs[0]), "exists": bool(math.isfinite(fs[0])), "edge": 0.0}
    if edge < 1.0 and i == len(xs) - 1:
        return {"x": float(edge), "f": float(fs[i]), "exists": False, "edge": float(edge)}
    a, b = float(xs[max(i - 1, 0)]), float(xs[min(i + 1, len(xs) - 1)])
    x, fx = _golden(f, a, b, float(xs[i]), float(fs[i]))
    return {"x": x, "f": fx, "exists": True, "edge": float(edge)}


def _golden(f: Callable[[float], float], a: float, b: float, x0: float, f0: float) -> tuple[float, float]:
    """The best point of ``f`` in ``[a, b]`` by golden-section search, never worse than ``(x0, f0)``."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    while b - a > REFINE_XTOL * max(1.0, abs(a)):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    best = min([(f0, x0), (fc, c), (fd, d), (f(a), a), (f(b), b)])
    return best[1], best[0]


def _mixed_classes(table: _Table, periodic: int, K: int, rtol: float):
    """Each period, the Bernoulli player's best response to it, and the periods that answer it best."""
    other = 3 - periodic

    def pair(k: int, x: float):
        return (Periodic(k), Bernoulli(x)) if periodic == 1 else (Bernoulli(x), Periodic(k))

    rows = []
    for k in range(1, K + 1):
        br = _bernoulli_best_response(lambda x, k=k: table(*pair(k, x)), other)
        if not br["exists"]:
            rows.append((k, br, None))
            continue
        x = br["x"]
        own = [table(*pair(kk, x)) for kk in range(1, K + 1)]
        vals = [(e.J1 if periodic == 1 else -e.J2) if e.admissible else math.inf for e in own]
        rows.append((k, br, (min(vals), 1 + int(np.argmin(vals)), vals[k - 1])))
    found = []
    for k, br, answer in rows:
        if answer is None:
            continue
        best, k_best, mine = answer
        gain = mine - best
        if gain <= _tolerance(mine, rtol):
            found.append((k, br, gain, k_best))
    return rows, found


def _scope(ks: list[int | None], edges: dict[int, float] | None = None) -> str:
    parts = []
    for i, k in enumerate(ks, start=1):
        if k is not None:
            parts.append(f"player {i}: periods 1..{k}" + (", every offset" if all(ks) else ""))
        else:
            parts.append(f"player {i}: every admissible probability")
    return "; ".join(parts)


def _range_notes(ks: list[int | None], deviations) -> tuple[str, ...]:
    notes = []
    for i, (k, dev) in enumerate(zip(ks, deviations), start=1):
        if k is not None and isinstance(dev, Periodic) and dev.period == k:
            notes.append(
                f"player {i}'s best deviation is at the end of its range (period {k}): a longer period "
                "was not checked (raise --max-period)"
            )
    return tuple(notes)


def _equilibrium(table: _Table, pol1, pol2, gains, deviations, ks, rtol) -> ScheduleEquilibrium:
    ev = table(pol1, pol2)
    tol = (_tolerance(ev.J1, rtol), _tolerance(ev.J2, rtol))
    return ScheduleEquilibrium(
        policy1=pol1,
        policy2=pol2,
        J1=ev.J1,
        J2=ev.J2,
        rate1=ev.rate1,
        rate2=ev.rate2,
        rho=ev.rho,
        gains=(float(gains[0]), float(gains[1])),
        best_deviations=tuple(deviations),
        certified=bool(gains[0] <= tol[0] and gains[1] <= tol[1]),
        tolerance=tol,
        scope=_scope(ks),
        notes=_range_notes(ks, deviations),
    )


def _solve_periodic_pair(table: _Table, ks, rtol):
    K1, K2 = ks
    J1, J2, found = _periodic_pair(table, K1, K2, rtol)
    eqs = []
    for k1, k2, d, g1, g2, (_, b1k, b1d), (_, b2k, b2d) in found:
        eqs.append(
            _equilibrium(
                table,
                Periodic(k1),
                Periodic(k2, d),
                (g1, g2),
                (Periodic(b1k, (-b1d) % b1k), Periodic(b2k, b2d)),
                ks,
                rtol,
            )
        )
    mixed = None if eqs else _mixed_periodic(table, K1, K2, J1, J2)
    return eqs, mixed


def _mixed_periodic(table: _Table, K1: int, K2: int, J1: dict, J2: dict) -> ScheduleMixed | None:
    """The finite game of periods and offsets: every (k, o) of each player."""
    s1 = [(k, o) for k in range(1, K1 + 1) for o in range(k)]
    s2 = [(k, o) for k in range(1, K2 + 1) for o in range(k)]
    A = np.array([[J1[k1, k2, (o2 - o1) % math.gcd(k1, k2)] for k2, o2 in s2] for k1, o1 in s1])
    B = np.array([[J2[k1, k2, (o2 - o1) % math.gcd(k1, k2)] for k2, o2 in s2] for k1, o1 in s1])
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        return None  # some pairs leave D: the finite game is not the whole product
    c, lam11, lam22 = table.cm.theta[4], table.cm.game.lambda11, table.cm.game.lambda22
    own1 = c * lam11 * np.array([1.0 / k for k, _ in s1])
    own2 = c * lam22 * np.array([1.0 / k for k, _ in s2])
    opp1 = c * table.cm.game.lambda12 * np.array([1.0 / k for k, _ in s2])
    E = A - own1[:, None] - opp1[None, :]
    sol = zero_sum_mixed(E, own1, own2, A, B)
    return ScheduleMixed(
        player1=tuple((Periodic(k, o), float(w)) for (k, o), w in zip(s1, sol.x) if w > SUPPORT_TOL),
        player2=tuple((Periodic(k, o), float(w)) for (k, o), w in zip(s2, sol.y) if w > SUPPORT_TOL),
        J1=sol.J1,
        J2=sol.J2,
        gap=sol.gap,
        lower=sol.lower,
        upper=sol.upper,
        strategies=(len(s1), len(s2)),
    )


def _solve_mixed_classes(table: _Table, periodic: int, K: int, ks, rtol):
    rows, found = _mixed_classes(table, periodic, K, rtol)
    eqs = []
    for k, br, gain, k_best in found:
        x = br["x"]
        pols = (Periodic(k), Bernoulli(x)) if periodic == 1 else (Bernoulli(x), Periodic(k))
        # The Bernoulli player's own gain: its search's best value against the equilibrium's.
        gains = [0.0, 0.0]
        gains[periodic - 1] = gain
        devs = [None, None]
        devs[periodic - 1] = Periodic(k_best)
        devs[2 - periodic] = Bernoulli(x)
        eqs.append(_equilibrium(table, *pols, gains, devs, ks, rtol))
    mixed = None if eqs else _mixed_grid(table, periodic, K, rows)
    return eqs, mixed


def _mixed_grid(table: _Table, periodic: int, K: int, rows) -> ScheduleMixed | None:
    """The finite game of periods against a grid of probabilities admissible against every period."""
    edge = min(br["edge"] for _, br, _ in rows)
    xs = np.linspace(0.0, edge * (1.0 - 1e-9), MIXED_PROBABILITIES)
    ks = list(range(1, K + 1))

    def pair(k, x):
        return (Periodic(k), Bernoulli(float(x))) if periodic == 1 else (Bernoulli(float(x)), Periodic(k))

    evs = [[table(*pair(k, x)) for x in xs] for k in ks]
    A = np.array([[e.J1 for e in row] for row in evs])
    B = np.array([[e.J2 for e in row] for row in evs])
    if periodic == 2:
        A, B = A.T, B.T
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        return None
    g, c = table.cm.game, table.cm.theta[4]
    r_per = np.array([1.0 / k for k in ks])
    r_ber = 1.0 - xs
    r1, r2 = (r_per, r_ber) if periodic == 1 else (r_ber, r_per)
    E = A - c * (g.lambda11 * r1[:, None] + g.lambda12 * r2[None, :])
    sol = zero_sum_mixed(E, c * g.lambda11 * r1, c * g.lambda22 * r2, A, B)
    pols1 = [Periodic(k) for k in ks] if periodic == 1 else [Bernoulli(float(x)) for x in xs]
    pols2 = [Bernoulli(float(x)) for x in xs] if periodic == 1 else [Periodic(k) for k in ks]
    return ScheduleMixed(
        player1=tuple((p, float(w)) for p, w in zip(pols1, sol.x) if w > SUPPORT_TOL),
        player2=tuple((p, float(w)) for p, w in zip(pols2, sol.y) if w > SUPPORT_TOL),
        J1=sol.J1,
        J2=sol.J2,
        gap=sol.gap,
        lower=sol.lower,
        upper=sol.upper,
        strategies=A.shape,
    )


def _check_classes(policy: Any) -> tuple[str, str]:
    classes = (policy, policy) if isinstance(policy, str) else tuple(policy)
    if len(classes) != 2 or any(c not in OPEN_LOOP_CLASSES for c in classes):
        hint = (
            " (a game with a threshold player is nash.schedules.solve_thresholds')"
            if "threshold" in classes
            else ""
        )
        raise PolicyError(
            f"policy must be one of {list(OPEN_LOOP_CLASSES)} or a pair of them, got {policy!r}{hint}"
        )
    return classes


def solve_schedules(
    game: Game,
    policy: Any = "periodic",
    max_period: int | None = None,
    rtol: float = DEFAULT_GAIN_RTOL,
) -> ScheduleSolveResult:
    """The equilibria of the game in which at least one player schedules periodically (see the module docstring).

    Parameters
    ----------
    game : Game
    policy : str or (str, str)
        ``"periodic"`` (both players) or each player's class, e.g. ``("periodic", "bernoulli")``.
    max_period : int, optional
        The largest period a periodic player may choose (default: :data:`DEFAULT_INTERVALS` times its
        expected interval between transmissions at the Bernoulli equilibrium).
    rtol : float
        A deviation gain above ``rtol · max(1, |J|)`` refutes an equilibrium.

    Returns
    -------
    ScheduleSolveResult

    Raises
    ------
    PolicyError
        A bad class, a Bernoulli pair (that is :func:`nash.solve`'s own game), a range whose work is out of
        reach.
    OptionError
        ``max_period`` not an integer >= 1.

    Examples
    --------
    The scalar example with both players periodic has no pure equilibrium: player 2 would rather
    not transmit in phase with player 1, player 1 would rather it did; the finite game mixes phases.

    >>> from model import load_game
    >>> res = solve_schedules(load_game("examples/scalar.toml"), "periodic")
    >>> res.equilibria, [(p.label(), round(w, 3)) for p, w in res.mixed.player2]
    ((), [('periodic(3)', 0.586), ('periodic(3, offset 1)', 0.414)])
    >>> e = solve_schedules(load_game("examples/scalar.toml"), ("periodic", "bernoulli")).equilibria[0]
    >>> print(e.policy1.label(), e.policy2.label(), e.certified)
    periodic(2) Bernoulli(p=0.530665) True
    """
    from model.validation import check_int

    from ..equilibrium import solve

    t0 = time.perf_counter()
    classes = _check_classes(policy)
    if classes == (GAME_POLICY_CLASSES[0], GAME_POLICY_CLASSES[0]):
        raise PolicyError("both players Bernoulli is the paper's game: solve it with nash.solve(game)")
    if max_period is not None:
        # A given range is checked before the Bernoulli game is solved: a refusal should be quick.
        k = check_int("max_period", max_period, 1)
        ks = [k if c == "periodic" else None for c in classes]
        note = f"periods 1..{k} (as given)"
        check_range(game, ks)
    else:
        # The shortest range any default can be cut to, and its one pair: past the limits, refused
        # before the Bernoulli game is solved.
        check_range(game, [1 if c == "periodic" else None for c in classes])
        check_schedule(game.n, *(Periodic(1) if c == "periodic" else Bernoulli(0.5) for c in classes))
    res = solve(game)
    bernoulli = [
        {"p": e.p, "q": e.q, "J1": e.J1, "J2": e.J2, "rate1": 1.0 - e.p, "rate2": 1.0 - e.q}
        for e in res.equilibria
        if e.certified
    ]
    if max_period is None:
        ks, note = default_max_periods(game, classes, bernoulli)
        check_range(game, ks)
    table = _Table(cost_model(game))
    if all(ks):
        eqs, mixed = _solve_periodic_pair(table, ks, rtol)
    else:
        periodic = 1 if ks[0] else 2
        eqs, mixed = _solve_mixed_classes(table, periodic, ks[periodic - 1], ks, rtol)
    certified = [e for e in eqs if e.certified]
    if certified:
        message = f"{len(certified)} pure equilibri{'um' if len(certified) == 1 else 'a'} (certified over the range)"
    elif mixed is not None:
        message = "no pure equilibrium in the range: the mixed equilibrium of the finite game"
    else:
        message = (
            "no pure equilibrium in the range, and no finite game to mix over: some pairs of the range leave D "
            "(no cost); a smaller --max-period may keep every pair inside"
        )
    return ScheduleSolveResult(
        classes=classes,
        equilibria=tuple(eqs),
        mixed=mixed,
        max_periods=tuple(ks),
        range_note=note,
        bernoulli=tuple(bernoulli),
        success=bool(certified) or mixed is not None,
        message=message,
        evaluations=len(table.values),
        wall_time_s=time.perf_counter() - t0,
        options={"max_period": max_period, "rtol": rtol},
    )
