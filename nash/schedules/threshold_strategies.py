"""A player's strategies in the game with a threshold player, and the grid its best response searches.

A player's strategy is one number (a :class:`StrategyFamily`): its threshold ``δ ≥ 0``, its
probability ``p`` of not transmitting, or its period ``k``.  The best-response search
(:mod:`nash.schedules.threshold_search`) simulates a coarse grid of it (:func:`strategy_family`):

* ``δ ∈ s · [0, DELTA_SPAN]``, :data:`DELTA_GRID` points, ``s = sqrt(tr S_i Σ_ii)`` the player's
  error scale at the Bernoulli game's equilibrium (:func:`error_scales`, :func:`bernoulli_equilibria`;
  ``sqrt(10 tr S_i W_ii)`` when that game has no certified equilibrium);
* ``p`` over the admissible interval, :data:`BERNOULLI_GRID` points, up to
  :data:`BERNOULLI_EDGE_SHARE` below the edge where the player's error stops being stationary;
* every period ``1 … K``, ``K`` the longest (by default as the periodic game takes it,
  :func:`default_period`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game
from model.admissible import EDGE_MARGIN
from model.errors import PolicyError
from model.names import POLICY_CLASSES
from model.policies import Bernoulli, Periodic, SchedulingPolicy, Threshold

__all__ = [
    "BERNOULLI_GRID",
    "DELTA_GRID",
    "DELTA_SPAN",
    "THRESHOLD_CLASSES",
    "StrategyFamily",
    "bernoulli_equilibria",
    "default_period",
    "error_scales",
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
    from .ranges import default_max_periods

    classes = ("periodic", "bernoulli") if player == 1 else ("bernoulli", "periodic")
    ks, _ = default_max_periods(game, classes, bernoulli)
    return int(ks[player - 1])
