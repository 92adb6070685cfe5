"""What a player's scheduling class buys it: the estimation part of the costs against its transmission rate.

With the other player held at its Bernoulli equilibrium policy, each player's own policy runs over
its Bernoulli class (every probability, a curve), its periodic class (every period up to its
range, points) and, when asked, its threshold class (a grid of thresholds, a curve simulated in one
Monte Carlo batch with common random numbers: its rate and ``E`` are estimates).  The estimation part ``E = J̃* + mean tr(Λ̃ Σ)`` is shared by both costs: player 1
wants it low (its transmissions lower it), player 2 high (its transmissions raise it, ``Λ`` enters
with ``−Λ2``).  At equal rate the class that moves ``E`` further in the player's favour serves it
better; the player's best policy of each class against that opponent says which it prefers, and the
equilibria of both classes are marked.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, cost_model
from model.errors import PolicyError
from model.policies import Bernoulli, Periodic, SchedulingPolicy, Threshold

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
from .game import solve_schedules
from .ranges import default_max_periods

__all__ = ["PlayerTradeoff", "Tradeoff", "tradeoff"]

#: Probabilities of the Bernoulli class's curve.
DEFAULT_TRADEOFF_POINTS = 101
#: Thresholds of the threshold class's curve, over ``[0, THRESHOLD_SPAN · sqrt(tr Σ_ii)]`` at the Bernoulli equilibrium.
THRESHOLD_POINTS = 31
THRESHOLD_SPAN = 6.0


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class PlayerTradeoff:
    """One player's costs over both of its classes, the other held at its Bernoulli equilibrium policy.

    Attributes
    ----------
    player : int
    opponent : SchedulingPolicy
        The other player's policy, held fixed.
    bernoulli_rates, bernoulli_E, bernoulli_J : ndarray
        Over a grid of the player's probability: its rate, the estimation part, its own cost (NaN outside D).
    periods, periodic_rates, periodic_E, periodic_J : ndarray
        Over its periods ``1 … K``.
    best_bernoulli, best_periodic : (SchedulingPolicy, float)
        The player's best policy of each class against the opponent, and its own cost there.
    prefers : str
        ``"bernoulli"`` or ``"periodic"``: the class whose best policy serves it better.
    equilibria : tuple of (str, SchedulingPolicy, float, float)
        Marks: the name of an equilibrium, the player's policy there, its rate and ``E`` there.
    threshold_deltas, threshold_rates, threshold_E, threshold_J : ndarray or None
        Over a grid of the player's threshold (simulated; ``None`` when not asked for).
    best_threshold : (SchedulingPolicy, float) or None
        The threshold of the grid that serves the player best, and its own cost there.
    """

    player: int
    opponent: SchedulingPolicy
    bernoulli_rates: np.ndarray
    bernoulli_E: np.ndarray
    bernoulli_J: np.ndarray
    periods: np.ndarray
    periodic_rates: np.ndarray
    periodic_E: np.ndarray
    periodic_J: np.ndarray
    best_bernoulli: tuple[SchedulingPolicy, float]
    best_periodic: tuple[SchedulingPolicy, float]
    prefers: str
    equilibria: tuple[tuple[str, SchedulingPolicy, float, float], ...]
    threshold_deltas: np.ndarray | None = None
    threshold_rates: np.ndarray | None = None
    threshold_E: np.ndarray | None = None
    threshold_J: np.ndarray | None = None
    best_threshold: tuple[SchedulingPolicy, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The curves and marks as JSON-ready values.

        Returns
        -------
        dict
        """

        def arr(a):
            return [_num(v) for v in np.asarray(a, dtype=float)]

        threshold = None
        if self.threshold_deltas is not None and self.best_threshold is not None:
            threshold = {
                "delta": arr(self.threshold_deltas),
                "rate": arr(self.threshold_rates),
                "E": arr(self.threshold_E),
                "J": arr(self.threshold_J),
                "best": {"policy": self.best_threshold[0].to_dict(), "J": self.best_threshold[1]},
                "exact": False,
            }
        return {
            "player": self.player,
            "opponent": self.opponent.to_dict(),
            "bernoulli": {
                "rate": arr(self.bernoulli_rates),
                "E": arr(self.bernoulli_E),
                "J": arr(self.bernoulli_J),
            },
            "periodic": {
                "period": [int(k) for k in self.periods],
                "rate": arr(self.periodic_rates),
                "E": arr(self.periodic_E),
                "J": arr(self.periodic_J),
            },
            "best_bernoulli": {"policy": self.best_bernoulli[0].to_dict(), "J": self.best_bernoulli[1]},
            "best_periodic": {"policy": self.best_periodic[0].to_dict(), "J": self.best_periodic[1]},
            "threshold": threshold,
            "prefers": self.prefers,
            "equilibria": [
                {"name": n, "policy": p.to_dict(), "rate": r, "E": e} for n, p, r, e in self.equilibria
            ],
        }

    def format(self) -> str:
        """A few lines: the opponent, each class's best policy and which the player prefers.

        Returns
        -------
        str
        """
        cost = "J1" if self.player == 1 else "J2"
        return "\n".join(
            [
                f"player {self.player} against {self.opponent.label()}:",
                f"  best Bernoulli policy {self.best_bernoulli[0].label()}   {cost} = {self.best_bernoulli[1]:.10g}",
                f"  best periodic policy  {self.best_periodic[0].label()}   {cost} = {self.best_periodic[1]:.10g}",
            ]
            + (
                []
                if self.best_threshold is None
                else [
                    (
                        f"  best threshold policy {self.best_threshold[0].label()}   {cost} = "
                        f"{self.best_threshold[1]:.8g} (simulated, on its grid)"
                    )
                ]
            )
            + [f"  prefers the {self.prefers} class"]
        )


@dataclass(frozen=True, eq=False)
class Tradeoff:
    """Both players' trade-offs (see the module docstring).

    Attributes
    ----------
    players : (PlayerTradeoff, PlayerTradeoff)
    bernoulli : (float, float)
        The Bernoulli equilibrium ``(p*, q*)`` the other player is held at.
    max_periods : (int, int)
        Each player's range of periods.
    wall_time_s : float
    range_note : str
        How the ranges were chosen (a default range cut to its work says so).
    """

    players: tuple[PlayerTradeoff, PlayerTradeoff]
    bernoulli: tuple[float, float]
    max_periods: tuple[int, int]
    wall_time_s: float
    range_note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Both players' curves and marks as JSON-ready values.

        Returns
        -------
        dict
            ``players``, ``bernoulli``, ``max_periods``, ``range_note``, ``wall_time_s``.
        """
        return {
            "players": [p.to_dict() for p in self.players],
            "bernoulli": list(self.bernoulli),
            "max_periods": list(self.max_periods),
            "range_note": self.range_note,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """Each player's best policy of each class, and which class it prefers.

        Parameters
        ----------
        game_name : str, optional

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        lines.append(
            f"each player's classes against the other's Bernoulli equilibrium policy (p*, q*) = "
            f"({self.bernoulli[0]:.6g}, {self.bernoulli[1]:.6g}):"
        )
        if self.range_note:
            lines.append(f"range: {self.range_note}")
        lines += [p.format() for p in self.players]
        return "\n".join(lines)


def _player(
    cm, player: int, opponent: SchedulingPolicy, own_eq: float, K: int, points: int, marks, mc
) -> PlayerTradeoff:
    def pair(own):
        return (own, opponent) if player == 1 else (opponent, own)

    def cost(ev):
        return ev.J1 if player == 1 else ev.J2

    better = min if player == 1 else max
    xs = np.linspace(0.0, 1.0, points)
    bern = [cm.evaluate_policies(*pair(Bernoulli(float(x)))) for x in xs]
    per = [cm.evaluate_policies(*pair(Periodic(k))) for k in range(1, K + 1)]

    def column(evs, f):
        return np.array([f(e) if e.admissible else math.nan for e in evs])

    own = cm.evaluate_policies(*pair(Bernoulli(own_eq)))
    best_b = (Bernoulli(own_eq), cost(own))
    admissible = [(cost(e), k) for k, e in enumerate(per, start=1) if e.admissible]
    jp, kp = better(admissible)
    prefers = "periodic" if better(jp, best_b[1]) == jp and jp != best_b[1] else "bernoulli"
    curve: dict[str, Any] = {}
    if mc is not None:
        n = cm.error_model.n
        Sigma = cm.evaluate_policies(*pair(Bernoulli(own_eq))).Sigma
        block = Sigma[(player - 1) * n : player * n, (player - 1) * n : player * n]
        deltas = np.linspace(0.0, THRESHOLD_SPAN * float(np.sqrt(np.trace(block))), THRESHOLD_POINTS)
        batch = cm.estimate_batch([pair(Threshold(float(d))) for d in deltas], **mc)
        Js = batch.J1 if player == 1 else batch.J2
        k = int(np.argmin(Js)) if player == 1 else int(np.argmax(Js))
        best_t = (Threshold(float(deltas[k])), float(Js[k]))
        curve = {
            "threshold_deltas": deltas,
            "threshold_rates": batch.rate_samples[:, player - 1].mean(axis=1),
            "threshold_E": batch.estimation_samples.mean(axis=1),
            "threshold_J": Js,
            "best_threshold": best_t,
        }
        best_class = prefers
        best_J = jp if prefers == "periodic" else best_b[1]
        if better(best_t[1], best_J) == best_t[1] and best_t[1] != best_J:
            best_class = "threshold"
        prefers = best_class
    return PlayerTradeoff(
        **curve,
        player=player,
        opponent=opponent,
        bernoulli_rates=1.0 - xs,
        bernoulli_E=column(bern, lambda e: e.estimation),
        bernoulli_J=column(bern, cost),
        periods=np.arange(1, K + 1),
        periodic_rates=1.0 / np.arange(1, K + 1),
        periodic_E=column(per, lambda e: e.estimation),
        periodic_J=column(per, cost),
        best_bernoulli=best_b,
        best_periodic=(Periodic(kp), jp),
        prefers=prefers,
        equilibria=tuple(marks),
    )


def tradeoff(
    game: Game,
    points: int = DEFAULT_TRADEOFF_POINTS,
    max_period: int | None = None,
    *,
    threshold: bool = False,
    paths: int = DEFAULT_THRESHOLD_PATHS,
    steps: int = DEFAULT_THRESHOLD_STEPS,
    seed: int = 0,
    progress: bool | None = None,
) -> Tradeoff:
    """Both players' estimation part against their own rate, over their classes (see the module docstring).

    Parameters
    ----------
    game : Game
    points : int
        Probabilities of each Bernoulli curve.
    max_period : int, optional
        Each player's longest period (default: as :func:`~nash.schedules.solve_schedules` takes it).
    threshold : bool
        Also the threshold class's curve, by Monte Carlo (one batch of :data:`THRESHOLD_POINTS` thresholds
        with common random numbers per player).
    paths, steps, seed : int
        That Monte Carlo (:func:`model.montecarlo.monte_carlo_batch`).
    progress : bool, optional
        A progress bar.

    Returns
    -------
    Tradeoff

    Raises
    ------
    PolicyError
        The Bernoulli game has no certified equilibrium to hold the other player at.
    OptionError
        ``points`` or ``max_period`` out of range.
    """
    from model.validation import check_int

    from ..equilibrium import solve
    from ..options import check_grid

    t0 = time.perf_counter()
    points = check_grid("points", points)
    eqs = [e for e in solve(game).equilibria if e.certified]
    if not eqs:
        raise PolicyError("the Bernoulli game has no certified equilibrium to hold the other player at")
    p, q = eqs[0].p, eqs[0].q
    if max_period is None:
        # Each curve is one periodic player against a Bernoulli one, and its range is that pair's.
        bern = [{"rate1": 1 - p, "rate2": 1 - q}]
        (K1, _), note1 = default_max_periods(game, ("periodic", "bernoulli"), bern)
        (_, K2), note2 = default_max_periods(game, ("bernoulli", "periodic"), bern)
        range_note = f"{note1}; {note2}"
    else:
        K1 = K2 = check_int("max_period", max_period, 1)
        range_note = f"periods 1..{K1} (as given)"
    cm = cost_model(game)
    eq_b = cm.evaluate_policies(Bernoulli(p), Bernoulli(q))
    out = []
    for player, opponent, own, K in ((1, Bernoulli(q), p, K1), (2, Bernoulli(p), q, K2)):
        marks = [("Bernoulli equilibrium", Bernoulli(own), 1.0 - own, eq_b.estimation)]
        classes = ("periodic", "bernoulli") if player == 1 else ("bernoulli", "periodic")
        for e in solve_schedules(game, classes, max_period=K).equilibria:
            pol = e.policy1 if player == 1 else e.policy2
            ev = cm.evaluate_policies(e.policy1, e.policy2)
            other = e.policy2 if player == 1 else e.policy1
            # Its opponent is at its own best response there, not at the curve's Bernoulli equilibrium.
            name = f"equilibrium, player {player} periodic, player {3 - player} at {other.label()}"
            marks.append((name, pol, pol.rate, ev.estimation))
        mc = {"paths": paths, "steps": steps, "seed": seed, "progress": progress} if threshold else None
        out.append(_player(cm, player, opponent, own, K, points, marks, mc))
    return Tradeoff(
        players=(out[0], out[1]),
        bernoulli=(p, q),
        max_periods=(K1, K2),
        wall_time_s=time.perf_counter() - t0,
        range_note=range_note,
    )
