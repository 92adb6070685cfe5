"""What the game of scheduling policies returns: its equilibria, certified over a range of periods."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from model.policies import SchedulingPolicy

__all__ = ["ScheduleEquilibrium", "ScheduleMixed", "ScheduleSolveResult"]


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class ScheduleEquilibrium:
    """One pure equilibrium of the game of scheduling policies, with its certificate.

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
        The equilibrium policies (with both players periodic, player 1's offset is 0: only the
        relative phase matters).
    J1, J2 : float
        Both players' costs there.
    rate1, rate2 : float
        Transmissions per step.
    rho : float
        Spectral radius of the pair's period map.
    gains : (float, float)
        The most each player gains by a deviation in its range (0 to rounding at an equilibrium).
    best_deviations : (SchedulingPolicy, SchedulingPolicy)
        Where each player's best deviation lies (its own policy when it has none better).
    certified : bool
        Neither gain exceeds its tolerance.
    tolerance : (float, float)
        ``rtol · max(1, |J|)`` of each player.
    scope : str
        What the certificate covers, e.g. ``"player 1: periods 1..7, every offset; player 2: q in [0, 0.91]"``.
    notes : tuple of str
        E.g. a best deviation at the end of a player's range (a longer period is not checked).
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    J1: float
    J2: float
    rate1: float
    rate2: float
    rho: float
    gains: tuple[float, float]
    best_deviations: tuple[SchedulingPolicy, SchedulingPolicy]
    certified: bool
    tolerance: tuple[float, float]
    scope: str
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The equilibrium as JSON-ready values.

        Returns
        -------
        dict
            ``policy1``, ``policy2`` (each ``{"kind", ...}``), ``J1``, ``J2``, ``rate1``, ``rate2``, ``rho``,
            ``certified``, ``gains``, ``best_deviations``, ``tolerance``, ``scope``, ``notes``.
        """
        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "J1": self.J1,
            "J2": self.J2,
            "rate1": self.rate1,
            "rate2": self.rate2,
            "rho": self.rho,
            "certified": self.certified,
            "gains": [_num(g) for g in self.gains],
            "best_deviations": [p.to_dict() for p in self.best_deviations],
            "tolerance": list(self.tolerance),
            "scope": self.scope,
            "notes": list(self.notes),
        }

    def format(self) -> str:
        """Two or three lines: the policies and costs, the certificate.

        Returns
        -------
        str
        """
        tag = "CERTIFIED" if self.certified else "not certified"
        lines = [
            (
                f"  player 1 {self.policy1.label()}, player 2 {self.policy2.label()}   J1 = {self.J1:.10g}  "
                f"J2 = {self.J2:.10g}   rates {self.rate1:.6g}, {self.rate2:.6g}   {tag}"
            ),
            (
                f"      deviation gains: player 1 {max(self.gains[0], 0.0):.3g}, player 2 {max(self.gains[1], 0.0):.3g}"
                f"   rho = {self.rho:.6g}   over {self.scope}"
            ),
        ]
        lines += [f"      note: {n}" for n in self.notes]
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class ScheduleMixed:
    """The mixed equilibrium of the finite game of schedules (when it has no pure one).

    Attributes
    ----------
    player1, player2 : tuple of (SchedulingPolicy, float)
        Each player's support: its policies and their weights (above 1e-9).
    J1, J2 : float
        Expected costs.
    gap : float
        The largest gain of a pure deviation in the finite game (zero to rounding).
    lower, upper : float
        Pure max-min and min-max of its strategic part: ``upper > lower`` certifies no pure equilibrium.
    strategies : (int, int)
        How many strategies each player had.
    """

    player1: tuple[tuple[SchedulingPolicy, float], ...]
    player2: tuple[tuple[SchedulingPolicy, float], ...]
    J1: float
    J2: float
    gap: float
    lower: float
    upper: float
    strategies: tuple[int, int]

    def to_dict(self) -> dict[str, Any]:
        """The mixed equilibrium as JSON-ready values.

        Returns
        -------
        dict
            ``player1``, ``player2`` (lists of ``{"policy", "weight"}`` and, for a periodic policy, its
            ``period`` and ``offset``), ``J1``, ``J2``, ``gap``, ``lower``, ``upper``, ``strategies``.
        """

        def support(s):
            return [{**p.to_dict(), "policy": p.to_dict(), "weight": w} for p, w in s]

        return {
            "player1": support(self.player1),
            "player2": support(self.player2),
            "J1": self.J1,
            "J2": self.J2,
            "gap": self.gap,
            "lower": self.lower,
            "upper": self.upper,
            "strategies": list(self.strategies),
        }

    def format(self) -> str:
        """The supports and the expected costs.

        Returns
        -------
        str
        """
        lines = [
            (
                f"mixed equilibrium of the finite game ({self.strategies[0]} x {self.strategies[1]} strategies): "
                f"E[J1] = {self.J1:.10g}  E[J2] = {self.J2:.10g}   pure gap {max(self.upper - self.lower, 0.0):.3g}  "
                f"deviation gap {self.gap:.2g}"
            )
        ]
        for i, s in ((1, self.player1), (2, self.player2)):
            lines.append(f"    player {i}: " + ", ".join(f"{p.label()} w {w:.3g}" for p, w in s))
        return "\n".join(lines)


@dataclass(frozen=True)
class ScheduleSolveResult:
    """Every pure equilibrium of the game of scheduling policies found, or its mixed one, beside the Bernoulli game's.

    Attributes
    ----------
    classes : (str, str)
        Each player's policy class.
    equilibria : tuple of ScheduleEquilibrium
        The pure equilibria, each certified over ``max_periods``.
    mixed : ScheduleMixed or None
        The mixed equilibrium of the finite game when there is no pure one.
    max_periods : (int or None, int or None)
        The range of each periodic player's periods (``None`` for a Bernoulli player).
    range_note : str
        How the range was chosen.
    bernoulli : tuple of dict
        The Bernoulli game's certified equilibria (``p``, ``q``, ``J1``, ``J2``, ``rate1``, ``rate2``), for
        comparison.
    success : bool
        A certified pure equilibrium, or a mixed one.
    message : str
    evaluations : int
        Exact evaluations of schedule pairs.
    wall_time_s : float
    options : dict
        The settings the search used (``max_period``, ``rtol``).
    """

    classes: tuple[str, str]
    equilibria: tuple[ScheduleEquilibrium, ...]
    mixed: ScheduleMixed | None
    max_periods: tuple[int | None, int | None]
    range_note: str
    bernoulli: tuple[dict[str, float], ...]
    success: bool
    message: str
    evaluations: int
    wall_time_s: float
    options: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-ready values.

        Returns
        -------
        dict
            ``classes``, ``equilibria``, ``mixed``, ``max_periods``, ``range_note``, ``bernoulli``,
            ``success``, ``message``, ``evaluations``, ``wall_time_s``.
        """
        return {
            "classes": list(self.classes),
            "equilibria": [e.to_dict() for e in self.equilibria],
            "mixed": None if self.mixed is None else self.mixed.to_dict(),
            "max_periods": list(self.max_periods),
            "range_note": self.range_note,
            "bernoulli": list(self.bernoulli),
            "success": self.success,
            "message": self.message,
            "evaluations": self.evaluations,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The result as text: the equilibria with their certificates, the mixed one, the Bernoulli game's.

        Parameters
        ----------
        game_name : str, optional
            Named on the first line.

        Returns
        -------
        str
        """
        lines = []
        if game_name is not None:
            lines.append(
                f"game: {game_name}   policies: player 1 {self.classes[0]}, player 2 {self.classes[1]}"
            )
        lines.append(self.message)
        lines.append(f"range: {self.range_note}")
        lines += [e.format() for e in self.equilibria]
        if self.mixed is not None:
            lines.append(self.mixed.format())
        for b in self.bernoulli:
            lines.append(
                f"beside it, the Bernoulli equilibrium: p* = {b['p']:.6g}  q* = {b['q']:.6g}   J1 = {b['J1']:.10g}  "
                f"J2 = {b['J2']:.10g}   rates {b['rate1']:.6g}, {b['rate2']:.6g}"
            )
        lines.append(
            f"{self.evaluations} exact evaluations of schedule pairs; wall time {self.wall_time_s:.3f} s"
        )
        return "\n".join(lines)
