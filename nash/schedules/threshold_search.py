"""A best response in the game with a threshold player: a global search on common random numbers.

At least one player uses a threshold policy (:class:`model.policies.Threshold`, its weight ``S`` fixed);
the other uses a threshold, a Bernoulli or a periodic one.  No cost of a threshold player has a
closed form, so every cost is a Monte Carlo estimate (:func:`model.montecarlo.monte_carlo_batch`).

A player's strategy is one number (a :class:`StrategyFamily`): its threshold ``δ ≥ 0``, its
probability ``p`` of not transmitting, or its period ``k``.  Its best response to the other's
policy is a global search over that number with the other's policy fixed
(:func:`search_best_response`):

* every point of a grid — ``δ ∈ s · [0, DELTA_SPAN]`` with ``s = sqrt(tr Σ_ii)`` of the player's
  block of the Bernoulli equilibrium's covariance, ``δ = 0`` included; ``p`` over the admissible
  interval; every period ``1 … K`` — is simulated in **one** batch, so that all of them see the same
  noise (and the same coins of every Bernoulli player): their differences are known far better
  than the costs themselves;
* then a second, finer batch on the same random numbers around the best grid point (threshold and
  Bernoulli players; a period is enumerated), and the best of both batches is the best response.
  A best ``δ`` at the top of the range widens the range (up to :data:`MAX_WIDENINGS` times).

The equilibrium of that game, by iterating these best responses, and its evidence are
:mod:`nash.schedules.threshold`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, cost_model
from model.admissible import EDGE_MARGIN
from model.errors import PolicyError
from model.names import POLICY_CLASSES
from model.policies import Bernoulli, Periodic, SchedulingPolicy, Threshold
from model.validation import check_int

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS

__all__ = [
    "BERNOULLI_GRID",
    "DELTA_GRID",
    "DELTA_SPAN",
    "MAX_WIDENINGS",
    "REFINE_POINTS",
    "THRESHOLD_CLASSES",
    "BestResponseSearch",
    "SearchSettings",
    "StrategyFamily",
    "bernoulli_equilibria",
    "best_response_search",
    "default_period",
    "error_scales",
    "ordered_pair",
    "search_best_response",
    "strategy_family",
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
#: A Bernoulli player's probabilities stay this share of the admissible interval below its edge.
BERNOULLI_EDGE_SHARE = 0.02


@dataclass(frozen=True, eq=False)
class StrategyFamily:
    """One player's strategies: a number ``x`` and the policy it stands for.

    Attributes
    ----------
    kind : {"threshold", "bernoulli", "periodic"}
        The player's class.
    grid : numpy.ndarray
        The values of ``x`` the search's coarse batch simulates.
    lo, hi : float
        The range of ``x``.
    weight : numpy.ndarray or None
        A threshold player's weight ``S`` (``None``: the identity).
    """

    kind: str
    grid: np.ndarray
    lo: float
    hi: float
    weight: np.ndarray | None = None

    def policy(self, x: float) -> SchedulingPolicy:
        """The policy ``x`` stands for: ``Threshold(x, S)``, ``Bernoulli(x)`` (clipped) or ``Periodic(round(x))``.

        Parameters
        ----------
        x : float
            The strategy's number.

        Returns
        -------
        SchedulingPolicy
        """
        if self.kind == "threshold":
            return Threshold(float(x), self.weight)
        if self.kind == "bernoulli":
            return Bernoulli(float(min(max(x, 0.0), 1.0)))
        return Periodic(int(np.rint(x)))

    def value(self, pol: SchedulingPolicy) -> float:
        """The number of a policy of this family: its ``δ``, ``p`` or period.

        Parameters
        ----------
        pol : SchedulingPolicy
            A policy of the family's class.

        Returns
        -------
        float
        """
        if isinstance(pol, Threshold):
            return pol.delta
        if isinstance(pol, Bernoulli):
            return pol.p
        return float(pol.period)

    @property
    def discrete(self) -> bool:
        """Whether the strategies are periods (enumerated, no fine batch)."""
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
class SearchSettings:
    """The Monte Carlo of every batch of a search, checked.

    Attributes
    ----------
    paths, steps : int
        Paths and measured steps per path.
    burn_in : int or None
        Discarded steps per path (``None``: the batch's default).
    seed : int
        Seed of the batches.
    executor : Any
        Where the Monte Carlo blocks run.
    progress : bool or None
        A progress bar.
    """

    paths: int
    steps: int
    burn_in: int | None
    seed: int
    executor: Any
    progress: bool | None

    @classmethod
    def checked(
        cls, paths: Any, steps: Any, burn_in: Any, seed: Any, executor: Any, progress: bool | None
    ) -> SearchSettings:
        """The settings, each size and the seed checked.

        Parameters
        ----------
        paths, steps : int
            Paths and measured steps per path, ``>= 1``.
        burn_in : int or None
            Discarded steps per path, ``>= 0``.
        seed : int
            ``>= 0``.
        executor, progress
            Passed on as they are.

        Returns
        -------
        SearchSettings

        Raises
        ------
        OptionError
            A size or the seed that is not an integer in range.
        """
        return cls(
            paths=check_int("paths", paths),
            steps=check_int("steps", steps),
            burn_in=None if burn_in is None else check_int("burn_in", burn_in, 0),
            seed=check_int("seed", seed, 0),
            executor=executor,
            progress=progress,
        )

    def batch(self, cm: Any, pairs: list[tuple[SchedulingPolicy, SchedulingPolicy]], seed: int) -> Any:
        """The pairs simulated in one batch on common random numbers (:meth:`model.CostModel.estimate_batch`).

        Parameters
        ----------
        cm : model.CostModel
            The game's cost model.
        pairs : list of (SchedulingPolicy, SchedulingPolicy)
            Player 1's and player 2's policies of each pair.
        seed : int
            The batch's seed.

        Returns
        -------
        model.MonteCarloBatch
        """
        return cm.estimate_batch(
            pairs,
            paths=self.paths,
            steps=self.steps,
            burn_in=self.burn_in,
            seed=seed,
            executor=self.executor,
            progress=self.progress,
        )


def ordered_pair(
    player: int, own: SchedulingPolicy, opponent: SchedulingPolicy
) -> tuple[SchedulingPolicy, SchedulingPolicy]:
    """``(player 1's policy, player 2's policy)`` from one player's own and its opponent's.

    Parameters
    ----------
    player : {1, 2}
        Whose policy ``own`` is.
    own, opponent : SchedulingPolicy
        The player's policy and the other's.

    Returns
    -------
    (SchedulingPolicy, SchedulingPolicy)
    """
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


def search_best_response(
    cm: Any, fam: StrategyFamily, player: int, opponent: SchedulingPolicy, s: SearchSettings
) -> BestResponseSearch:
    """The player's best response in its family to the opponent's policy (see the module docstring).

    Parameters
    ----------
    cm : model.CostModel
        The game's cost model.
    fam : StrategyFamily
        The player's strategies.
    player : {1, 2}
        Whose best response.
    opponent : SchedulingPolicy
        The other player's policy.
    s : SearchSettings
        The Monte Carlo of every batch; each batch uses ``s.seed``.

    Returns
    -------
    BestResponseSearch
    """
    grid = fam.grid
    pairs_done = 0
    widenings = 0
    while True:
        coarse = s.batch(cm, [ordered_pair(player, fam.policy(x), opponent) for x in grid], s.seed)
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
    refined = s.batch(cm, [ordered_pair(player, fam.policy(x), opponent) for x in fine], s.seed)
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


def error_scales(
    cm: Any, game: Game, bernoulli: list[dict[str, Any]], weights: tuple[Any, Any] = (None, None)
) -> tuple[tuple[float, float], str]:
    """Each player's error scale ``sqrt(tr S_i Σ_ii)`` at the Bernoulli equilibrium (the δ grid's unit).

    Parameters
    ----------
    cm : model.CostModel
        The game's cost model.
    game : Game
        The game.
    bernoulli : list of dict
        The Bernoulli game's certified equilibria (:func:`bernoulli_equilibria`); the first is used.
    weights : (array or None, array or None)
        The players' threshold weights ``S_i`` (``None``: the identity).

    Returns
    -------
    scales : (float, float)
        Player 1's and player 2's.
    how : str
        How they were found (``sqrt(10 tr W_ii)``, the error one step of noise leaves, without a
        Bernoulli equilibrium).
    """
    n = game.n
    if bernoulli:
        Sigma = cm.evaluate_policies(Bernoulli(bernoulli[0]["p"]), Bernoulli(bernoulli[0]["q"])).Sigma
        how = "sqrt(tr Sigma_ii) at the Bernoulli equilibrium"
    else:
        # Without a Bernoulli equilibrium: the error one step of noise leaves (the grid is widened if too short).
        Sigma = cm.error_model.W * 10.0
        how = "sqrt(10 tr W_ii) (the Bernoulli game has no certified equilibrium)"
    if any(w is not None for w in weights):
        how = how.replace("tr Sigma_ii", "tr S_i Sigma_ii").replace("tr W_ii", "tr S_i W_ii")
    scales = []
    for i in range(2):
        block = Sigma[i * n : (i + 1) * n, i * n : (i + 1) * n]
        S = np.eye(n) if weights[i] is None else np.asarray(weights[i], dtype=float)
        scales.append(float(math.sqrt(max(float(np.sum(S * block)), 1e-300))))
    return (scales[0], scales[1]), how


def strategy_family(
    cm: Any, kind: str, player: int, scale: float, K: int | None, weight: Any = None
) -> StrategyFamily:
    """A player's strategies in its class, with the grid of the search's coarse batch.

    Parameters
    ----------
    cm : model.CostModel
        The game's cost model.
    kind : {"threshold", "bernoulli", "periodic"}
        The player's class.
    player : {1, 2}
        Which player.
    scale : float
        The δ grid's unit (:func:`error_scales`).
    K : int or None
        A periodic player's longest period (required for ``"periodic"``).
    weight : array_like or None
        A threshold player's weight ``S`` (``None``: the identity).

    Returns
    -------
    StrategyFamily
        ``δ`` in ``[0, DELTA_SPAN · scale]``; periods ``1 … K``; a Bernoulli player's ``p`` up to
        :data:`BERNOULLI_EDGE_SHARE` below the edge where its error stops being stationary.
    """
    if kind == "threshold":
        return StrategyFamily(kind, np.linspace(0.0, DELTA_SPAN * scale, DELTA_GRID), 0.0, math.inf, weight)
    if kind == "periodic":
        if K is None:
            raise PolicyError("a periodic player's strategies need its longest period K")
        return StrategyFamily(kind, np.arange(1, K + 1, dtype=float), 1.0, float(K))
    # A Bernoulli player meets a threshold player (the threshold game has at least one).
    edge = _bernoulli_edge(cm, player)
    return StrategyFamily(kind, np.linspace(0.0, edge, BERNOULLI_GRID), 0.0, edge)


def bernoulli_equilibria(game: Game) -> list[dict[str, Any]]:
    """The Bernoulli game's certified equilibria, as ``p``, ``q``, ``J1``, ``J2``, ``rate1``, ``rate2``.

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    list of dict
        In :func:`nash.solve`'s order.
    """
    from ..equilibrium import solve

    return [
        {"p": e.p, "q": e.q, "J1": e.J1, "J2": e.J2, "rate1": 1.0 - e.p, "rate2": 1.0 - e.q}
        for e in solve(game).equilibria
        if e.certified
    ]


def default_period(game: Game, player: int, bernoulli: list[dict[str, Any]]) -> int:
    """A periodic player's longest period by default, as :func:`~nash.schedules.solve_schedules` takes it.

    Parameters
    ----------
    game : Game
        The game.
    player : {1, 2}
        The periodic player.
    bernoulli : list of dict
        The Bernoulli game's certified equilibria (:func:`bernoulli_equilibria`).

    Returns
    -------
    int
    """
    from .game import default_max_periods

    classes = ("periodic", "bernoulli") if player == 1 else ("bernoulli", "periodic")
    ks, _ = default_max_periods(game, classes, bernoulli)
    return int(ks[player - 1])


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
    s = SearchSettings.checked(paths, steps, burn_in, seed, executor, progress)
    cm = cost_model(game)
    bern = (
        bernoulli_equilibria(game)
        if scale is None or (own_class == "periodic" and max_period is None)
        else []
    )
    if scale is None:
        scales, _ = error_scales(cm, game, bern)
        scale = scales[player - 1]
    K = None
    if own_class == "periodic":
        K = max_period if max_period is not None else default_period(game, player, bern)
    fam = strategy_family(cm, own_class, player, scale, K)
    return search_best_response(cm, fam, player, opponent, s)
