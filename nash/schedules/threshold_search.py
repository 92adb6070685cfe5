"""A best response in the game with a threshold player: a global search on common random numbers.

At least one player uses a threshold policy (:class:`model.policies.Threshold`, its weight ``S`` fixed);
the other uses a threshold, a Bernoulli or a periodic one.  No cost of a threshold player has a
closed form, so every cost is a Monte Carlo estimate (:func:`model.montecarlo.monte_carlo_batch`).

A player's strategy is one number (a :class:`StrategyFamily`): its threshold ``δ ≥ 0``, its
probability ``p`` of not transmitting, or its period ``k``; the strategies and the grid of them
are :mod:`nash.schedules.threshold_strategies`.  Its best response to the other's policy is a
global search over that number with the other's policy fixed (:func:`search_best_response`):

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

from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, cost_model
from model.errors import PolicyError
from model.policies import SchedulingPolicy, Threshold
from model.validation import check_int

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
from .threshold_strategies import (
    THRESHOLD_CLASSES,
    StrategyFamily,
    bernoulli_equilibria,
    default_period,
    error_scales,
    strategy_family,
)

__all__ = [
    "MAX_WIDENINGS",
    "REFINE_POINTS",
    "BestResponseSearch",
    "SearchSettings",
    "best_response_search",
    "ordered_pair",
    "search_best_response",
]

#: Points of the fine batch around the best coarse point (it spans one coarse spacing on each side).
REFINE_POINTS = 11
#: How often a best δ at the top of the range doubles the range.
MAX_WIDENINGS = 2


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
