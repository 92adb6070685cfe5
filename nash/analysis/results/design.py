"""What the designs return (:mod:`nash.analysis.design`, :mod:`nash.analysis.design_cost`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .base import finite_or_none

__all__ = ["CostDesignResult", "DesignResult", "ReachableRates"]


def _clipped_lines(
    free: tuple[str, ...], start: tuple[float, ...], clipped: tuple[str, ...], bounds: tuple[float, float]
) -> list[str]:
    if not clipped:
        return []
    own = ", ".join(f"{n} = {v:g}" for n, v in zip(free, start) if n in clipped)
    verb = "lies" if len(clipped) == 1 else "lie"
    return [
        (
            f"  (the game's {own} {verb} outside the price bounds [{bounds[0]:g}, {bounds[1]:g}]: the design "
            "started from the nearest bound)"
        )
    ]


@dataclass(frozen=True)
class DesignResult:
    """Prices designed for target transmission rates (see :mod:`nash.analysis.design`).

    Attributes
    ----------
    target : (float, float)
        The rates asked for, ``(1 − p*, 1 − q*)``.
    free, start, prices : tuple
        The free prices' names, their values in the given game, and the designed values.
    p, q, J1, J2 : float
        The equilibrium of the designed game, re-solved from scratch and certified (NaN if none).
    rates : (float, float)
        Its transmission rates.
    error : float
        Their max-norm distance to the target.
    reached, certified : bool
        Whether the target was reached (within the tolerance), and whether the
        designed game's equilibrium is certified.
    at_bound : tuple of str
        Free prices that ended on a bound.
    message, status : str
        What happened; IPOPT's return status of the outer problem.
    nit, inner_solves, inner_failures : int
        Outer IPOPT iterations; equilibrium solves of the inner map, and those without a certified equilibrium.
    wall_time_s : float
        Wall time of the design.
    bounds : (float, float)
        The bounds of every free price the design used.
    clipped : tuple of str
        Free prices whose value in the game lay outside ``bounds``: the design started from the bound.
    path : tuple of (prices, rates)
        Every point the inner map solved, in order, with its equilibrium's rates.
    """

    target: tuple[float, float]
    free: tuple[str, ...]
    start: tuple[float, ...]
    prices: tuple[float, ...]
    p: float
    q: float
    J1: float
    J2: float
    rates: tuple[float, float]
    error: float
    reached: bool
    certified: bool
    at_bound: tuple[str, ...]
    message: str
    status: str
    nit: int
    inner_solves: int
    inner_failures: int
    wall_time_s: float
    bounds: tuple[float, float] = (math.nan, math.nan)
    clipped: tuple[str, ...] = ()
    path: tuple[tuple[tuple[float, ...], tuple[float, float]], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Every field but the path, as JSON-ready values (prices keyed by name).

        Returns
        -------
        dict
        """
        return {
            "target": list(self.target),
            "free": list(self.free),
            "start": dict(zip(self.free, self.start)),
            "prices": dict(zip(self.free, self.prices)),
            "equilibrium": {
                "p": finite_or_none(self.p),
                "q": finite_or_none(self.q),
                "J1": finite_or_none(self.J1),
                "J2": finite_or_none(self.J2),
            },
            "rates": [finite_or_none(v) for v in self.rates],
            "error": finite_or_none(self.error),
            "reached": self.reached,
            "certified": self.certified,
            "at_bound": list(self.at_bound),
            "message": self.message,
            "status": self.status,
            "outer_iterations": self.nit,
            "inner_solves": self.inner_solves,
            "inner_failures": self.inner_failures,
            "wall_time_s": self.wall_time_s,
            "bounds": list(self.bounds),
            "clipped": list(self.clipped),
        }

    def format(self, game_name: str | None = None) -> str:
        """The verdict, the prices moved and the designed equilibrium, as text.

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
            f"target rates (1 - p*, 1 - q*) = ({self.target[0]:g}, {self.target[1]:g}); free: "
            + ", ".join(self.free)
        )
        lines.append(("REACHED: " if self.reached else "NOT REACHED: ") + self.message)
        lines += _clipped_lines(self.free, self.start, self.clipped, self.bounds)
        for n, a, b in zip(self.free, self.start, self.prices):
            lines.append(f"  {n:<9} {a:.10g} -> {b:.10g}")
        if self.certified:
            lines.append(
                f"designed equilibrium p* = {self.p:.10f}  q* = {self.q:.10f}   J1 = {self.J1:.10g}  "
                f"J2 = {self.J2:.10g}   CERTIFIED (re-solved)"
            )
            lines.append(
                f"  rates ({self.rates[0]:.10g}, {self.rates[1]:.10g}), max-norm error {self.error:.2e}"
            )
        lines.append(
            f"outer IPOPT: {self.nit} iterations ({self.status}); inner equilibrium solves "
            f"{self.inner_solves} ({self.inner_failures} without a certified equilibrium); wall time "
            f"{self.wall_time_s:.3f} s"
        )
        return "\n".join(lines)


@dataclass(frozen=True)
class CostDesignResult:
    """Prices that minimise a designer's linear cost of the equilibrium (:func:`~nash.analysis.design_cost.design_for_cost`).

    ``cost`` holds the (term, weight) pairs; ``start_value``, ``value`` the cost at the given and at the
    designed prices (the latter at the re-solved, certified equilibrium); ``gradient`` its derivative
    with respect to the log-prices there; ``stationary`` whether it vanishes on the prices not at a bound;
    ``flat`` the prices whose player's probability is held at a bound (any value past the threshold will do).

    Attributes
    ----------
    cost : tuple of (str, float)
        The designer's terms and weights.
    free, start, prices : tuple
        The free prices' names, their values in the given game, and the designed values.
    start_value, value : float
        The cost at the given and at the designed prices.
    p, q, J1, J2 : float
        The re-solved, certified equilibrium of the designed game (NaN if none).
    gradient : tuple of float
        The cost's derivative with respect to the log-prices at the end.
    at_bound : tuple of str
        Free prices that ended on a bound.
    flat : tuple of str
        Free prices whose player's probability is held at a bound.
    stationary, certified : bool
        Whether the gradient vanishes on the prices off their bounds, and
        whether the designed equilibrium is certified.
    status : str
        IPOPT's return status of the outer problem.
    nit, inner_solves, inner_failures : int
        Outer iterations; inner equilibrium solves, and those without a certified equilibrium.
    wall_time_s : float
        Wall time of the design.
    bounds : (float, float)
        The bounds of every free price.
    clipped : tuple of str
        Free prices whose value in the game lay outside ``bounds``.
    """

    cost: tuple[tuple[str, float], ...]
    free: tuple[str, ...]
    start: tuple[float, ...]
    prices: tuple[float, ...]
    start_value: float
    value: float
    p: float
    q: float
    J1: float
    J2: float
    gradient: tuple[float, ...]
    at_bound: tuple[str, ...]
    flat: tuple[str, ...]
    stationary: bool
    certified: bool
    status: str
    nit: int
    inner_solves: int
    inner_failures: int
    wall_time_s: float
    bounds: tuple[float, float] = (math.nan, math.nan)
    clipped: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        """Certified and stationary: a minimiser of the designer's cost."""
        return self.certified and self.stationary

    def to_dict(self) -> dict[str, Any]:
        """Every field and :attr:`success` as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "cost": dict(self.cost),
            "free": list(self.free),
            "start": dict(zip(self.free, self.start)),
            "prices": dict(zip(self.free, self.prices)),
            "start_value": finite_or_none(self.start_value),
            "value": finite_or_none(self.value),
            "equilibrium": {
                "p": finite_or_none(self.p),
                "q": finite_or_none(self.q),
                "J1": finite_or_none(self.J1),
                "J2": finite_or_none(self.J2),
            },
            "gradient": [finite_or_none(g) for g in self.gradient],
            "at_bound": list(self.at_bound),
            "flat": list(self.flat),
            "stationary": self.stationary,
            "certified": self.certified,
            "success": self.success,
            "status": self.status,
            "outer_iterations": self.nit,
            "inner_solves": self.inner_solves,
            "inner_failures": self.inner_failures,
            "wall_time_s": self.wall_time_s,
            "bounds": list(self.bounds),
            "clipped": list(self.clipped),
        }

    def format(self, game_name: str | None = None) -> str:
        """The cost before and after, the prices moved and the designed equilibrium, as text.

        Parameters
        ----------
        game_name : str, optional
            Shown in a first line.

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        terms = " + ".join(f"{w:g}*{k}" for k, w in self.cost)
        lines.append(f"designer's cost {terms} at the equilibrium; free: {', '.join(self.free)}")
        if not self.certified:
            lines.append("FAILED: the designed game has no certified equilibrium when re-solved")
        else:
            where = (
                "zero gradient in every free price"
                if self.stationary and not self.at_bound
                else f"optimal with {', '.join(self.at_bound)} at a bound"
                if self.stationary
                else "NOT stationary (the outer problem stopped early)"
            )
            lines.append(
                f"{'MINIMISED' if self.stationary else 'NOT MINIMISED'}: cost {self.start_value:.10g} -> "
                f"{self.value:.10g}, {where}"
            )
        lines += _clipped_lines(self.free, self.start, self.clipped, self.bounds)
        for n, a, b in zip(self.free, self.start, self.prices):
            note = (
                "   (flat: it holds its player's probability at a bound; any larger value past the threshold "
                "does the same)"
                if n in self.flat
                else ""
            )
            lines.append(f"  {n:<9} {a:.10g} -> {b:.10g}{note}")
        if self.certified:
            lines.append(
                f"designed equilibrium p* = {self.p:.10f}  q* = {self.q:.10f}   J1 = {self.J1:.10g}  "
                f"J2 = {self.J2:.10g}   CERTIFIED (re-solved); rates ({1 - self.p:.6g}, {1 - self.q:.6g})"
            )
        lines.append(
            f"outer IPOPT: {self.nit} iterations ({self.status}); inner equilibrium solves "
            f"{self.inner_solves}; wall time {self.wall_time_s:.3f} s"
        )
        return "\n".join(lines)


@dataclass(frozen=True)
class ReachableRates:
    """The rates of the certified equilibria on a log grid of the free prices (:func:`~nash.analysis.reachable_rates`).

    ``points`` log-spaced values of each free price in ``bounds``; ``rates[k]`` ``(1 − p*, 1 − q*)``
    of the first certified equilibrium at ``prices[k]`` (in the order of ``free``); prices without a
    certified equilibrium are left out (``missing`` of them).

    Attributes
    ----------
    free : tuple of str
        The free prices.
    bounds : (float, float)
        The range of each.
    points : int
        Values per free price.
    prices : tuple of tuple of float
        The grid points with a certified equilibrium.
    rates : tuple of (float, float)
        Its rates at each.
    missing : int
        Grid points without one.
    wall_time_s : float
        Wall time.
    """

    free: tuple[str, ...]
    bounds: tuple[float, float]
    points: int
    prices: tuple[tuple[float, ...], ...]
    rates: tuple[tuple[float, float], ...]
    missing: int
    wall_time_s: float

    def __iter__(self):
        """``(prices, rates)`` pairs, in grid order."""
        return iter(zip(self.prices, self.rates))

    def __len__(self) -> int:
        return len(self.rates)

    def to_dict(self) -> dict[str, Any]:
        """The grid, the prices and rates found, as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "free": list(self.free),
            "bounds": list(self.bounds),
            "points": self.points,
            "prices": [dict(zip(self.free, v)) for v in self.prices],
            "rates": [list(r) for r in self.rates],
            "missing": self.missing,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """One line: how many equilibria, and the range of each rate.

        Returns
        -------
        str
        """
        grid = " x ".join(f"{self.points} {n}" for n in self.free)
        line = (
            f"reachable rates: {len(self.rates)} certified equilibria on a log grid of {grid} in "
            f"[{self.bounds[0]:g}, {self.bounds[1]:g}] ({self.missing} price points without one)"
        )
        if self.rates:
            r1 = [a for a, _ in self.rates]
            r2 = [b for _, b in self.rates]
            line += (
                f"; rate 1 from {min(r1):.4g} to {max(r1):.4g}, rate 2 from {min(r2):.4g} to {max(r2):.4g}"
            )
        return line
