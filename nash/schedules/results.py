"""What the game of scheduling policies returns: its equilibria, certified over a range of periods."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from model.policies import SchedulingPolicy

__all__ = [
    "ScheduleEquilibrium",
    "ScheduleMixed",
    "ScheduleSolveResult",
    "ThresholdEquilibrium",
    "ThresholdSolveResult",
]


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
        lines = _head(game_name, self.classes, self.message)
        lines.append(f"range: {self.range_note}")
        lines += [e.format() for e in self.equilibria]
        if self.mixed is not None:
            lines.append(self.mixed.format())
        lines += _beside_bernoulli(self.bernoulli)
        lines.append(
            f"{self.evaluations} exact evaluations of schedule pairs; wall time {self.wall_time_s:.3f} s"
        )
        return "\n".join(lines)


def _head(game_name: str | None, classes: tuple[str, str], message: str) -> list[str]:
    """The first lines of a policy game's text: the game and its classes, then the verdict."""
    lines = []
    if game_name is not None:
        lines.append(f"game: {game_name}   policies: player 1 {classes[0]}, player 2 {classes[1]}")
    return [*lines, message]


def _beside_bernoulli(bernoulli) -> list[str]:
    """The Bernoulli game's certified equilibria, one line each, as every policy game prints them."""
    return [
        f"beside it, the Bernoulli equilibrium: p* = {b['p']:.6g}  q* = {b['q']:.6g}   J1 = {b['J1']:.10g}  "
        f"J2 = {b['J2']:.10g}   rates {b['rate1']:.6g}, {b['rate2']:.6g}"
        for b in bernoulli
    ]


def _pair(ci: tuple[float, float]) -> list[float]:
    return [float(ci[0]), float(ci[1])]


@dataclass(frozen=True)
class ThresholdEquilibrium:
    """An ε-equilibrium of the game with a threshold player, with its Monte Carlo evidence (never exact).

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
        The policies where the best-response iteration stopped.
    J1, J2 : float
        Both costs there, simulated on the evidence's random numbers.
    J1_ci, J2_ci, rate1_ci, rate2_ci : (float, float)
        Their 99 % intervals.
    rate1, rate2 : float
        Transmissions per step.
    estimation : float
        ``J̃* + E tr(Λ̃ e e')``.
    epsilon : (float, float)
        Each player's ``ε``.
    gains : (float, float)
        The largest deviation gain of each player on its search grid (player 1: ``J1`` at the point minus
        ``J1`` at its best deviation; player 2: ``J2`` at its best deviation minus ``J2`` at the point).
    gains_ci : ((float, float), (float, float))
        Their 99 % common-random-number intervals.
    best_deviations : (SchedulingPolicy, SchedulingPolicy)
        Where each gain was found.
    certified : bool
        Both gain intervals' upper ends lie below ``ε`` ("certified to Monte Carlo precision").
    resolution : (float, float)
        Each player's search resolution (fine spacing; 1 for periods).
    difference_width, cost_width : (float, float)
        Median width of the search's 99 % intervals of cost differences, and the width of the cost's own
        interval at the best response: how much the common random numbers buy.
    paths, steps, burn_in, seed, check_seed : int
        The Monte Carlo of the search (``seed``) and of the evidence (``check_seed``).
    check_paths : int
        The evidence's paths (more than the search's).
    notes : tuple of str
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    J1: float
    J2: float
    J1_ci: tuple[float, float]
    J2_ci: tuple[float, float]
    rate1: float
    rate2: float
    rate1_ci: tuple[float, float]
    rate2_ci: tuple[float, float]
    estimation: float
    epsilon: tuple[float, float]
    gains: tuple[float, float]
    gains_ci: tuple[tuple[float, float], tuple[float, float]]
    best_deviations: tuple[SchedulingPolicy, SchedulingPolicy]
    certified: bool
    resolution: tuple[float, float]
    difference_width: tuple[float, float]
    cost_width: tuple[float, float]
    paths: int
    steps: int
    burn_in: int
    seed: int
    check_seed: int
    check_paths: int = 0
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The equilibrium as JSON-ready values.

        Returns
        -------
        dict
            ``policy1``, ``policy2`` (each ``{"kind", "delta" | "p" | "period", ...}``), ``J1``, ``J2``, ``J1_ci``,
            ``J2_ci``, ``rate1``, ``rate2``, ``rate1_ci``, ``rate2_ci``, ``estimation``, ``epsilon``, ``gains``,
            ``gains_ci``, ``best_deviations``, ``certified``, ``exact`` (always false), ``resolution``,
            ``difference_width``, ``cost_width``, ``paths``, ``steps``, ``burn_in``, ``seed``, ``check_seed``,
            ``check_paths``, ``notes``.
        """
        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "J1": self.J1,
            "J2": self.J2,
            "J1_ci": _pair(self.J1_ci),
            "J2_ci": _pair(self.J2_ci),
            "rate1": self.rate1,
            "rate2": self.rate2,
            "rate1_ci": _pair(self.rate1_ci),
            "rate2_ci": _pair(self.rate2_ci),
            "estimation": self.estimation,
            "epsilon": list(self.epsilon),
            "gains": list(self.gains),
            "gains_ci": [_pair(c) for c in self.gains_ci],
            "best_deviations": [p.to_dict() for p in self.best_deviations],
            "certified": self.certified,
            "exact": False,
            "resolution": list(self.resolution),
            "difference_width": list(self.difference_width),
            "cost_width": list(self.cost_width),
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "seed": self.seed,
            "check_seed": self.check_seed,
            "check_paths": self.check_paths,
            "notes": list(self.notes),
        }

    def format(self) -> str:
        """A few lines: the policies and costs, the evidence of each player.

        Returns
        -------
        str
        """
        tag = "CERTIFIED to Monte Carlo precision" if self.certified else "NOT certified"
        lines = [
            f"  player 1 {self.policy1.label()}, player 2 {self.policy2.label()}   {tag} (an epsilon-equilibrium, not exact)",
            (
                f"      J1 = {self.J1:.8g} [{self.J1_ci[0]:.8g}, {self.J1_ci[1]:.8g}]   J2 = {self.J2:.8g} "
                f"[{self.J2_ci[0]:.8g}, {self.J2_ci[1]:.8g}]   rates {self.rate1:.5f}, {self.rate2:.5f}"
            ),
        ]
        for i in range(2):
            lo, hi = self.gains_ci[i]
            lines.append(
                f"      player {i + 1}: largest deviation gain on its grid {self.gains[i]:.3g}, 99% CI [{lo:.3g}, "
                f"{hi:.3g}] {'<' if hi < self.epsilon[i] else '>='} epsilon {self.epsilon[i]:.3g}  (at "
                f"{self.best_deviations[i].label()}; resolution {self.resolution[i]:.3g}; differences known to "
                f"{self.difference_width[i]:.2g}, the cost itself to {self.cost_width[i]:.2g})"
            )
        lines += [f"      note: {n}" for n in self.notes]
        return "\n".join(lines)


@dataclass(frozen=True)
class ThresholdSolveResult:
    """The ε-equilibrium of the game with a threshold player, beside the Bernoulli game's equilibrium.

    Attributes
    ----------
    classes : (str, str)
    equilibria : tuple of ThresholdEquilibrium
        The point where the best-response iteration stopped, with its evidence (certified or not).
    bernoulli : tuple of dict
        The Bernoulli game's certified equilibria (``p``, ``q``, ``J1``, ``J2``, ``rate1``, ``rate2``).
    success : bool
        An equilibrium certified to Monte Carlo precision.
    converged : bool
        The best responses repeated within the search's resolution.
    message : str
    iterations : int
    history : tuple
        The policies (``to_dict()``) after each iteration, the start first.
    scales : (float, float)
        Each player's error scale, the unit of its δ grid.
    scale_note, epsilon_rule : str
    paths, steps, burn_in, seed : int
    simulated_pairs : int
        Policy pairs simulated in all.
    wall_time_s : float
    """

    classes: tuple[str, str]
    equilibria: tuple[ThresholdEquilibrium, ...]
    bernoulli: tuple[dict[str, float], ...]
    success: bool
    converged: bool
    message: str
    iterations: int
    history: tuple
    scales: tuple[float, float]
    scale_note: str
    epsilon_rule: str
    paths: int
    steps: int
    burn_in: int
    seed: int
    simulated_pairs: int
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-ready values.

        Returns
        -------
        dict
            ``classes``, ``equilibria``, ``bernoulli``, ``success``, ``converged``, ``message``, ``iterations``,
            ``history``, ``scales``, ``scale_note``, ``epsilon_rule``, ``paths``, ``steps``, ``burn_in``, ``seed``,
            ``simulated_pairs``, ``exact`` (false), ``wall_time_s``.
        """
        return {
            "classes": list(self.classes),
            "equilibria": [e.to_dict() for e in self.equilibria],
            "bernoulli": list(self.bernoulli),
            "success": self.success,
            "converged": self.converged,
            "message": self.message,
            "iterations": self.iterations,
            "history": [list(h) for h in self.history],
            "scales": list(self.scales),
            "scale_note": self.scale_note,
            "epsilon_rule": self.epsilon_rule,
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "seed": self.seed,
            "simulated_pairs": self.simulated_pairs,
            "exact": False,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The result as text: SIMULATED, the equilibrium with its evidence, the Bernoulli game's beside it.

        Parameters
        ----------
        game_name : str, optional
            Named on the first line.

        Returns
        -------
        str
        """
        lines = _head(game_name, self.classes, self.message)
        lines.append(
            f"SIMULATED: every cost by Monte Carlo, {self.paths} paths x {self.steps} steps (burn-in {self.burn_in}), "
            f"seed {self.seed} (evidence: seed {self.seed + 1}, "
            f"{self.equilibria[0].check_paths if self.equilibria else 0} paths), common random numbers; epsilon = {self.epsilon_rule}; "
            f"best-response iteration: {self.iterations} iteration(s), "
            f"{'converged' if self.converged else 'NOT converged'}; delta grid unit {self.scale_note}"
        )
        lines += [e.format() for e in self.equilibria]
        lines += _beside_bernoulli(self.bernoulli)
        lines.append(f"{self.simulated_pairs} simulated policy pairs; wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)
