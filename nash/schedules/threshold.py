"""The game with a threshold (event-triggered) player: best responses by a global search on common random numbers.

At least one player uses a threshold policy (:class:`model.policies.Threshold`, weight ``S = I``);
the other uses a threshold, a Bernoulli or a periodic one.  No cost of a threshold player has a
closed form, so every cost is a Monte Carlo estimate (:func:`model.montecarlo.monte_carlo_batch`),
and an equilibrium is reported as an **ε-equilibrium with statistical evidence**, never as exact.

**Best responses.**  A player's strategy is one number: its threshold ``δ ≥ 0``, its probability
``p`` of not transmitting, or its period ``k``.  Its best response to the other's policy is a
global search over that number with the other's policy fixed:

* every point of a grid — ``δ ∈ s · [0, DELTA_SPAN]`` with ``s = sqrt(tr Σ_ii)`` of the player's
  block of the Bernoulli equilibrium's covariance, ``δ = 0`` included; ``p`` over the admissible
  interval; every period ``1 … K`` — is simulated in **one** batch, so that all of them see the same
  noise (and the same coins of every Bernoulli player): their differences are known far better
  than the costs themselves;
* then a second, finer batch on the same random numbers around the best grid point (threshold and
  Bernoulli players; a period is enumerated), and the best of both batches is the best response.
  A best ``δ`` at the top of the range widens the range (up to :data:`MAX_WIDENINGS` times).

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

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, cost_model
from model.admissible import EDGE_MARGIN
from model.errors import OptionError, PolicyError
from model.names import POLICY_CLASSES
from model.policies import Bernoulli, Periodic, SchedulingPolicy, Threshold
from model.validation import check_int

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
from .results import ThresholdEquilibrium, ThresholdSolveResult

__all__ = [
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

#: The classes a player of the threshold game may use (one of the two must be ``threshold``).
THRESHOLD_CLASSES = POLICY_CLASSES
#: The δ grid spans ``[0, DELTA_SPAN · s]``, ``s`` the player's error scale at the Bernoulli equilibrium.
DELTA_SPAN = 6.0
#: Points of the coarse δ grid.
DELTA_GRID = 25
#: Points of the coarse grid of a Bernoulli player's probability.
BERNOULLI_GRID = 25
#: Points of the fine batch around the best coarse point (it spans one coarse spacing on each side).
REFINE_POINTS = 11
#: How often a best δ at the top of the range doubles the range.
MAX_WIDENINGS = 2
#: Default ``ε_i = EPSILON_RTOL · max(1, |J_i|)``.
EPSILON_RTOL = 1e-3
#: The evidence simulates this many times the search's paths (its intervals are half as wide).
EVIDENCE_PATHS_FACTOR = 4
#: Best-response iterations before giving up.
MAX_ITERATIONS = 30
#: Iterations taken in full before a step moves half-way to the best response.
UNDAMPED_ITERATIONS = 6
#: A Bernoulli player's probabilities stay this share of the admissible interval below its edge.
BERNOULLI_EDGE_SHARE = 0.02


@dataclass(frozen=True, eq=False)
class _Family:
    """One player's strategies: a number ``x`` and the policy it stands for."""

    kind: str
    grid: np.ndarray
    lo: float
    hi: float

    def policy(self, x: float) -> SchedulingPolicy:
        if self.kind == "threshold":
            return Threshold(float(x))
        if self.kind == "bernoulli":
            return Bernoulli(float(min(max(x, 0.0), 1.0)))
        return Periodic(int(np.rint(x)))

    def value(self, pol: SchedulingPolicy) -> float:
        if isinstance(pol, Threshold):
            return pol.delta
        if isinstance(pol, Bernoulli):
            return pol.p
        return float(pol.period)

    @property
    def discrete(self) -> bool:
        return self.kind == "periodic"


@dataclass(frozen=True, eq=False)
class BestResponseSearch:
    """One player's global best response to a fixed policy of the other, on common random numbers.

    Attributes
    ----------
    player : int
    opponent : SchedulingPolicy
    policy : SchedulingPolicy
        The best response.
    value : float
        The player's own cost there (``J1`` for player 1, ``J2`` for player 2).
    grid, fine : ndarray
        The parameter values of the coarse and the fine batch (``fine`` empty for a periodic player).
    costs, fine_costs : ndarray
        The player's own cost at each.
    resolution : float
        Spacing of the fine batch (1 for periods): best responses closer than this are the same.
    difference_width : float
        Median width of the 99 % intervals of ``J(x) − J(best)`` over the fine batch (the coarse one for a
        periodic player): how precisely the search compares nearby strategies.
    cost_width : float
        Width of the 99 % interval of the cost at the best response itself (without common random numbers).
    at_edge : bool
        The best point is the top of the range after every widening.
    pairs : int
        Pairs simulated.
    """

    player: int
    opponent: SchedulingPolicy
    policy: SchedulingPolicy
    value: float
    grid: np.ndarray
    costs: np.ndarray
    fine: np.ndarray
    fine_costs: np.ndarray
    resolution: float
    difference_width: float
    cost_width: float
    at_edge: bool
    pairs: int


@dataclass(frozen=True)
class _Settings:
    paths: int
    steps: int
    burn_in: int | None
    seed: int
    executor: Any
    progress: bool | None


def _batch(cm, pairs, s: _Settings, seed: int):
    return cm.estimate_batch(
        pairs,
        paths=s.paths,
        steps=s.steps,
        burn_in=s.burn_in,
        seed=seed,
        executor=s.executor,
        progress=s.progress,
    )


def _pair(player: int, own: SchedulingPolicy, opponent: SchedulingPolicy):
    return (own, opponent) if player == 1 else (opponent, own)


def _own(batch, player: int) -> np.ndarray:
    """The costs as the player minimises them: ``J1``, or ``−J2``."""
    return batch.J1 if player == 1 else -batch.J2


def _widths(batch, player: int, best: int) -> tuple[float, float]:
    w = []
    for k in range(len(batch)):
        if k != best:
            _, (lo, hi) = batch.difference(k, best, player)
            w.append(hi - lo)
    est = batch.estimate(best)
    ci = est.J1_ci if player == 1 else est.J2_ci
    return (float(np.median(w)) if w else 0.0), float(ci[1] - ci[0])


def _search(cm, fam: _Family, player: int, opponent: SchedulingPolicy, s: _Settings) -> BestResponseSearch:
    grid = fam.grid
    pairs_done = 0
    widenings = 0
    while True:
        coarse = _batch(cm, [_pair(player, fam.policy(x), opponent) for x in grid], s, s.seed)
        pairs_done += len(grid)
        f = _own(coarse, player)
        i = int(np.argmin(f))
        at_edge = fam.kind == "threshold" and i == len(grid) - 1
        if not at_edge or widenings >= MAX_WIDENINGS:
            break
        widenings += 1
        grid = np.linspace(0.0, 2.0 * grid[-1], len(grid))
    sign = 1.0 if player == 1 else -1.0
    if fam.discrete:
        dw, cw = _widths(coarse, player, i)
        return BestResponseSearch(
            player=player,
            opponent=opponent,
            policy=fam.policy(grid[i]),
            value=float(sign * f[i]),
            grid=grid,
            costs=sign * f,
            fine=np.array([]),
            fine_costs=np.array([]),
            resolution=1.0,
            difference_width=dw,
            cost_width=cw,
            at_edge=False,
            pairs=pairs_done,
        )
    step = float(grid[1] - grid[0])
    hi = grid[-1] if fam.kind == "threshold" else fam.hi
    fine = np.linspace(max(fam.lo, grid[i] - step), min(hi, grid[i] + step), REFINE_POINTS)
    refined = _batch(cm, [_pair(player, fam.policy(x), opponent) for x in fine], s, s.seed)
    pairs_done += len(fine)
    g = _own(refined, player)
    j = int(np.argmin(g))
    # Both batches share the random numbers: their means compare as those of one batch.
    if f[i] < g[j]:
        x, v = float(grid[i]), float(f[i])
    else:
        x, v = float(fine[j]), float(g[j])
    dw, cw = _widths(refined, player, j)
    return BestResponseSearch(
        player=player,
        opponent=opponent,
        policy=fam.policy(x),
        value=sign * v,
        grid=grid,
        costs=sign * f,
        fine=fine,
        fine_costs=sign * g,
        resolution=float(fine[1] - fine[0]),
        difference_width=dw,
        cost_width=cw,
        at_edge=bool(at_edge),
        pairs=pairs_done,
    )


def _bernoulli_edge(cm, player: int) -> float:
    """The largest probability of keeping silent of a Bernoulli player against a finite threshold player.

    The threshold player's block stays bounded, so the pair's error is stationary when the Bernoulli
    player's own block is: ``p ρ(Φ_ii)² < 1`` (:func:`model.montecarlo.check_divergence`).  Below the edge
    by :data:`BERNOULLI_EDGE_SHARE`, where the error's variance (and the Monte Carlo's) grows without bound.
    """
    em = cm.error_model
    radius = float(np.max(np.abs(np.linalg.eigvals(em.Phi_block(player, player)))))
    if radius**2 < 1.0 - EDGE_MARGIN:
        return 1.0
    return (1.0 - EDGE_MARGIN) / radius**2 * (1.0 - BERNOULLI_EDGE_SHARE)


def _scales(cm, game: Game, bernoulli: list[dict[str, Any]]) -> tuple[tuple[float, float], str]:
    """Each player's error scale ``sqrt(tr Σ_ii)`` at the Bernoulli equilibrium (the δ grid's unit)."""
    n = game.n
    if bernoulli:
        Sigma = cm.evaluate_policies(Bernoulli(bernoulli[0]["p"]), Bernoulli(bernoulli[0]["q"])).Sigma
        how = "sqrt(tr Sigma_ii) at the Bernoulli equilibrium"
    else:
        # Without a Bernoulli equilibrium: the error one step of noise leaves (the grid is widened if too short).
        Sigma = cm.error_model.W * 10.0
        how = "sqrt(10 tr W_ii) (the Bernoulli game has no certified equilibrium)"
    scales = []
    for i in range(2):
        block = Sigma[i * n : (i + 1) * n, i * n : (i + 1) * n]
        scales.append(float(math.sqrt(max(np.trace(block), 1e-300))))
    return (scales[0], scales[1]), how


def _family(cm, kind: str, player: int, scale: float, K: int | None) -> _Family:
    if kind == "threshold":
        return _Family(kind, np.linspace(0.0, DELTA_SPAN * scale, DELTA_GRID), 0.0, math.inf)
    if kind == "periodic":
        assert K is not None
        return _Family(kind, np.arange(1, K + 1, dtype=float), 1.0, float(K))
    # A Bernoulli player meets a threshold player (the threshold game has at least one).
    edge = _bernoulli_edge(cm, player)
    return _Family(kind, np.linspace(0.0, edge, BERNOULLI_GRID), 0.0, edge)


def best_response_search(
    game: Game,
    player: int,
    own_class: str,
    opponent: SchedulingPolicy,
    *,
    paths: int = DEFAULT_THRESHOLD_PATHS,
    steps: int = DEFAULT_THRESHOLD_STEPS,
    burn_in: int | None = None,
    seed: int = 0,
    scale: float | None = None,
    max_period: int | None = None,
    executor: Any = None,
    progress: bool | None = None,
) -> BestResponseSearch:
    """One player's best response in its class to a fixed policy of the other (see the module docstring).

    Parameters
    ----------
    game : Game
    player : {1, 2}
    own_class : {"threshold", "bernoulli", "periodic"}
        The player's class; the pair must hold a threshold player (``own_class`` or ``opponent``).
    opponent : SchedulingPolicy
        The other player's policy.
    paths, steps, burn_in, seed
        The Monte Carlo of every batch (:func:`model.montecarlo.monte_carlo_batch`).
    scale : float, optional
        The δ grid's unit (default ``sqrt(tr Σ_ii)`` at the Bernoulli equilibrium).
    max_period : int, optional
        A periodic player's longest period (default as :func:`~nash.schedules.solve_schedules`).
    executor, progress
        Where the Monte Carlo blocks run, and a progress bar.

    Returns
    -------
    BestResponseSearch

    Raises
    ------
    PolicyError
        A bad class or player, or a pair without a threshold player.
    OptionError
        Bad Monte Carlo sizes or seed.
    """
    if player not in (1, 2):
        raise PolicyError(f"player must be 1 or 2, got {player!r}")
    if own_class not in THRESHOLD_CLASSES:
        raise PolicyError(f"own_class must be one of {list(THRESHOLD_CLASSES)}, got {own_class!r}")
    if own_class != "threshold" and not isinstance(opponent, Threshold):
        raise PolicyError("the threshold game needs a threshold player: own_class or the opponent")
    s = _settings(paths, steps, burn_in, seed, executor, progress)
    cm = cost_model(game)
    bern = (
        _bernoulli_equilibria(game)
        if scale is None or (own_class == "periodic" and max_period is None)
        else []
    )
    if scale is None:
        scales, _ = _scales(cm, game, bern)
        scale = scales[player - 1]
    K = None
    if own_class == "periodic":
        K = max_period if max_period is not None else _periods(game, player, bern)
    fam = _family(cm, own_class, player, scale, K)
    return _search(cm, fam, player, opponent, s)


def _settings(paths, steps, burn_in, seed, executor, progress) -> _Settings:
    return _Settings(
        paths=check_int("paths", paths),
        steps=check_int("steps", steps),
        burn_in=None if burn_in is None else check_int("burn_in", burn_in, 0),
        seed=check_int("seed", seed, 0),
        executor=executor,
        progress=progress,
    )


def _bernoulli_equilibria(game: Game) -> list[dict[str, Any]]:
    from ..equilibrium import solve

    return [
        {"p": e.p, "q": e.q, "J1": e.J1, "J2": e.J2, "rate1": 1.0 - e.p, "rate2": 1.0 - e.q}
        for e in solve(game).equilibria
        if e.certified
    ]


def _periods(game: Game, player: int, bernoulli: list[dict[str, Any]]) -> int:
    from .game import default_max_periods

    classes = ("periodic", "bernoulli") if player == 1 else ("bernoulli", "periodic")
    ks, _ = default_max_periods(game, classes, bernoulli)
    return int(ks[player - 1])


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


def _evidence(cm, fams, pols, searches, s: _Settings, check_seed: int, rtol: float, epsilon):
    """The deviation gains of both players on independent random numbers (see the module docstring)."""
    s = _Settings(s.paths * EVIDENCE_PATHS_FACTOR, s.steps, s.burn_in, s.seed, s.executor, s.progress)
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
        batch = _batch(cm, [pols] + [_pair(player, fam.policy(x), other) for x in xs], s, check_seed)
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


def _start(fams: list[_Family], bernoulli: list[dict[str, Any]]) -> list[SchedulingPolicy]:
    """Each player's Bernoulli equilibrium policy where its class has it, else a threshold a quarter up its grid."""
    start: list[SchedulingPolicy] = []
    for i, fam in enumerate(fams, start=1):
        if fam.kind == "bernoulli" and bernoulli:
            start.append(Bernoulli(bernoulli[0]["p" if i == 1 else "q"]))
        elif fam.kind == "periodic" and bernoulli:
            start.append(Periodic(max(1, round(1.0 / bernoulli[0][f"rate{i}"]))))
        else:
            start.append(fam.policy(fam.grid[len(fam.grid) // 4]))
    return start


def _iterate(cm, fams: list[_Family], start: list[SchedulingPolicy], s: _Settings, max_iter: int):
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
            br = _search(cm, fam, player, pols[2 - player], s)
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
    s = _settings(paths, steps, burn_in, seed, executor, progress)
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
    cm = cost_model(game)
    bernoulli = _bernoulli_equilibria(game)
    scales, scale_note = _scales(cm, game, bernoulli)
    fams = []
    for i, kind in enumerate(classes, start=1):
        K = None
        if kind == "periodic":
            K = max_period if max_period is not None else _periods(game, i, bernoulli)
        fams.append(_family(cm, kind, i, scales[i - 1], K))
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
