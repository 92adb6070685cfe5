"""What the no-equilibrium analysis returns (:mod:`nash.analysis.no_equilibrium`)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...best_response.curves import AdmissibleGrid, BestResponseCurve
from .base import finite_or_none

__all__ = [
    "BestResponseCurve",
    "BestResponseEvent",
    "EpsilonEquilibrium",
    "MixedEquilibrium",
    "NoEquilibriumResult",
]


@dataclass(frozen=True)
class BestResponseEvent:
    """Where a best response jumps (``kind="jump"``) or starts or stops existing (``"existence"``).

    ``at`` is the opponent's probability, located by bisection to within ``width``.  Changes closer
    than 1e-7 are one event; ``states`` then lists every state in order, ``(kind, x)``.

    Attributes
    ----------
    player : int
        Whose best response.
    at, width : float
        Where, on the opponent's axis, and to within how much.
    before, after : str
        The best response's kind below and above (``"exists"``, ``"unbounded"``,
        ``"not_attained"``, ``"none_admissible"``, ``"failed"``).
    x_before, x_after : float
        The best responses on each side (NaN where none exists).
    kind : {"jump", "existence"}
        A jump between two optima, or a change of existence.
    reason : str
        Why, in words.
    states : tuple of (str, float)
        Every state seen, in order, for merged events; else empty.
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
        """The fields as JSON-ready values (non-finite numbers as ``None``).

        Returns
        -------
        dict
        """
        return {
            "player": self.player,
            "at": self.at,
            "width": self.width,
            "before": self.before,
            "after": self.after,
            "x_before": finite_or_none(self.x_before),
            "x_after": finite_or_none(self.x_after),
            "kind": self.kind,
            "reason": self.reason,
            "states": [{"kind": k, "x": finite_or_none(x)} for k, x in self.states],
        }

    def line(self) -> str:
        """One indented line of :meth:`NoEquilibriumResult.format`.

        Returns
        -------
        str
        """
        own, other = ("p", "q") if self.player == 1 else ("q", "p")

        def state(kind: str, x: float) -> str:
            if kind == "exists":
                return f"{own} = {x:.6g}"
            return {
                "none_admissible": "nothing admissible",
                "unbounded": "no best response (unbounded)",
                "not_attained": "no best response (supremum not attained)",
            }.get(kind, "unverified")

        xb, xa = state(self.before, self.x_before), state(self.after, self.x_after)
        return (
            f"  player {self.player}'s best response {'JUMPS' if self.kind == 'jump' else 'CHANGES'} at "
            f"{other} = {self.at:.9g} (+-{self.width:.1g}): {xb} -> {xa}; {self.reason}"
        )


@dataclass(frozen=True)
class EpsilonEquilibrium:
    """The pure point with the smallest largest deviation gain found, certified.

    ``refinements`` are the smallest ε of the grid and of each zoomed grid,
    then the certificate's: a sequence falling towards 0 says the infimum is
    0 and not attained.

    Attributes
    ----------
    p, q : float
        The point.
    epsilon : float
        ``max(gain1, gain2)``.
    gain1, gain2 : float
        The certificate's deviation gains (``inf`` where a best response does not exist).
    J1, J2 : float
        The costs at the point.
    refinements : tuple of float
        The smallest ε of each grid, then the certificate's.
    certified : bool
        Whether the point is in fact an equilibrium.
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
        """The fields and :attr:`infimum_zero` as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "p": self.p,
            "q": self.q,
            "epsilon": finite_or_none(self.epsilon),
            "gain1": finite_or_none(self.gain1),
            "gain2": finite_or_none(self.gain2),
            "J1": finite_or_none(self.J1),
            "J2": finite_or_none(self.J2),
            "refinements": [finite_or_none(v) for v in self.refinements],
            "infimum_zero": self.infimum_zero,
            "certified": self.certified,
        }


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

    Attributes
    ----------
    points : int
        Points per axis of the grid before rows and columns were dropped.
    p, q : numpy.ndarray
        The kept grid points of each player.
    x, y : numpy.ndarray
        The mixed strategies over them.
    J1, J2 : float
        Expected costs.
    gap : float
        Largest gain of a pure deviation in the grid game.
    lower, upper : float
        Pure max-min and min-max of the strategic part.
    largest : float
        Largest ``|J1|``, ``|J2|`` on the kept grid.
    cut : tuple of (int, float)
        Support points next to a dropped grid point.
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
        """The points a player's mixed strategy plays, with their weights (weights above 1e-9).

        Parameters
        ----------
        player : {1, 2}
            Whose strategy.

        Returns
        -------
        list of (float, float)
            ``(probability, weight)`` pairs.
        """
        values, weights = (self.p, self.x) if player == 1 else (self.q, self.y)
        return [(float(v), float(w)) for v, w in zip(values, weights) if w > 1e-9]

    @property
    def pure(self) -> bool:
        """Whether both strategies play a single point."""
        return len(self.support(1)) == 1 and len(self.support(2)) == 1

    def to_dict(self) -> dict[str, Any]:
        """The grid's size, both supports, the payoffs and the checks as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "points": self.points,
            "rows": len(self.p),
            "columns": len(self.q),
            "support_p": [list(s) for s in self.support(1)],
            "support_q": [list(s) for s in self.support(2)],
            "J1": finite_or_none(self.J1),
            "J2": finite_or_none(self.J2),
            "gap": finite_or_none(self.gap),
            "lower": finite_or_none(self.lower),
            "upper": finite_or_none(self.upper),
            "largest_payoff": finite_or_none(self.largest),
            "support_at_cut": [{"player": i, "value": v} for i, v in self.cut],
            "degenerate": self.degenerate,
        }

    @property
    def degenerate(self) -> bool:
        """Fewer than 2 kept rows or columns: one player has at most one strategy, no game was solved."""
        return not len(self.x)

    def line(self) -> str:
        """The grid's line of :meth:`NoEquilibriumResult.format` (several lines for the supports).

        Returns
        -------
        str
        """

        def sup(s: list[tuple[float, float]], name: str) -> str:
            return ", ".join(f"{name}={v:.4g} w {w:.3f}" for v, w in s)

        if self.degenerate:
            if not len(self.p) or not len(self.q):
                return f"  {self.points}x{self.points}: no grid point is admissible"
            return (
                f"  {self.points:>3}x{self.points:<3} only {len(self.p)}x{len(self.q)} pairs kept (every pair "
                "inside D): a player with one strategy is no game, so no mixed equilibrium is reported"
            )
        cut = ""
        if self.cut:
            at = ", ".join(f"{'p' if i == 1 else 'q'} = {v:.4g}" for i, v in self.cut)
            cut = (
                f"\n      ! support on the edge of the kept grid ({at}): the next grid point was dropped "
                "(a pair with it leaves D), so this may be an artefact of the restriction, not of the game"
            )
        return (
            f"  {self.points:>3}x{self.points:<3} ({len(self.p)}x{len(self.q)} kept: p <= {self.p.max():.4g}, "
            f"q <= {self.q.max():.4g})  "
            f"E[J1] = {self.J1:.8g}  E[J2] = {self.J2:.8g}  pure gap {max(self.upper - self.lower, 0.0):.3g}  "
            f"largest |J| on the grid {self.largest:.3g}\n"
            f"      player 1: {sup(self.support(1), 'p')}\n      player 2: {sup(self.support(2), 'q')}{cut}"
        )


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
        Both players' best responses on a grid of the opponent's probability.
    events : tuple of BestResponseEvent
        Where they jump or stop existing.
    epsilon : EpsilonEquilibrium or None
        The smallest pure ε-equilibrium found (``None`` when every ε is infinite).
    closest : (distance, p, q)
        Closest approach of the two best-response curves on the grid.
    unbounded : tuple of int
        Players whose objective grows without bound at an edge of ``D``.
    mixed : tuple of MixedEquilibrium
        On each grid (empty when a payoff is unbounded).
    wall_time_s : float
        Wall time of the analysis.
    edge : AdmissibleGrid or None
        ``D`` on a grid of the box, for the figure (None when there is an equilibrium); not in
        :meth:`to_dict`.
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
    edge: AdmissibleGrid | None = field(default=None, repr=False, compare=False)

    @property
    def has_equilibrium(self) -> bool:
        """Whether the game has a certified pure equilibrium after all."""
        return bool(self.equilibria)

    def to_dict(self) -> dict[str, Any]:
        """Every field but the figure's grid, as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "has_equilibrium": self.has_equilibrium,
            "equilibria": [{"p": p, "q": q, "J1": a, "J2": b} for p, q, a, b in self.equilibria],
            "rejected": [{"p": p, "q": q, "reason": r} for p, q, r in self.rejected],
            "events": [e.to_dict() for e in self.events],
            "curves": [c.to_dict() for c in self.curves],
            "epsilon_equilibrium": None if self.epsilon is None else self.epsilon.to_dict(),
            "closest_approach": {
                "distance": finite_or_none(self.closest[0]),
                "p": finite_or_none(self.closest[1]),
                "q": finite_or_none(self.closest[2]),
            },
            "unbounded": list(self.unbounded),
            "mixed": [m.to_dict() for m in self.mixed],
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The diagnosis as text: events, the ε-equilibrium, unboundedness, the mixed equilibria.

        Parameters
        ----------
        game_name : str, optional
            Shown in a first line.

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        if self.has_equilibrium:
            lines.append(
                f"the game HAS {len(self.equilibria)} certified pure equilibri"
                f"{'um' if len(self.equilibria) == 1 else 'a'}; nothing to diagnose:"
            )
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
            lines.append(
                f"the two best-response curves never meet: closest approach {d:.3g} (max-norm, on the grid) "
                f"near (p, q) = ({p:.6g}, {q:.6g})"
            )
        e = self.epsilon
        if e is None:
            lines.append(
                "pure epsilon-equilibrium: none with a finite epsilon (a payoff is unbounded everywhere)"
            )
        else:
            lines.append(
                f"smallest pure epsilon-equilibrium found: (p, q) = ({e.p:.9g}, {e.q:.9g})  epsilon = "
                f"{e.epsilon:.4g} (player 1 gains {e.gain1:.4g}, player 2 gains {e.gain2:.4g} by deviating)"
            )
            if e.certified:
                lines.append(
                    "  this point is a CERTIFIED equilibrium: the equilibrium solver missed it (please report "
                    "the game)"
                )
            elif e.infimum_zero:
                lines.append(
                    "  epsilon fell by 10x at each zoom of the grid ("
                    + " -> ".join(f"{v:.2g}" for v in e.refinements)
                    + "): the infimum is 0, approached at a jump, and not attained"
                )
        for i in self.unbounded:
            c = self.curves[i - 1]
            other = "q" if i == 1 else "p"
            at = [y for y, k in zip(c.against, c.kind) if k == "unbounded"]
            lines.append(
                f"UNBOUNDED: player {i}'s objective grows without bound at the edge of the admissible set "
                f"against {other} in [{min(at):.6g}, {max(at):.6g}] (on the grid): there player {i} "
                f"gains without bound, and no finite value describes it"
            )
        if self.mixed:
            lines.append(
                "mixed equilibrium of the game restricted to a grid of pairs inside D (strategically "
                "zero-sum: a linear program), as the grid is refined:"
            )
            lines += [m.line() for m in self.mixed]
            if self.unbounded:
                lines.append(
                    "  (a grid keeps only rows and columns whose every pair is admissible; where the "
                    "largest |J| grows with the grid, so does the payoff near the edge of D)"
                )
        lines.append(f"wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)
