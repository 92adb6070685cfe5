"""What the policy comparison returns (:mod:`nash.analysis.policies`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .base import finite_or_none

__all__ = ["PolicyComparison", "PolicyRow"]


@dataclass(frozen=True)
class PolicyRow:
    """One class pair's equilibrium beside the Bernoulli game's.

    Attributes
    ----------
    classes : (str, str)
    policy1, policy2 : dict
        Each player's equilibrium policy (``to_dict()``); for a mixed equilibrium ``{"kind": "mixed",
        "class": ..., "support": [{"policy", "weight"}, ...]}``; ``None`` without an equilibrium.
    J1, J2 : float
        The costs (expected costs of a mixed equilibrium; NaN without an equilibrium).
    J1_ci, J2_ci : (float, float)
        99 % intervals (the point itself for an exact row).
    rate1, rate2 : float
    bill : (float, float)
        The communication bill each player pays.
    total_bill : float
        ``J1 − J2``, the sum of both.
    solution : str
        ``"exact"`` (certified), ``"mixed"`` (the finite game's mixed equilibrium, expected costs),
        ``"simulated"`` (an ε-equilibrium of the threshold game) or ``"none"``.
    exact, certified : bool
    vs_bernoulli : str
        ``"dominates"``, ``"dominated"`` or ``"neither"`` (:func:`~nash.analysis.versus_bernoulli`).
    overpayment : float
        ``total_bill`` over the Bernoulli game's smallest bill leaving neither worse off (NaN if unknown).
    frontier_gap : float
        :func:`~nash.analysis.frontier_gap` of the row's costs.
    evidence : dict
        For a simulated row its ``epsilon``, ``gains``, ``gains_ci``, ``paths``, ``steps``, ``seed``; for
        an enumerated one its deviation ``gains``; for the mixed one its ``gap``.
    message : str
    """

    classes: tuple[str, str]
    policy1: dict[str, Any] | None
    policy2: dict[str, Any] | None
    J1: float
    J2: float
    J1_ci: tuple[float, float]
    J2_ci: tuple[float, float]
    rate1: float
    rate2: float
    bill: tuple[float, float]
    total_bill: float
    solution: str
    exact: bool
    certified: bool
    vs_bernoulli: str
    overpayment: float
    frontier_gap: float
    evidence: dict[str, Any] = field(default_factory=dict)
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values.

        Returns
        -------
        dict
            ``classes``, ``policy1``, ``policy2``, ``J1``, ``J2``, ``J1_ci``, ``J2_ci``, ``rate1``, ``rate2``,
            ``bill``, ``total_bill``, ``solution``, ``exact``, ``certified``, ``vs_bernoulli``, ``overpayment``,
            ``frontier_gap``, ``evidence``, ``message``.
        """
        return {
            "classes": list(self.classes),
            "policy1": self.policy1,
            "policy2": self.policy2,
            "J1": finite_or_none(self.J1),
            "J2": finite_or_none(self.J2),
            "J1_ci": [finite_or_none(v) for v in self.J1_ci],
            "J2_ci": [finite_or_none(v) for v in self.J2_ci],
            "rate1": finite_or_none(self.rate1),
            "rate2": finite_or_none(self.rate2),
            "bill": [finite_or_none(v) for v in self.bill],
            "total_bill": finite_or_none(self.total_bill),
            "solution": self.solution,
            "exact": self.exact,
            "certified": self.certified,
            "vs_bernoulli": self.vs_bernoulli,
            "overpayment": finite_or_none(self.overpayment),
            "frontier_gap": finite_or_none(self.frontier_gap),
            "evidence": self.evidence,
            "message": self.message,
        }


def _label(d: dict[str, Any] | None) -> str:
    if d is None:
        return "-"
    kind = d["kind"]
    if kind == "bernoulli":
        return f"p={d['p']:.4g}"
    if kind == "periodic":
        return f"k={d['period']}" + (f"+{d['offset']}" if d.get("offset") else "")
    if kind == "threshold":
        return f"delta={d['delta']:.4g}"
    parts = [f"{_label(s['policy'])}:{s['weight']:.2f}" for s in d["support"]]
    return "mix(" + ",".join(parts) + ")"


@dataclass(frozen=True)
class PolicyComparison:
    """Every class pair's equilibrium beside the Bernoulli game's (see :mod:`nash.analysis.policies`).

    Attributes
    ----------
    rows : tuple of PolicyRow
        In the order of :data:`~nash.analysis.CLASS_PAIRS`.
    bernoulli : dict
        The Bernoulli equilibrium (``p``, ``q``, ``J1``, ``J2``, ``bill``).
    min_bill : float
        The Bernoulli game's smallest bill leaving neither player worse off than at its equilibrium.
    paths, steps, seed : int
        The Monte Carlo of the threshold rows.
    wall_time_s : float
    times : dict
        Seconds per row (by ``"class1/class2"``).
    """

    rows: tuple[PolicyRow, ...]
    bernoulli: dict[str, float]
    min_bill: float
    paths: int
    steps: int
    seed: int
    wall_time_s: float
    times: dict[str, float] = field(default_factory=dict)

    def answer(self) -> dict[str, Any]:
        """Whether feedback (both players on thresholds) shrinks or widens the gap to the Pareto frontier.

        Returns
        -------
        dict
            ``bernoulli_overpayment``, ``threshold_overpayment``, ``bernoulli_frontier_gap``,
            ``threshold_frontier_gap`` and ``verdict`` (``"shrinks"``, ``"widens"`` or ``"unknown"``, by the
            overpayment).
        """
        rows = {r.classes: r for r in self.rows}
        b, t = rows.get(("bernoulli", "bernoulli")), rows.get(("threshold", "threshold"))
        out: dict[str, Any] = {"verdict": "unknown"}
        if b is None or t is None:
            return out
        out.update(
            bernoulli_overpayment=finite_or_none(b.overpayment),
            threshold_overpayment=finite_or_none(t.overpayment),
            bernoulli_frontier_gap=finite_or_none(b.frontier_gap),
            threshold_frontier_gap=finite_or_none(t.frontier_gap),
        )
        if math.isfinite(b.overpayment) and math.isfinite(t.overpayment) and t.solution != "none":
            out["verdict"] = "shrinks" if t.overpayment < b.overpayment else "widens"
        return out

    def to_dict(self) -> dict[str, Any]:
        """The table as JSON-ready values.

        Returns
        -------
        dict
            ``rows``, ``bernoulli``, ``min_bill``, ``answer``, ``paths``, ``steps``, ``seed``, ``times``,
            ``wall_time_s``.
        """
        return {
            "rows": [r.to_dict() for r in self.rows],
            "bernoulli": self.bernoulli,
            "min_bill": finite_or_none(self.min_bill),
            "answer": self.answer(),
            "paths": self.paths,
            "steps": self.steps,
            "seed": self.seed,
            "times": self.times,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The table: one line per class pair, then the answer.

        Parameters
        ----------
        game_name : str, optional

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        b = self.bernoulli
        lines.append(
            f"against the Bernoulli equilibrium p* = {b['p']:.6g}, q* = {b['q']:.6g}: J1 = {b['J1']:.8g} (player 1 "
            f"minimises), J2 = {b['J2']:.8g} (player 2 maximises); smallest Bernoulli bill leaving neither worse "
            f"off {self.min_bill:.6g}"
        )
        head = (
            f"{'player 1':<10}{'player 2':<10}{'policies':<34}{'rate1':>8}{'rate2':>8}{'J1':>11}{'J2':>11}"
            f"{'bill1':>8}{'bill2':>8}{'overpay':>9}{'gap':>8}  {'vs Bernoulli':<11} solution"
        )
        lines += [head, "-" * len(head)]
        for r in self.rows:
            pols = f"{_label(r.policy1)} / {_label(r.policy2)}"
            long = len(pols) > 33  # a mixed equilibrium's supports: written out in full below the row
            tag = r.solution + (
                "" if r.solution in ("none", "mixed") else (" certified" if r.certified else " NOT certified")
            )
            lines.append(
                f"{r.classes[0]:<10}{r.classes[1]:<10}{'(policies below)' if long else pols:<34}{r.rate1:>8.4f}{r.rate2:>8.4f}{r.J1:>11.5f}"
                f"{r.J2:>11.5f}{r.bill[0]:>8.3f}{r.bill[1]:>8.3f}{r.overpayment:>9.3f}{r.frontier_gap:>8.3f}  "
                f"{r.vs_bernoulli:<11} {tag}"
            )
            if long:
                lines += [
                    f"{'':20}  player 1: {_label(r.policy1)}",
                    f"{'':20}  player 2: {_label(r.policy2)}",
                ]
            if r.solution == "simulated":
                e = r.evidence
                lines.append(
                    f"{'':20}  J1 99% CI [{r.J1_ci[0]:.5f}, {r.J1_ci[1]:.5f}], J2 [{r.J2_ci[0]:.5f}, {r.J2_ci[1]:.5f}]; "
                    f"gains {e['gains'][0]:.3g} (CI up to {e['gains_ci'][0][1]:.3g}), {e['gains'][1]:.3g} (up to "
                    f"{e['gains_ci'][1][1]:.3g}) vs epsilon {e['epsilon'][0]:.3g}, {e['epsilon'][1]:.3g}"
                )
            if r.message:
                lines.append(f"{'':20}  {r.message}")
        lines.append(
            "bill: each player's c (prices . rates); overpay: (bill1 + bill2) / the smallest Bernoulli bill above; gap: "
            "the largest gain both players would get at once from a pair of Bernoulli policies (> 0: the row is "
            "dominated by Bernoulli policies); simulated rows: Monte Carlo, "
            f"{self.paths} paths x {self.steps} steps, seed {self.seed}"
        )
        a = self.answer()
        if a["verdict"] != "unknown":
            lines.append(
                f"feedback (both players on thresholds) {a['verdict'].upper()} the gap to the Pareto frontier: overpayment "
                f"{a['threshold_overpayment']:.4g} against the Bernoulli equilibrium's {a['bernoulli_overpayment']:.4g}; "
                f"common gain still available from Bernoulli policies {a['threshold_frontier_gap']:.4g} against "
                f"{a['bernoulli_frontier_gap']:.4g}"
            )
        lines.append(
            "times: "
            + ", ".join(f"{k} {v:.1f} s" for k, v in self.times.items())
            + f"; wall time {self.wall_time_s:.1f} s"
        )
        return "\n".join(lines)
