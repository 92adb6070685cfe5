"""The game with a threshold (event-triggered) player: its ε-equilibrium by best-response iteration.

At least one player uses a threshold policy (:class:`model.policies.Threshold`, its weight ``S`` fixed);
the other uses a threshold, a Bernoulli or a periodic one.  No cost of a threshold player has a
closed form, so every cost is a Monte Carlo estimate (:func:`model.montecarlo.monte_carlo_batch`),
and an equilibrium is reported as an **ε-equilibrium with statistical evidence**, never as exact.

**Best responses** (:mod:`nash.schedules.threshold_search`, the strategies and their grid
:mod:`nash.schedules.threshold_strategies`).  A player's strategy is one number:
its threshold ``δ ≥ 0``, its probability ``p`` of not transmitting, or its period ``k``.  Its best
response to the other's policy is a global search over that number, every point of a grid simulated
in one batch on common random numbers, then a finer batch around the best.

**Equilibria** by best-response iteration (Gauss–Seidel: player 1 answers, then player 2), from each
player's best response to the other's Bernoulli equilibrium policy.  The iteration stops when both
players' best responses repeat within the resolution of the search (the fine batch's spacing; the
same period); after :data:`UNDAMPED_ITERATIONS` iterations a step moves only half-way to the best
response, which damps a cycle between neighbouring grid points.  Every batch of the search uses the
same seed, so the iteration is a deterministic map and a run repeats.

**Evidence.**  At the point the iteration stops, each player's deviations — its whole coarse grid
and a fine grid around its equilibrium value — are simulated against the other's equilibrium policy
in one batch with the equilibrium pair itself, on random numbers *independent of the search's*
(seed ``seed + 1``, :data:`EVIDENCE_PATHS_FACTOR` times the search's paths): the deviation gain of player 1 is ``J1(equilibrium) − J1(best deviation)``,
of player 2 ``J2(best deviation) − J2(equilibrium)``, each with the 99 % interval of its common-
random-number difference.  The point is **certified to Monte Carlo precision** only when the upper
end of both players' gain intervals lies below ``ε_i``; by default ``ε_i = EPSILON_RTOL · max(1,
|J_i|)``.  The costs, rates and intervals reported are those of that evidence batch.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from model import Game, cost_model
from model.errors import OptionError, PolicyError
from model.policies import Bernoulli, Periodic, SchedulingPolicy, Threshold
from model.validation import check_int

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
from .results import ThresholdEquilibrium, ThresholdSolveResult
from .threshold_search import (
    MAX_WIDENINGS,
    REFINE_POINTS,
    BestResponseSearch,
    SearchSettings,
    best_response_search,
    ordered_pair,
    search_best_response,
)
from .threshold_strategies import (
    BERNOULLI_EDGE_SHARE,
    BERNOULLI_GRID,
    DELTA_GRID,
    DELTA_SPAN,
    THRESHOLD_CLASSES,
    StrategyFamily,
    bernoulli_equilibria,
    default_period,
    error_scales,
    strategy_family,
)

# Also exported: the best-response search's names that callers import from here.
__all__ = [
    "BERNOULLI_EDGE_SHARE",
    "BERNOULLI_GRID",
    "DELTA_GRID",
    "DELTA_SPAN",
    "EPSILON_RTOL",
    "EVIDENCE_PATHS_FACTOR",
    "MAX_ITERATIONS",
    "MAX_WIDENINGS",
    "REFINE_POINTS",
    "THRESHOLD_CLASSES",
    "UNDAMPED_ITERATIONS",
    "BestResponseSearch",
    "best_response_search",
    "solve_thresholds",
]

#: Default ``ε_i = EPSILON_RTOL · max(1, |J_i|)``.
EPSILON_RTOL = 1e-3
#: The evidence simulates this many times the search's paths (its intervals are half as wide).
EVIDENCE_PATHS_FACTOR = 4
#: Best-response iterations before giving up.
MAX_ITERATIONS = 30
#: Iterations taken in full before a step moves half-way to the best response.
UNDAMPED_ITERATIONS = 6


def _check_classes(policy: Any) -> tuple[str, str]:
    classes = (
        (policy, policy)
        if isinstance(policy, str)
        else tuple(policy)
        if isinstance(policy, (tuple, list))
        else ()
    )
    if len(classes) != 2 or any(c not in THRESHOLD_CLASSES for c in classes) or "threshold" not in classes:
        raise PolicyError(
            f"policy must be 'threshold' or a pair of classes of {list(THRESHOLD_CLASSES)} with a threshold "
            f"player, got {policy!r}"
        )
    return classes  # type: ignore[return-value]


def _epsilon(J: float, rtol: float) -> float:
    return rtol * max(1.0, abs(J))


def _evidence(cm, fams, pols, searches, s: SearchSettings, check_seed: int, rtol: float, epsilon):
    """The deviation gains of both players on independent random numbers (see the module docstring)."""
    s = dataclasses.replace(s, paths=s.paths * EVIDENCE_PATHS_FACTOR)
    gains, cis, devs, est, checked = [], [], [], None, 0
    for player in (1, 2):
        fam = fams[player - 1]
        own, other = pols[player - 1], pols[2 - player]
        x0 = fam.value(own)
        xs = list(searches[player - 1].grid)
        if not fam.discrete:
            r = searches[player - 1].resolution
            xs += [
                x
                for x in x0 + r * np.arange(-(REFINE_POINTS // 2), REFINE_POINTS // 2 + 1)
                if fam.lo <= x <= fam.hi
            ]
        xs = sorted({float(x) for x in xs if not np.isclose(x, x0, rtol=1e-12, atol=0.0)})
        batch = s.batch(cm, [pols] + [ordered_pair(player, fam.policy(x), other) for x in xs], check_seed)
        checked += len(batch)
        if player == 1:
            est = batch.estimate(0)
            gain = batch.J1[0] - batch.J1[1:]
        else:
            gain = batch.J2[1:] - batch.J2[0]
        k = int(np.argmax(gain))
        if player == 1:
            d, ci = batch.difference(0, k + 1, 1)
        else:
            d, ci = batch.difference(k + 1, 0, 2)
        gains.append(float(d))
        cis.append((float(ci[0]), float(ci[1])))
        devs.append(fam.policy(xs[k]))
    assert est is not None
    eps = (
        (_epsilon(est.J1, rtol), _epsilon(est.J2, rtol))
        if epsilon is None
        else (float(epsilon), float(epsilon))
    )
    return est, gains, cis, devs, eps, checked


def _start(fams: list[StrategyFamily], bernoulli: list[dict[str, Any]]) -> list[SchedulingPolicy]:
    """Each player's Bernoulli equilibrium policy where its class has it (a period: the expected interval, the
    longest where the player never transmits), else a threshold a quarter up its grid."""
    start: list[SchedulingPolicy] = []
    for i, fam in enumerate(fams, start=1):
        if fam.kind == "bernoulli" and bernoulli:
            start.append(Bernoulli(bernoulli[0]["p" if i == 1 else "q"]))
        elif fam.kind == "periodic" and bernoulli and bernoulli[0][f"rate{i}"] > 0.0:
            start.append(Periodic(max(1, round(1.0 / bernoulli[0][f"rate{i}"]))))
        elif fam.kind == "periodic" and bernoulli:
            start.append(fam.policy(fam.grid[-1]))  # it never transmits there: its longest period
        else:
            start.append(fam.policy(fam.grid[len(fam.grid) // 4]))
    return start


def _iterate(cm, fams: list[StrategyFamily], start: list[SchedulingPolicy], s: SearchSettings, max_iter: int):
    """Gauss-Seidel best responses until both repeat within the search's resolution (module docstring)."""
    pols = list(start)
    history = [tuple(p.to_dict() for p in pols)]
    searches: list[BestResponseSearch] = []
    simulated = 0
    it = 0
    for it in range(1, max_iter + 1):
        moved = False
        searches = []
        for player in (1, 2):
            fam = fams[player - 1]
            br = search_best_response(cm, fam, player, pols[2 - player], s)
            simulated += br.pairs
            searches.append(br)
            x_old, x_new = fam.value(pols[player - 1]), fam.value(br.policy)
            if fam.discrete:
                moved = moved or x_new != x_old
            elif abs(x_new - x_old) > br.resolution * (1.0 + 1e-9):
                moved = True
                if it > UNDAMPED_ITERATIONS:
                    x_new = x_old + 0.5 * (x_new - x_old)
            pols[player - 1] = fam.policy(x_new)
        history.append(tuple(p.to_dict() for p in pols))
        if not moved:
            return pols, searches, history, simulated, True, it
    return pols, searches, history, simulated, False, it


def _check_weights(weights: Any, classes: tuple[str, str], n: int) -> tuple[Any, Any]:
    """The players' weights, each ``None`` or a checked n×n matrix of a threshold player."""
    if not (isinstance(weights, (tuple, list)) and len(weights) == 2):
        raise PolicyError(f"weights must be a pair (S1 or None, S2 or None), got {weights!r}")
    out = []
    for i, (kind, w) in enumerate(zip(classes, weights), start=1):
        if w is None:
            out.append(None)
            continue
        if kind != "threshold":
            raise PolicyError(f"weights[{i - 1}] applies to a threshold player; player {i} is {kind}")
        try:
            policy = Threshold(0.0, w)
        except PolicyError as exc:
            raise PolicyError(f"weights[{i - 1}]: {exc}") from None
        out.append(policy.weight_matrix(n, f"weights[{i - 1}]"))
    return out[0], out[1]


def solve_thresholds(
    game: Game,
    policy: Any = "threshold",
    *,
    paths: int = DEFAULT_THRESHOLD_PATHS,
    steps: int = DEFAULT_THRESHOLD_STEPS,
    burn_in: int | None = None,
    seed: int = 0,
    rtol: float = EPSILON_RTOL,
    epsilon: float | None = None,
    max_period: int | None = None,
    max_iter: int = MAX_ITERATIONS,
    executor: Any = None,
    progress: bool | None = None,
    weights: tuple[Any, Any] = (None, None),
) -> ThresholdSolveResult:
    """The ε-equilibrium of the game with a threshold player, with its statistical evidence (module docstring).

    Parameters
    ----------
    game : Game
    policy : str or (str, str)
        ``"threshold"`` (both players) or each player's class, one of them ``"threshold"``:
        ``("threshold", "bernoulli")``, ``("periodic", "threshold")``, ...
    paths, steps : int
        Monte Carlo paths and measured steps per path of every batch (defaults
        :data:`DEFAULT_THRESHOLD_PATHS`, :data:`DEFAULT_THRESHOLD_STEPS`).
    burn_in : int, optional
        Discarded steps per path (default ``steps // 10``).
    seed : int
        Seed of the search's batches; the evidence uses ``seed + 1`` (default 0: runs repeat).
    rtol : float
        ``ε_i = rtol · max(1, |J_i|)`` (default :data:`EPSILON_RTOL`).
    epsilon : float, optional
        An absolute ``ε`` for both players instead.
    max_period : int, optional
        A periodic player's longest period (default as :func:`~nash.schedules.solve_schedules`).
    max_iter : int
        Best-response iterations before giving up.
    executor, progress
        Where the Monte Carlo blocks run (:func:`model.montecarlo.monte_carlo_batch`), and a progress bar.
    weights : (array_like or None, array_like or None)
        Each threshold player's weight ``S_i``, n×n symmetric positive definite (``None``: the
        identity); fixed, the search is over ``δ_i``.

    Returns
    -------
    ThresholdSolveResult

    Raises
    ------
    PolicyError
        A bad class pair (no threshold player).
    OptionError
        Bad sizes, seed, ``rtol`` or ``epsilon``.
    InadmissibleError
        A pair of the search has no stationary error.

    Examples
    --------
    >>> from model import load_game
    >>> res = solve_thresholds(load_game("examples/scalar.toml"), paths=50, steps=500)  # doctest: +SKIP
    >>> e = res.equilibria[0]; e.policy1.kind, e.certified  # doctest: +SKIP
    ('threshold', True)
    """
    t0 = time.perf_counter()
    classes = _check_classes(policy)
    s = SearchSettings.checked(paths, steps, burn_in, seed, executor, progress)
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and rtol > 0):
        raise OptionError(f"rtol must be a number > 0, got {rtol!r}")
    if epsilon is not None and not (
        isinstance(epsilon, (int, float)) and math.isfinite(epsilon) and epsilon > 0
    ):
        raise OptionError(f"epsilon must be a number > 0, got {epsilon!r}")
    max_iter = check_int("max_iter", max_iter)
    if max_period is not None:
        max_period = check_int("max_period", max_period)
    if max_period is not None and "periodic" not in classes:
        raise PolicyError("max_period applies to a periodic player: give one of the classes as 'periodic'")
    weights = _check_weights(weights, classes, game.n)
    cm = cost_model(game)
    bernoulli = bernoulli_equilibria(game)
    scales, scale_note = error_scales(cm, game, bernoulli, weights)
    fams = []
    for i, kind in enumerate(classes, start=1):
        K = None
        if kind == "periodic":
            K = max_period if max_period is not None else default_period(game, i, bernoulli)
        fams.append(strategy_family(cm, kind, i, scales[i - 1], K, weights[i - 1]))
    pols, searches, history, simulated, converged, it = _iterate(
        cm, fams, _start(fams, bernoulli), s, max_iter
    )
    final = tuple(pols)
    check_seed = s.seed + 1
    est, gains, cis, devs, eps, checked = _evidence(cm, fams, final, searches, s, check_seed, rtol, epsilon)
    simulated += checked
    certified = bool(converged and cis[0][1] < eps[0] and cis[1][1] < eps[1])
    notes = []
    for i, br in enumerate(searches, start=1):
        if br.at_edge:
            notes.append(
                f"player {i}'s best threshold is at the top of its widened range: a larger one was not tried"
            )
    eq = ThresholdEquilibrium(
        policy1=final[0],
        policy2=final[1],
        J1=est.J1,
        J2=est.J2,
        J1_ci=est.J1_ci,
        J2_ci=est.J2_ci,
        rate1=est.rate1,
        rate2=est.rate2,
        rate1_ci=est.rate1_ci,
        rate2_ci=est.rate2_ci,
        estimation=est.estimation,
        epsilon=eps,
        gains=(gains[0], gains[1]),
        gains_ci=(cis[0], cis[1]),
        best_deviations=(devs[0], devs[1]),
        certified=certified,
        resolution=(searches[0].resolution, searches[1].resolution),
        difference_width=(searches[0].difference_width, searches[1].difference_width),
        cost_width=(searches[0].cost_width, searches[1].cost_width),
        paths=s.paths,
        steps=s.steps,
        burn_in=s.steps // 10 if s.burn_in is None else s.burn_in,
        seed=s.seed,
        check_seed=check_seed,
        check_paths=s.paths * EVIDENCE_PATHS_FACTOR,
        notes=tuple(notes),
    )
    eps_rule = f"{rtol:g} x max(1, |J_i|)" if epsilon is None else f"{epsilon:g} (as given)"
    if certified:
        message = (
            "an epsilon-equilibrium, certified to Monte Carlo precision (both gain intervals below epsilon)"
        )
    elif converged:
        message = (
            "best responses repeat within the search's resolution, but NOT certified: a deviation gain's interval "
            "reaches epsilon (more paths or steps narrow it)"
        )
    else:
        message = (
            f"no equilibrium found: the best responses still moved after {max_iter} iterations (the point shown is "
            "the last one, NOT certified)"
        )
    return ThresholdSolveResult(
        classes=classes,
        equilibria=(eq,),
        bernoulli=tuple(bernoulli),
        success=certified,
        converged=converged,
        message=message,
        iterations=it,
        history=tuple(history),
        scales=scales,
        scale_note=scale_note,
        epsilon_rule=eps_rule,
        paths=s.paths,
        steps=s.steps,
        burn_in=eq.burn_in,
        seed=s.seed,
        simulated_pairs=simulated,
        wall_time_s=time.perf_counter() - t0,
    )
