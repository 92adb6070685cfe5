"""The IPOPT problems of the efficiency analysis (:mod:`nash.analysis.efficiency`), one set a graph structure.

Four problems over ``(p, q)``, each with ``diag Σ∞ ≥ 0`` as the constraint that
keeps it inside the admissible set ``D``: the ε-constraint frontier
``min J1 s.t. J2 ≥ t``, and over the set that dominates the equilibrium the
utilitarian (``min J1 − J2``), egalitarian (``max z`` with ``z ≤ g1, g2``) and
Nash bargaining (``max log g1 + log g2``) points.  Their parameters are the
cost parameters, the frontier level, the disagreement point and a cost scale
that makes the tolerances relative.
"""

from __future__ import annotations

import functools
import math
from functools import cached_property
from typing import Any

import casadi as ca

from model.cost_graphs import CostGraphs
from model.numeric import small_cse

from ..kkt import IPOPT_DEFAULTS

__all__ = ["EfficiencyNLP", "efficiency_nlp"]

_OPTIONS: dict[str, Any] = {
    **IPOPT_DEFAULTS,
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-8,
    "ipopt.max_iter": 300,
    "ipopt.mu_init": 1e-3,
    "calc_lam_p": False,
}


class EfficiencyNLP:
    """The IPOPT problems of the efficiency analysis on one graph structure.

    Variables ``(p, q)`` (and ``z`` for the egalitarian point); parameters
    ``(theta, t, J1*, J2*, s)``: the cost parameters, the frontier level, the
    disagreement point and a cost scale that makes tolerances relative.

    Parameters
    ----------
    graphs : model.CostGraphs
        The cost graphs of one structure and backend.
    """

    def __init__(self, graphs: CostGraphs) -> None:
        sym = graphs.symbol  # SX or MX, as the backend builds its graph
        p, q, z = sym.sym("p"), sym.sym("q"), sym.sym("z")
        theta = sym.sym("theta", graphs.n_theta)
        t, J1r, J2r, s = sym.sym("t"), sym.sym("J1r"), sym.sym("J2r"), sym.sym("s")
        args = {"p": p, "q": q, "theta": theta}
        J1 = graphs.J1.call(args)["J1"]
        J2 = graphs.J2.call(args)["J2"]
        Sigma = graphs.Sigma.call(args)["Sigma"]
        diag = ca.diag(Sigma)
        self.n_diag = int(diag.numel())
        par = ca.vertcat(theta, t, J1r, J2r, s)
        x = ca.vertcat(p, q)
        g1, g2 = (J1r - J1) / s, (J2 - J2r) / s
        # Inside D, Σ∞ ⪰ 0; Σ∞ ≻ 0 with Σ∞ − L(Σ∞) = M∘W ≻ 0 implies ρ < 1 (L is a positive map).
        # IPOPT's iterates may violate constraints, and past the edge of D the graph returns finite
        # garbage, so a trial point whose Σ∞ fails the leading-minor test gets a NaN objective: IPOPT
        # then cuts the step back instead of wandering outside D.
        minors = [ca.det(Sigma[:k, :k]) for k in range(1, Sigma.size1() + 1)]
        scale2 = ca.fmax(ca.mmax(ca.fabs(diag)), 1e-300)
        tests = [m >= -1e-10 * scale2 ** (k + 1) for k, m in enumerate(minors)] + [
            diag[i] >= 0 for i in range(self.n_diag)
        ]
        inside = functools.reduce(ca.logic_and, tests)  # logic_all exists for SX only

        def guard(f):
            return ca.if_else(inside, f, math.nan)

        self._nlps = {
            "frontier": {"x": x, "p": par, "f": guard(J1 / s), "g": ca.vertcat((J2 - t) / s, diag)},
            "utilitarian": {"x": x, "p": par, "f": guard((J1 - J2) / s), "g": ca.vertcat(g1, g2, diag)},
            "egalitarian": {
                "x": ca.vertcat(p, q, z),
                "p": par,
                "f": guard(-z),
                "g": ca.vertcat(g1 - z, g2 - z, diag),
            },
            "bargaining": {
                "x": x,
                "p": par,
                "f": guard(-(ca.log(g1) + ca.log(g2))),
                "g": ca.vertcat(g1, g2, diag),
            },
        }
        for nlp in self._nlps.values():
            nlp["g"] = small_cse([nlp["g"]])[0]

    def solver(self, name: str) -> ca.Function:
        """The ``nlpsol`` of one problem, built on first use.

        Parameters
        ----------
        name : {"frontier", "utilitarian", "egalitarian", "bargaining"}
            The problem.

        Returns
        -------
        casadi.Function
        """
        return self._solvers[name]

    @cached_property
    def _solvers(self) -> dict[str, ca.Function]:
        return {k: ca.nlpsol(f"efficiency_{k}", "ipopt", nlp, _OPTIONS) for k, nlp in self._nlps.items()}

    def bounds(self, name: str) -> tuple[list[float], list[float], list[float], list[float]]:
        """The bounds of one problem's variables and constraints.

        Parameters
        ----------
        name : {"frontier", "utilitarian", "egalitarian", "bargaining"}
            The problem.

        Returns
        -------
        lbx, ubx, lbg, ubg : list of float
            ``(p, q)`` in the unit box (``z`` free); every constraint ``≥ 0``.
        """
        ng = (1 if name == "frontier" else 2) + self.n_diag
        if name == "egalitarian":
            return [0.0, 0.0, -math.inf], [1.0, 1.0, math.inf], [0.0] * ng, [math.inf] * ng
        return [0.0, 0.0], [1.0, 1.0], [0.0] * ng, [math.inf] * ng


def efficiency_nlp(graphs: CostGraphs) -> EfficiencyNLP:
    """The :class:`EfficiencyNLP` of a graph structure, built once and kept with the graphs.

    Parameters
    ----------
    graphs : model.CostGraphs
        The cost graphs of one structure and backend.

    Returns
    -------
    EfficiencyNLP
    """
    return graphs.derived("efficiency_nlp", lambda: EfficiencyNLP(graphs))
