"""What the efficiency analysis returns (:mod:`nash.analysis.efficiency`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .base import finite_or_none

if TYPE_CHECKING:
    from ..grid import CostGrid

__all__ = ["EfficiencyResult", "EfficiencySweep", "FrontierPoint", "TradePoint"]


@dataclass(frozen=True)
class TradePoint:
    """A point of the set that dominates the equilibrium, best in one stated sense.

    ``gain1 = J1* − J1 ≥ 0`` and ``gain2 = J2 − J2* ≥ 0``; ``value`` is the
    criterion's value (``min(g1, g2)``, ``g1 + g2`` or ``log g1 + log g2``);
    ``polished`` is false when IPOPT did not improve the grid's best point.

    Attributes
    ----------
    sense : {"egalitarian", "utilitarian", "bargaining"}
        The criterion.
    p, q, J1, J2 : float
        The point and its costs.
    gain1, gain2 : float
        Each player's gain over the equilibrium.
    value : float
        The criterion's value.
    rho : float
        ``ρ`` at the point.
    polished : bool
        Whether IPOPT improved the grid's best point.
    """

    sense: str
    p: float
    q: float
    J1: float
    J2: float
    gain1: float
    gain2: float
    value: float
    rho: float
    polished: bool

    def to_dict(self) -> dict[str, Any]:
        """The point, its gains and ``ρ`` as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "sense": self.sense,
            "p": self.p,
            "q": self.q,
            "J1": self.J1,
            "J2": self.J2,
            "gain1": self.gain1,
            "gain2": self.gain2,
            "rho": self.rho,
            "polished": self.polished,
        }

    def line(self, name: str) -> str:
        """One indented line of :meth:`EfficiencyResult.format`: the point, its costs and gains.

        Parameters
        ----------
        name : str
            The label in front.

        Returns
        -------
        str
        """
        return (
            f"  {name:<12} p = {self.p:.6f}  q = {self.q:.6f}   J1 = {self.J1:.8g}  J2 = {self.J2:.8g}   "
            f"gains: player 1 {self.gain1:.6g}, player 2 {self.gain2:.6g}"
        )


@dataclass(frozen=True)
class FrontierPoint:
    """One point of the Pareto frontier of ``(J1, −J2)``: ``min J1`` subject to ``J2 ≥ level``.

    ``weight`` is the constraint's multiplier, the ``α`` of the weighted sum
    ``J1 − α J2`` with the same point (the frontier's slope ``dJ1/dJ2``; NaN
    if the grid's point was kept).  ``dominated_by_grid`` counts grid points
    that dominate it (0 on the frontier).

    Attributes
    ----------
    level : float
        The level ``t`` of ``J2 ≥ t``.
    p, q, J1, J2 : float
        The point and its costs.
    rho : float
        ``ρ`` at the point.
    weight : float
        The multiplier ``α`` (NaN if the grid's point was kept).
    polished : bool
        Whether IPOPT improved the grid's best feasible point.
    dominated_by_grid : int
        Check-grid points that dominate it.
    """

    level: float
    p: float
    q: float
    J1: float
    J2: float
    rho: float
    weight: float
    polished: bool
    dominated_by_grid: int

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values (a NaN weight as ``None``).

        Returns
        -------
        dict
        """
        return {
            "level": self.level,
            "p": self.p,
            "q": self.q,
            "J1": self.J1,
            "J2": self.J2,
            "rho": self.rho,
            "weight": finite_or_none(self.weight),
            "polished": self.polished,
            "dominated_by_grid": self.dominated_by_grid,
        }


@dataclass(frozen=True)
class EfficiencyResult:
    """The efficiency of one equilibrium (see :mod:`nash.analysis.efficiency`).

    Attributes
    ----------
    p, q, J1, J2 : float
        The equilibrium (the disagreement point).
    dominated : bool
        Some admissible point gives both players at least their equilibrium
        payoff and one of them more.
    dominating, utilitarian, bargaining : TradePoint or None
        The dominating set's point with the largest common gain
        ``max min(g1, g2)``, the largest total gain (the smallest bill), and
        the Nash bargaining point; ``None`` when not dominated.
    bill, min_bill : float
        The communication bill ``J1 − J2`` at the equilibrium and its minimum
        over the dominating set.
    overpayment : float
        ``bill / min_bill`` (``inf`` when ``min_bill`` is 0): the price-of-anarchy ratio.
    frontier : tuple of FrontierPoint
        The traced Pareto frontier, by increasing level (empty when not asked for).
    grid, grid_dominating : int
        Points per axis of the check grids, and how many points of the uniform one dominate the equilibrium.
    zoom, zoom_dominating
        ``(p0, p1, q0, q1)`` of the second check grid (``grid`` points per axis), around the
        equilibrium and the dominating points found, and how many of its points dominate the equilibrium.
    ipopt_solves, ipopt_iterations : int
        IPOPT's work over the whole analysis.
    equilibrium_time_s, wall_time_s : float
        Finding and certifying the equilibrium, and everything.
    grid_costs, zoom_costs : CostGrid or None
        The two check grids themselves (the uniform one of the box and the zoom), for the figure;
        not in :meth:`to_dict`.
    """

    p: float
    q: float
    J1: float
    J2: float
    dominated: bool
    dominating: TradePoint | None
    utilitarian: TradePoint | None
    bargaining: TradePoint | None
    bill: float
    min_bill: float
    overpayment: float
    frontier: tuple[FrontierPoint, ...]
    grid: int
    grid_dominating: int
    ipopt_solves: int
    ipopt_iterations: int
    equilibrium_time_s: float
    wall_time_s: float
    zoom: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)
    zoom_dominating: int = 0
    grid_costs: CostGrid | None = field(default=None, repr=False, compare=False)
    zoom_costs: CostGrid | None = field(default=None, repr=False, compare=False)

    @property
    def gain1(self) -> float:
        """Player 1's gain at the common-gain point (0 when not dominated)."""
        return self.dominating.gain1 if self.dominating is not None else 0.0

    @property
    def gain2(self) -> float:
        """Player 2's gain at the common-gain point (0 when not dominated)."""
        return self.dominating.gain2 if self.dominating is not None else 0.0

    def to_dict(self) -> dict[str, Any]:
        """Every field but the check grids, as JSON-ready values.

        Returns
        -------
        dict
        """

        def tp(t: TradePoint | None) -> dict[str, Any] | None:
            return None if t is None else t.to_dict()

        return {
            "equilibrium": {"p": self.p, "q": self.q, "J1": self.J1, "J2": self.J2},
            "dominated": self.dominated,
            "dominating": tp(self.dominating),
            "gain1": self.gain1,
            "gain2": self.gain2,
            "utilitarian": tp(self.utilitarian),
            "bargaining": tp(self.bargaining),
            "bill": self.bill,
            "min_bill": self.min_bill,
            "overpayment": finite_or_none(self.overpayment),
            "frontier": [f.to_dict() for f in self.frontier],
            "grid": self.grid,
            "grid_dominating": self.grid_dominating,
            "zoom": list(self.zoom),
            "zoom_dominating": self.zoom_dominating,
            "ipopt_solves": self.ipopt_solves,
            "ipopt_iterations": self.ipopt_iterations,
            "equilibrium_time_s": self.equilibrium_time_s,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The verdict, the dominating points, the overpayment and the frontier, as text.

        Parameters
        ----------
        game_name : str, optional
            Shown in a first line.

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        lines.append(
            f"equilibrium p* = {self.p:.6f}  q* = {self.q:.6f}   J1 = {self.J1:.8g}  J2 = {self.J2:.8g}   "
            f"communication bill J1 - J2 = {self.bill:.6g}"
        )
        k = self.grid
        zoom = (
            f"a {k}x{k} grid of [{self.zoom[0]:.6g}, {self.zoom[1]:.6g}] x [{self.zoom[2]:.6g}, "
            f"{self.zoom[3]:.6g}] around the equilibrium"
            + (" and the points found" if self.dominated else "")
        )
        if not self.dominated:
            lines.append(
                "NOT DOMINATED: no admissible point gives both players at least their equilibrium payoff "
                f"and one of them more (optimisers started from the {k}x{k} grid of the box; checked on it "
                f"and on {zoom})"
            )
        else:
            counted = (
                f"{self.grid_dominating} of the {k}x{k} grid points of the box and {self.zoom_dominating} "
                f"of {zoom} leave both players better off"
            )
            if self.grid_dominating + self.zoom_dominating == 0:
                counted = (
                    f"found by the optimisers; no point of the {k}x{k} grid of the box nor of {zoom} lies in "
                    "the dominating set, which is narrower than their spacing"
                )
            lines.append(f"DOMINATED: {counted}; points of the dominating set:")
            for name, t in (
                ("common gain", self.dominating),
                ("total gain", self.utilitarian),
                ("bargaining", self.bargaining),
            ):
                if t is not None:
                    lines.append(t.line(name))
            lines.append(
                "  (common gain: max min(g1, g2); total gain: max g1 + g2, the smallest bill; bargaining: "
                "max g1*g2 with the equilibrium as disagreement point)"
            )
            over = (
                "inf (a dominating point needs no communication)"
                if not math.isfinite(self.overpayment)
                else f"{self.overpayment:.6g}"
            )
            lines.append(
                f"overpayment ratio (bill at the equilibrium / smallest bill leaving neither worse off): "
                f"{over}   [{self.bill:.6g} / {self.min_bill:.6g}]"
            )
        if self.frontier:
            bad = sum(f.dominated_by_grid > 0 for f in self.frontier)
            lines.append(
                f"Pareto frontier of (J1, -J2): {len(self.frontier)} points (min J1 s.t. J2 >= t), "
                + (
                    "every one non-dominated on the check grids"
                    if not bad
                    else f"{bad} dominated by a check-grid point (not optimal)"
                )
            )
            step = max(1, len(self.frontier) // 8)
            for f in self.frontier[::step]:
                w = f"{f.weight:.4g}" if math.isfinite(f.weight) else "-"
                lines.append(
                    f"  J2 >= {f.level:<12.6g} p = {f.p:.6f}  q = {f.q:.6f}   J1 = {f.J1:.8g}  "
                    f"J2 = {f.J2:.8g}   weight {w}"
                )
        lines.append(
            f"IPOPT: {self.ipopt_solves} solves, {self.ipopt_iterations} iterations; wall time "
            f"{self.wall_time_s:.3f} s (equilibrium {self.equilibrium_time_s:.3f} s)"
        )
        return "\n".join(lines)


@dataclass(frozen=True)
class EfficiencySweep:
    """:func:`~nash.analysis.efficiency.efficiency` with all four prices scaled by each factor.

    ``results[k]`` is an :class:`EfficiencyResult`, or the reason (a string)
    when the scaled game has no certified equilibrium.

    Attributes
    ----------
    factors : tuple of float
        The factors on the prices.
    results : tuple
        One :class:`EfficiencyResult` or reason per factor.
    """

    factors: tuple[float, ...]
    results: tuple[Any, ...]

    def to_dict(self) -> dict[str, Any]:
        """One row per factor: the equilibrium, the gains and the overpayment, or the error.

        Returns
        -------
        dict
        """
        rows = []
        for f, r in zip(self.factors, self.results):
            if isinstance(r, EfficiencyResult):
                rows.append(
                    {
                        "factor": f,
                        "p": r.p,
                        "q": r.q,
                        "J1": r.J1,
                        "J2": r.J2,
                        "dominated": r.dominated,
                        "gain1": r.gain1,
                        "gain2": r.gain2,
                        "overpayment": finite_or_none(r.overpayment),
                    }
                )
            else:
                rows.append({"factor": f, "error": r})
        return {"sweep": rows}

    def format(self) -> str:
        """A table, one factor a row.

        Returns
        -------
        str
        """
        lines = [
            "prices x factor: equilibrium, common gain of the dominating set, overpayment ratio",
            f"  {'factor':>8} {'p*':>9} {'q*':>9} {'gain1':>11} {'gain2':>11} {'overpayment':>12}",
        ]
        for f, r in zip(self.factors, self.results):
            if isinstance(r, EfficiencyResult):
                lines.append(
                    f"  {f:>8g} {r.p:>9.5f} {r.q:>9.5f} {r.gain1:>11.5g} {r.gain2:>11.5g} "
                    f"{r.overpayment:>12.5g}"
                )
            else:
                lines.append(f"  {f:>8g}  {r}")
        return "\n".join(lines)
