"""What the analyses return: frozen dataclasses with ``format()`` and ``to_dict()``, and their error."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import CcgameError

__all__ = [
    "AnalysisError",
    "BestResponseCurve",
    "BestResponseEvent",
    "CostDesignResult",
    "DesignResult",
    "EfficiencyResult",
    "EfficiencySweep",
    "EpsilonEquilibrium",
    "FrontierPoint",
    "MixedEquilibrium",
    "NoEquilibriumError",
    "NoEquilibriumResult",
    "TradePoint",
]


class AnalysisError(CcgameError):
    """An analysis cannot run on the input given (an equilibrium that is not certified, a bad target, ...)."""


class NoEquilibriumError(AnalysisError):
    """The analysis needs a certified equilibrium and the game has none (a valid request without an answer)."""


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True)
class TradePoint:
    """A point of the set that dominates the equilibrium, best in one stated sense.

    ``gain1 = J1* − J1 ≥ 0`` and ``gain2 = J2 − J2* ≥ 0``; ``value`` is the
    criterion's value (``min(g1, g2)``, ``g1 + g2`` or ``log g1 + log g2``);
    ``polished`` is false when IPOPT did not improve the grid's best point.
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
        return {"sense": self.sense, "p": self.p, "q": self.q, "J1": self.J1, "J2": self.J2,
                "gain1": self.gain1, "gain2": self.gain2, "rho": self.rho, "polished": self.polished}

    def line(self, name: str) -> str:
        return (f"  {name:<12} p = {self.p:.6f}  q = {self.q:.6f}   J1 = {self.J1:.8g}  J2 = {self.J2:.8g}   "
                f"gains: player 1 {self.gain1:.6g}, player 2 {self.gain2:.6g}")


@dataclass(frozen=True)
class FrontierPoint:
    """One point of the Pareto frontier of ``(J1, −J2)``: ``min J1`` subject to ``J2 ≥ level``.

    ``weight`` is the constraint's multiplier, the ``α`` of the weighted sum
    ``J1 − α J2`` with the same point (the frontier's slope ``dJ1/dJ2``; NaN
    if the grid's point was kept).  ``dominated_by_grid`` counts grid points
    that dominate it (0 on the frontier).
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
        return {"level": self.level, "p": self.p, "q": self.q, "J1": self.J1, "J2": self.J2, "rho": self.rho,
                "weight": _num(self.weight), "polished": self.polished, "dominated_by_grid": self.dominated_by_grid}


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
    grid, grid_dominating : int
        Points per axis of the check grids, and how many points of the uniform one dominate the equilibrium.
    zoom, zoom_dominating
        ``(p0, p1, q0, q1)`` of the second check grid (``grid`` points per axis), around the
        equilibrium and the dominating points found, and how many of its points dominate the equilibrium.
    ipopt_solves, ipopt_iterations : int
    equilibrium_time_s, wall_time_s : float
        Finding and certifying the equilibrium, and everything.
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

    @property
    def gain1(self) -> float:
        return self.dominating.gain1 if self.dominating is not None else 0.0

    @property
    def gain2(self) -> float:
        return self.dominating.gain2 if self.dominating is not None else 0.0

    def to_dict(self) -> dict[str, Any]:
        def tp(t: TradePoint | None) -> dict[str, Any] | None:
            return None if t is None else t.to_dict()
        return {
            "equilibrium": {"p": self.p, "q": self.q, "J1": self.J1, "J2": self.J2},
            "dominated": self.dominated, "dominating": tp(self.dominating),
            "gain1": self.gain1, "gain2": self.gain2,
            "utilitarian": tp(self.utilitarian), "bargaining": tp(self.bargaining),
            "bill": self.bill, "min_bill": self.min_bill, "overpayment": _num(self.overpayment),
            "frontier": [f.to_dict() for f in self.frontier],
            "grid": self.grid, "grid_dominating": self.grid_dominating,
            "zoom": list(self.zoom), "zoom_dominating": self.zoom_dominating,
            "ipopt_solves": self.ipopt_solves, "ipopt_iterations": self.ipopt_iterations,
            "equilibrium_time_s": self.equilibrium_time_s, "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        lines = [] if game_name is None else [f"game: {game_name}"]
        lines.append(f"equilibrium p* = {self.p:.6f}  q* = {self.q:.6f}   J1 = {self.J1:.8g}  J2 = {self.J2:.8g}   "
                     f"communication bill J1 - J2 = {self.bill:.6g}")
        k = self.grid
        zoom = (f"a {k}x{k} grid of [{self.zoom[0]:.6g}, {self.zoom[1]:.6g}] x [{self.zoom[2]:.6g}, "
                f"{self.zoom[3]:.6g}] around the equilibrium" + (" and the points found" if self.dominated else ""))
        if not self.dominated:
            lines.append("NOT DOMINATED: no admissible point gives both players at least their equilibrium payoff "
                         f"and one of them more (optimisers started from the {k}x{k} grid of the box; checked on it "
                         f"and on {zoom})")
        else:
            counted = (f"{self.grid_dominating} of the {k}x{k} grid points of the box and {self.zoom_dominating} "
                       f"of {zoom} leave both players better off")
            if self.grid_dominating + self.zoom_dominating == 0:
                counted = (f"found by the optimisers; no point of the {k}x{k} grid of the box nor of {zoom} lies in "
                           "the dominating set, which is narrower than their spacing")
            lines.append(f"DOMINATED: {counted}; points of the dominating set:")
            for name, t in (("common gain", self.dominating), ("total gain", self.utilitarian),
                            ("bargaining", self.bargaining)):
                if t is not None:
                    lines.append(t.line(name))
            lines.append("  (common gain: max min(g1, g2); total gain: max g1 + g2, the smallest bill; bargaining: "
                         "max g1*g2 with the equilibrium as disagreement point)")
            over = "inf (a dominating point needs no communication)" if not math.isfinite(self.overpayment) \
                else f"{self.overpayment:.6g}"
            lines.append(f"overpayment ratio (bill at the equilibrium / smallest bill leaving neither worse off): "
                         f"{over}   [{self.bill:.6g} / {self.min_bill:.6g}]")
        if self.frontier:
            bad = sum(f.dominated_by_grid > 0 for f in self.frontier)
            lines.append(f"Pareto frontier of (J1, -J2): {len(self.frontier)} points (min J1 s.t. J2 >= t), "
                         + ("every one non-dominated on the grid" if not bad else
                            f"{bad} dominated by a grid point (not optimal)"))
            step = max(1, len(self.frontier) // 8)
            for f in self.frontier[::step]:
                w = f"{f.weight:.4g}" if math.isfinite(f.weight) else "-"
                lines.append(f"  J2 >= {f.level:<12.6g} p = {f.p:.6f}  q = {f.q:.6f}   J1 = {f.J1:.8g}  "
                             f"J2 = {f.J2:.8g}   weight {w}")
        lines.append(f"IPOPT: {self.ipopt_solves} solves, {self.ipopt_iterations} iterations; wall time "
                     f"{self.wall_time_s:.3f} s (equilibrium {self.equilibrium_time_s:.3f} s)")
        return "\n".join(lines)


@dataclass(frozen=True)
class EfficiencySweep:
    """:func:`~nash.analysis.efficiency.efficiency` with all four prices scaled by each factor.

    ``results[k]`` is an :class:`EfficiencyResult`, or the reason (a string)
    when the scaled game has no certified equilibrium.
    """

    factors: tuple[float, ...]
    results: tuple[Any, ...]

    def to_dict(self) -> dict[str, Any]:
        rows = []
        for f, r in zip(self.factors, self.results):
            if isinstance(r, EfficiencyResult):
                rows.append({"factor": f, "p": r.p, "q": r.q, "J1": r.J1, "J2": r.J2, "dominated": r.dominated,
                             "gain1": r.gain1, "gain2": r.gain2, "overpayment": _num(r.overpayment)})
            else:
                rows.append({"factor": f, "error": r})
        return {"sweep": rows}

    def format(self) -> str:
        lines = ["prices x factor: equilibrium, common gain of the dominating set, overpayment ratio",
                 f"  {'factor':>8} {'p*':>9} {'q*':>9} {'gain1':>11} {'gain2':>11} {'overpayment':>12}"]
        for f, r in zip(self.factors, self.results):
            if isinstance(r, EfficiencyResult):
                lines.append(f"  {f:>8g} {r.p:>9.5f} {r.q:>9.5f} {r.gain1:>11.5g} {r.gain2:>11.5g} "
                             f"{r.overpayment:>12.5g}")
            else:
                lines.append(f"  {f:>8g}  {r}")
        return "\n".join(lines)


# ----------------------------------------------------------------------------- no pure equilibrium


@dataclass(frozen=True)
class BestResponseCurve:
    """One player's best response on a grid of the opponent's probability.

    ``kind[k]`` is ``"exists"``, ``"unbounded"`` (the objective grows without
    bound at an edge of ``D``), ``"not_attained"`` (bounded, supremum at the
    edge), ``"none_admissible"`` or ``"failed"``; ``x`` is the best response
    (the edge where there is none, NaN if nothing is admissible), ``J`` the
    player's own cost there (NaN where unbounded).
    """

    player: int
    against: np.ndarray
    x: np.ndarray
    J: np.ndarray
    kind: tuple[str, ...]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for k in self.kind:
            out[k] = out.get(k, 0) + 1
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"player": self.player, "against": self.against.tolist(),
                "x": [_num(v) for v in self.x], "J": [_num(v) for v in self.J], "kind": list(self.kind)}


@dataclass(frozen=True)
class BestResponseEvent:
    """Where a best response jumps (``kind="jump"``) or starts or stops existing (``"existence"``).

    ``at`` is the opponent's probability, located by bisection to within ``width``.  Changes closer
    than 1e-7 are one event; ``states`` then lists every state in order, ``(kind, x)``.
    """

    player: int
    at: float
    width: float
    before: str
    after: str
    x_before: float
    x_after: float
    kind: str
    reason: str
    states: tuple[tuple[str, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"player": self.player, "at": self.at, "width": self.width, "before": self.before,
                "after": self.after, "x_before": _num(self.x_before), "x_after": _num(self.x_after),
                "kind": self.kind, "reason": self.reason,
                "states": [{"kind": k, "x": _num(x)} for k, x in self.states]}

    def line(self) -> str:
        own, other = ("p", "q") if self.player == 1 else ("q", "p")
        def state(kind: str, x: float) -> str:
            if kind == "exists":
                return f"{own} = {x:.6g}"
            return {"none_admissible": "nothing admissible", "unbounded": "no best response (unbounded)",
                    "not_attained": "no best response (supremum not attained)"}.get(kind, "unverified")
        xb, xa = state(self.before, self.x_before), state(self.after, self.x_after)
        return (f"  player {self.player}'s best response {'JUMPS' if self.kind == 'jump' else 'CHANGES'} at "
                f"{other} = {self.at:.9g} (+-{self.width:.1g}): {xb} -> {xa}; {self.reason}")


@dataclass(frozen=True)
class EpsilonEquilibrium:
    """The pure point with the smallest largest deviation gain found, certified.

    ``refinements`` are the smallest ε of the grid and of each zoomed grid,
    then the certificate's: a sequence falling towards 0 says the infimum is
    0 and not attained.
    """

    p: float
    q: float
    epsilon: float
    gain1: float
    gain2: float
    J1: float
    J2: float
    refinements: tuple[float, ...]
    certified: bool = False

    @property
    def infimum_zero(self) -> bool:
        """ε fell by a factor 10 or more at each zoom: the infimum looks like 0, approached but not attained."""
        r = [v for v in self.refinements if math.isfinite(v)]
        return len(r) >= 3 and all(b <= 0.1 * a for a, b in itertools.pairwise(r) if a > 0) and r[-1] < r[0]

    def to_dict(self) -> dict[str, Any]:
        return {"p": self.p, "q": self.q, "epsilon": _num(self.epsilon), "gain1": _num(self.gain1),
                "gain2": _num(self.gain2), "J1": _num(self.J1), "J2": _num(self.J2),
                "refinements": [_num(v) for v in self.refinements], "infimum_zero": self.infimum_zero,
                "certified": self.certified}


@dataclass(frozen=True)
class MixedEquilibrium:
    """The mixed equilibrium of the game restricted to the grid ``p × q`` (every pair admissible).

    ``x``, ``y`` are the players' mixed strategies over ``p``, ``q``; ``J1``,
    ``J2`` the expected costs; ``gap`` the largest gain of a pure deviation in
    the bimatrix game itself (zero to rounding at an equilibrium);
    ``lower``, ``upper`` the pure max-min and min-max values of the
    strategic part ``V = E + cλ11(1 − p) − cλ22(1 − q)`` (player 1 minimises it,
    player 2 maximises it): ``upper > lower`` certifies that the grid game has
    no pure equilibrium; ``largest`` the largest ``|J1|``, ``|J2|`` on the grid; ``cut`` the
    ``(player, value)`` of support points next to a grid point that was dropped (a pair with it leaves
    ``D``): there the restriction, not the game, may be what makes the point a best response.  No
    strategies (``x`` empty) when the kept grid has fewer than 2 rows or columns: that is no game.
    """

    points: int
    p: np.ndarray
    q: np.ndarray
    x: np.ndarray
    y: np.ndarray
    J1: float
    J2: float
    gap: float
    lower: float
    upper: float
    largest: float = math.nan
    cut: tuple[tuple[int, float], ...] = ()

    def support(self, player: int) -> list[tuple[float, float]]:
        values, weights = (self.p, self.x) if player == 1 else (self.q, self.y)
        return [(float(v), float(w)) for v, w in zip(values, weights) if w > 1e-9]

    @property
    def pure(self) -> bool:
        return len(self.support(1)) == 1 and len(self.support(2)) == 1

    def to_dict(self) -> dict[str, Any]:
        return {"points": self.points, "rows": len(self.p), "columns": len(self.q),
                "support_p": [list(s) for s in self.support(1)], "support_q": [list(s) for s in self.support(2)],
                "J1": _num(self.J1), "J2": _num(self.J2), "gap": _num(self.gap),
                "lower": _num(self.lower), "upper": _num(self.upper), "largest_payoff": _num(self.largest),
                "support_at_cut": [{"player": i, "value": v} for i, v in self.cut],
                "degenerate": self.degenerate}

    @property
    def degenerate(self) -> bool:
        """Fewer than 2 kept rows or columns: one player has at most one strategy, no game was solved."""
        return not len(self.x)

    def line(self) -> str:
        def sup(s: list[tuple[float, float]], name: str) -> str:
            return ", ".join(f"{name}={v:.4g} w {w:.3f}" for v, w in s)
        if self.degenerate:
            if not len(self.p) or not len(self.q):
                return f"  {self.points}x{self.points}: no grid point is admissible"
            return (f"  {self.points:>3}x{self.points:<3} only {len(self.p)}x{len(self.q)} pairs kept (every pair "
                    "inside D): a player with one strategy is no game, so no mixed equilibrium is reported")
        cut = ""
        if self.cut:
            at = ", ".join(f"{'p' if i == 1 else 'q'} = {v:.4g}" for i, v in self.cut)
            cut = (f"\n      ! support on the edge of the kept grid ({at}): the next grid point was dropped "
                   "(a pair with it leaves D), so this may be an artefact of the restriction, not of the game")
        return (f"  {self.points:>3}x{self.points:<3} ({len(self.p)}x{len(self.q)} kept: p <= {self.p.max():.4g}, "
                f"q <= {self.q.max():.4g})  "
                f"E[J1] = {self.J1:.8g}  E[J2] = {self.J2:.8g}  pure gap {max(self.upper - self.lower, 0.0):.3g}  "
                f"largest |J| on the grid {self.largest:.3g}\n"
                f"      player 1: {sup(self.support(1), 'p')}\n      player 2: {sup(self.support(2), 'q')}{cut}")


@dataclass(frozen=True)
class NoEquilibriumResult:
    """Why a game has no pure equilibrium (see :mod:`nash.analysis.no_equilibrium`).

    Attributes
    ----------
    equilibria : tuple of (p, q, J1, J2)
        Certified pure equilibria; when there is one nothing else is computed.
    rejected : tuple of (p, q, reason)
        The KKT points :func:`nash.solve` set aside, and why.
    curves : tuple of BestResponseCurve
    events : tuple of BestResponseEvent
    epsilon : EpsilonEquilibrium or None
    closest : (distance, p, q)
        Closest approach of the two best-response curves on the grid.
    unbounded : tuple of int
        Players whose objective grows without bound at an edge of ``D``.
    mixed : tuple of MixedEquilibrium
        On each grid (empty when a payoff is unbounded).
    wall_time_s : float
    """

    equilibria: tuple[tuple[float, float, float, float], ...]
    rejected: tuple[tuple[float, float, str], ...]
    curves: tuple[BestResponseCurve, ...]
    events: tuple[BestResponseEvent, ...]
    epsilon: EpsilonEquilibrium | None
    closest: tuple[float, float, float]
    unbounded: tuple[int, ...]
    mixed: tuple[MixedEquilibrium, ...]
    wall_time_s: float

    @property
    def has_equilibrium(self) -> bool:
        return bool(self.equilibria)

    def to_dict(self) -> dict[str, Any]:
        return {
            "has_equilibrium": self.has_equilibrium,
            "equilibria": [{"p": p, "q": q, "J1": a, "J2": b} for p, q, a, b in self.equilibria],
            "rejected": [{"p": p, "q": q, "reason": r} for p, q, r in self.rejected],
            "events": [e.to_dict() for e in self.events],
            "curves": [c.to_dict() for c in self.curves],
            "epsilon_equilibrium": None if self.epsilon is None else self.epsilon.to_dict(),
            "closest_approach": {"distance": _num(self.closest[0]), "p": _num(self.closest[1]),
                                 "q": _num(self.closest[2])},
            "unbounded": list(self.unbounded),
            "mixed": [m.to_dict() for m in self.mixed],
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        lines = [] if game_name is None else [f"game: {game_name}"]
        if self.has_equilibrium:
            lines.append(f"the game HAS {len(self.equilibria)} certified pure equilibri"
                         f"{'um' if len(self.equilibria) == 1 else 'a'}; nothing to diagnose:")
            for p, q, a, b in self.equilibria:
                lines.append(f"  p* = {p:.10f}  q* = {q:.10f}   J1 = {a:.10g}  J2 = {b:.10g}")
            return "\n".join(lines)
        lines.append("NO PURE EQUILIBRIUM: no point is a best response of each player to the other.")
        for p, q, r in self.rejected:
            lines.append(f"  KKT point (p, q) = ({p:.9g}, {q:.9g}) set aside: {r}")
        for c in self.curves:
            n = len(c.against)
            other = "q" if c.player == 1 else "p"
            counts = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in sorted(c.counts().items()))
            lines.append(f"player {c.player}'s best response on {n} values of {other}: {counts}")
        if self.events:
            lines.append("where the best responses jump or stop existing:")
            lines += [e.line() for e in self.events]
        else:
            lines.append("neither best response jumps on the grid")
        d, p, q = self.closest
        if math.isfinite(d):
            lines.append(f"the two best-response curves never meet: closest approach {d:.3g} (max-norm, on the grid) "
                         f"near (p, q) = ({p:.6g}, {q:.6g})")
        e = self.epsilon
        if e is None:
            lines.append("pure epsilon-equilibrium: none with a finite epsilon (a payoff is unbounded everywhere)")
        else:
            lines.append(f"smallest pure epsilon-equilibrium found: (p, q) = ({e.p:.9g}, {e.q:.9g})  epsilon = "
                         f"{e.epsilon:.4g} (player 1 gains {e.gain1:.4g}, player 2 gains {e.gain2:.4g} by deviating)")
            if e.certified:
                lines.append("  this point is a CERTIFIED equilibrium: the equilibrium solver missed it (please report "
                             "the game)")
            elif e.infimum_zero:
                lines.append("  epsilon fell by 10x at each zoom of the grid ("
                             + " -> ".join(f"{v:.2g}" for v in e.refinements)
                             + "): the infimum is 0, approached at a jump, and not attained")
        for i in self.unbounded:
            c = self.curves[i - 1]
            other = "q" if i == 1 else "p"
            at = [y for y, k in zip(c.against, c.kind) if k == "unbounded"]
            lines.append(f"UNBOUNDED: player {i}'s objective grows without bound at the edge of the admissible set "
                         f"against {other} in [{min(at):.6g}, {max(at):.6g}] (on the grid): there player {i} "
                         f"gains without bound, and no finite value describes it")
        if self.mixed:
            lines.append("mixed equilibrium of the game restricted to a grid of pairs inside D (strategically "
                         "zero-sum: a linear program), as the grid is refined:")
            lines += [m.line() for m in self.mixed]
            if self.unbounded:
                lines.append("  (a grid keeps only rows and columns whose every pair is admissible; where the "
                             "largest |J| grows with the grid, so does the payoff near the edge of D)")
        lines.append(f"wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)


# ----------------------------------------------------------------------------- design


def _clipped_lines(free: tuple[str, ...], start: tuple[float, ...], clipped: tuple[str, ...],
                   bounds: tuple[float, float]) -> list[str]:
    if not clipped:
        return []
    own = ", ".join(f"{n} = {v:g}" for n, v in zip(free, start) if n in clipped)
    verb = "lies" if len(clipped) == 1 else "lie"
    return [(f"  (the game's {own} {verb} outside the price bounds [{bounds[0]:g}, {bounds[1]:g}]: the design "
             "started from the nearest bound)")]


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
        Its transmission rates; ``error`` their max-norm distance to the target.
    reached, certified : bool
    at_bound : tuple of str
        Free prices that ended on a bound.
    message, status : str
        What happened; IPOPT's return status of the outer problem.
    nit, inner_solves, inner_failures : int
        Outer IPOPT iterations; equilibrium solves of the inner map, and those without a certified equilibrium.
    wall_time_s : float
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
        return {
            "target": list(self.target), "free": list(self.free),
            "start": dict(zip(self.free, self.start)), "prices": dict(zip(self.free, self.prices)),
            "equilibrium": {"p": _num(self.p), "q": _num(self.q), "J1": _num(self.J1), "J2": _num(self.J2)},
            "rates": [_num(v) for v in self.rates], "error": _num(self.error), "reached": self.reached,
            "certified": self.certified, "at_bound": list(self.at_bound), "message": self.message,
            "status": self.status, "outer_iterations": self.nit, "inner_solves": self.inner_solves,
            "inner_failures": self.inner_failures, "wall_time_s": self.wall_time_s,
            "bounds": list(self.bounds), "clipped": list(self.clipped),
        }

    def format(self, game_name: str | None = None) -> str:
        lines = [] if game_name is None else [f"game: {game_name}"]
        lines.append(f"target rates (1 - p*, 1 - q*) = ({self.target[0]:g}, {self.target[1]:g}); free: "
                     + ", ".join(self.free))
        lines.append(("REACHED: " if self.reached else "NOT REACHED: ") + self.message)
        lines += _clipped_lines(self.free, self.start, self.clipped, self.bounds)
        for n, a, b in zip(self.free, self.start, self.prices):
            lines.append(f"  {n:<9} {a:.10g} -> {b:.10g}")
        if self.certified:
            lines.append(f"designed equilibrium p* = {self.p:.10f}  q* = {self.q:.10f}   J1 = {self.J1:.10g}  "
                         f"J2 = {self.J2:.10g}   CERTIFIED (re-solved)")
            lines.append(f"  rates ({self.rates[0]:.10g}, {self.rates[1]:.10g}), max-norm error {self.error:.2e}")
        lines.append(f"outer IPOPT: {self.nit} iterations ({self.status}); inner equilibrium solves "
                     f"{self.inner_solves} ({self.inner_failures} without a certified equilibrium); wall time "
                     f"{self.wall_time_s:.3f} s")
        return "\n".join(lines)


@dataclass(frozen=True)
class CostDesignResult:
    """Prices that minimise a designer's linear cost of the equilibrium (:func:`~nash.analysis.design.design_for_cost`).

    ``cost`` holds the (term, weight) pairs; ``start_value``, ``value`` the cost at the given and at the
    designed prices (the latter at the re-solved, certified equilibrium); ``gradient`` its derivative
    with respect to the log-prices there; ``stationary`` whether it vanishes on the prices not at a bound;
    ``flat`` the prices whose player's probability is held at a bound (any value past the threshold will do).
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
        return self.certified and self.stationary

    def to_dict(self) -> dict[str, Any]:
        return {
            "cost": dict(self.cost), "free": list(self.free), "start": dict(zip(self.free, self.start)),
            "prices": dict(zip(self.free, self.prices)), "start_value": _num(self.start_value),
            "value": _num(self.value),
            "equilibrium": {"p": _num(self.p), "q": _num(self.q), "J1": _num(self.J1), "J2": _num(self.J2)},
            "gradient": [_num(g) for g in self.gradient], "at_bound": list(self.at_bound), "flat": list(self.flat),
            "stationary": self.stationary, "certified": self.certified, "success": self.success,
            "status": self.status, "outer_iterations": self.nit, "inner_solves": self.inner_solves,
            "inner_failures": self.inner_failures, "wall_time_s": self.wall_time_s,
            "bounds": list(self.bounds), "clipped": list(self.clipped),
        }

    def format(self, game_name: str | None = None) -> str:
        lines = [] if game_name is None else [f"game: {game_name}"]
        terms = " + ".join(f"{w:g}*{k}" for k, w in self.cost)
        lines.append(f"designer's cost {terms} at the equilibrium; free: {', '.join(self.free)}")
        if not self.certified:
            lines.append("FAILED: the designed game has no certified equilibrium when re-solved")
        else:
            where = ("zero gradient in every free price" if self.stationary and not self.at_bound else
                     f"optimal with {', '.join(self.at_bound)} at a bound" if self.stationary else
                     "NOT stationary (the outer problem stopped early)")
            lines.append(f"{'MINIMISED' if self.stationary else 'NOT MINIMISED'}: cost {self.start_value:.10g} -> "
                         f"{self.value:.10g}, {where}")
        lines += _clipped_lines(self.free, self.start, self.clipped, self.bounds)
        for n, a, b in zip(self.free, self.start, self.prices):
            note = ("   (flat: it holds its player's probability at a bound; any larger value past the threshold "
                    "does the same)" if n in self.flat else "")
            lines.append(f"  {n:<9} {a:.10g} -> {b:.10g}{note}")
        if self.certified:
            lines.append(f"designed equilibrium p* = {self.p:.10f}  q* = {self.q:.10f}   J1 = {self.J1:.10g}  "
                         f"J2 = {self.J2:.10g}   CERTIFIED (re-solved); rates ({1 - self.p:.6g}, {1 - self.q:.6g})")
        lines.append(f"outer IPOPT: {self.nit} iterations ({self.status}); inner equilibrium solves "
                     f"{self.inner_solves}; wall time {self.wall_time_s:.3f} s")
        return "\n".join(lines)
