"""``"mcp"``: both players' first-order conditions as one complementarity problem, solved by IPOPT.

With bound multipliers ``a, b ≥ 0`` the conditions ``x ∈ [0, 1]² ⊥ F(x)``
(:mod:`nash.kkt`) read

    F(x)/s − a + b = 0,    a_i x_i = 0,    b_i (1 − x_i) = 0,

with ``s`` the cost scale at the start (so that tolerances are relative).
IPOPT minimises the complementarity products ``a·x + b·(1 − x)`` subject to
the equations, an exact penalty for the complementarity constraints: every
feasible point with objective 0 is a KKT point of the game.  ``diag Σ∞ ≥ 0``
is added as a constraint: it holds in the admissible set (Σ∞ is a
covariance) and fails just past its edge, where the linear solve changes
sign, so it keeps IPOPT from settling on the meaningless KKT points outside
``D``.  The end point is finished on its active set by
:meth:`nash.kkt.KKTSystem.polish`.

Speed: IPOPT's fixed cost per call dominates these two-variable problems, so
the start matters more than anything.  Projected Newton steps on ``F`` (the
predictor of :mod:`nash.kkt`) first carry the screened start to a KKT point;
IPOPT then starts there with that point's multipliers, checks its KKT
conditions at iteration 0 and iterates only if they fail (where the predictor
converged, the solve's work is the predictor's and IPOPT is its check).  A start whose predictor fails is solved by IPOPT from
the start itself with robust options, and a start whose predictor lands on an
equilibrium already found is not solved again.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from model.cost_graphs import CostGraphs
from model.numeric import small_cse

from ..kkt import IPOPT_DEFAULTS, KKTSystem
from .base import EquilibriumMethod, SolveContext
from .newton import run_newton
from .results import DEDUP_TOL, Run

__all__ = ["McpMethod", "McpSolver", "mcp_solver", "run_mcp"]


#: IPOPT from a start that is not known to be close: a moderate barrier start and a
#: tolerance the active-set polish finishes.
ROBUST_OPTIONS: dict[str, Any] = {
    "ipopt.tol": 1e-8,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.mu_init": 1e-4,
    "calc_lam_p": False,
}
#: IPOPT from a start the Newton predictor has put on a KKT point, with the multipliers
#: of that point: a barrier parameter and bound pushes at rounding level, so that IPOPT
#: checks the point's KKT conditions at iteration 0 (and iterates only if they fail)
#: instead of walking back from the centre of the box.
WARM_OPTIONS: dict[str, Any] = {
    "ipopt.tol": 1e-8,
    "ipopt.mu_init": 1e-9,
    "ipopt.bound_push": 1e-12,
    "ipopt.bound_frac": 1e-12,
    "ipopt.slack_bound_push": 1e-12,
    "ipopt.slack_bound_frac": 1e-12,
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-12,
    "ipopt.warm_start_bound_frac": 1e-12,
    "ipopt.warm_start_slack_bound_push": 1e-12,
    "ipopt.warm_start_slack_bound_frac": 1e-12,
    "ipopt.warm_start_mult_bound_push": 1e-12,
    "ipopt.nlp_scaling_method": "none",  # the equations are already scaled by s
    "calc_lam_p": False,
}


class McpSolver:
    """The IPOPT form of the complementarity problem of one cost model.

    Two ``nlpsol`` instances share the formulation: :attr:`robust` for a
    screened start, :attr:`warm` for a start the Newton predictor has already
    put on a KKT point.  The Hessian of the Lagrangian is given as the
    Hessian of the complementarity objective alone, without the constraints'
    curvature (the third derivatives of the costs): at a solution the
    equations and the active bounds fix all six variables, so that term only
    costs time: without it the convergence near a solution is the same and an
    iteration is cheaper.

    Parameters
    ----------
    graphs : model.CostGraphs
        The cost graphs of one structure and backend; the solvers take
        ``(s, theta)`` as their parameter.
    """

    def __init__(self, graphs: CostGraphs) -> None:
        self.graphs = graphs
        # Σ∞ is 2n × 2n: its diagonal has 2n entries.
        self.n_diag = int(graphs.Sigma.size1_out(0))
        self.lbx = [0.0] * 6
        self.ubx = [1.0, 1.0] + [math.inf] * 4
        self.lbg = [0.0] * (2 + self.n_diag)
        self.ubg = [0.0, 0.0] + [math.inf] * self.n_diag

    @cached_property
    def _formulation(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The NLP and the options common to both solvers; built only when a solver is built, not read."""
        graphs = self.graphs
        sym = graphs.symbol
        # One symbol for all six variables (an MX graph differentiates only with respect to symbols).
        z = sym.sym("z", 6)  # z = (p, q, a1, b1, a2, b2)
        p, q = z[0], z[1]
        a, b = ca.vertcat(z[2], z[4]), ca.vertcat(z[3], z[5])
        theta = sym.sym("theta", graphs.n_theta)
        F = graphs.kkt.call({"p": p, "q": q, "theta": theta})["F"]
        diag = ca.diag(graphs.Sigma.call({"p": p, "q": q, "theta": theta})["Sigma"])
        s = sym.sym("s")
        params = ca.vertcat(s, theta)
        g = ca.vertcat(F / s - a + b, diag)
        comp = a[0] * p + b[0] * (1 - p) + a[1] * q + b[1] * (1 - q)
        lam_f, lam_g = sym.sym("lam_f"), sym.sym("lam_g", g.numel())
        hess = ca.Function(
            "nlp_hess_l",
            [z, params, lam_f, lam_g],
            [ca.triu(lam_f * ca.hessian(comp, z)[0])],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        nlp = {"x": z, "p": params, "f": comp, "g": small_cse([g])[0]}
        return nlp, {**IPOPT_DEFAULTS, "hess_lag": hess}

    # Each solver is built (or read from the disk cache) on first use: most solves need only
    # the warm one, and building an IPOPT solver on a large graph is costly.
    @cached_property
    def robust(self) -> ca.Function:
        """The ``nlpsol`` for a screened start (:data:`ROBUST_OPTIONS`), built on first use."""
        return self.graphs.persistent(("mcp", "robust"), lambda: self._solver("mcp", ROBUST_OPTIONS))

    @cached_property
    def warm(self) -> ca.Function:
        """The ``nlpsol`` for a start on a KKT point (:data:`WARM_OPTIONS`), built on first use."""
        return self.graphs.persistent(("mcp", "warm"), lambda: self._solver("mcp_warm", WARM_OPTIONS))

    def _solver(self, name: str, options: dict[str, Any]) -> ca.Function:
        nlp, common = self._formulation
        return ca.nlpsol(name, "ipopt", nlp, {**common, **options})


def mcp_solver(graphs: CostGraphs) -> McpSolver:
    """The :class:`McpSolver` of a graph structure, built once and kept with the graphs.

    Parameters
    ----------
    graphs : model.CostGraphs
        The cost graphs of one structure and backend.

    Returns
    -------
    McpSolver
        Its solvers' parameters are ``(s, theta)``.
    """
    return graphs.derived("mcp_solver", lambda: McpSolver(graphs))


def run_mcp(system: KKTSystem, start: tuple[float, float], known: Sequence[tuple[float, float]] = ()) -> Run:
    """One IPOPT solve of the complementarity problem from ``start``.

    The Newton predictor (:meth:`nash.kkt.KKTSystem.predict`) runs first.  When
    it reaches an equilibrium in ``known`` (found from an earlier start) the
    start is not solved again; when it reaches a KKT point, IPOPT starts there
    with the warm options; otherwise IPOPT starts at ``start`` itself.

    Parameters
    ----------
    system : KKTSystem
        The first-order map of the game.
    start : (float, float)
        The start point.
    known : sequence of (p, q)
        Equilibria already found in this solve.

    Returns
    -------
    Run
        The polished end point and whether it is accepted as a KKT point in ``D``.
    """
    t0 = time.perf_counter()
    mcp = mcp_solver(system.cm.graphs)
    pred = system.predict(*start)
    if pred is not None:
        x = (pred.p, pred.q)
        for k in known:
            if max(abs(x[0] - k[0]), abs(x[1] - k[1])) <= DEDUP_TOL:
                return Run(
                    start,
                    float(k[0]),
                    float(k[1]),
                    True,
                    "known",
                    "the Newton predictor leads to an equilibrium already found",
                    0,
                    1,
                    1,
                    time.perf_counter() - t0,
                )
        solver, z_start, F0, s0 = mcp.warm, x, pred.F, pred.scale
    else:
        F0, s0 = system.F_and_scale(*start)
        solver, z_start = mcp.robust, np.asarray(start, dtype=float)
    F0 = F0 / s0
    a0, b0 = np.maximum(F0, 0.0), np.maximum(-F0, 0.0)
    z0 = [float(z_start[0]), float(z_start[1]), float(a0[0]), float(b0[0]), float(a0[1]), float(b0[1])]
    extra = {}
    if pred is not None:
        # At a KKT point of the game the equations' multipliers vanish and the bounds'
        # multipliers are minus the gradient of the complementarity objective.
        grad = [z0[2] - z0[3], z0[4] - z0[5], z0[0], 1.0 - z0[0], z0[1], 1.0 - z0[1]]
        extra = {"lam_x0": [-v for v in grad], "lam_g0": mcp.lbg}
    sol = solver(x0=z0, p=[s0, *system.cm.theta], lbx=mcp.lbx, ubx=mcp.ubx, lbg=mcp.lbg, ubg=mcp.ubg, **extra)
    st = solver.stats()
    z = np.array(sol["x"]).ravel()
    nit = int(st.get("iter_count", 0))
    nfev = int(st.get("n_call_nlp_f", 0)) + int(st.get("n_call_nlp_g", 0))
    ngev = int(st.get("n_call_nlp_grad_f", 0)) + int(st.get("n_call_nlp_jac_g", 0))
    status = st["return_status"] + (" (warm start from the Newton predictor)" if pred is not None else "")
    p, q, point = system.polish(float(z[0]), float(z[1]))
    ok, message = system.accept(p, q, bool(st["success"]), status, point)
    return Run(start, p, q, ok, status, message, nit, nfev, ngev, time.perf_counter() - t0)


class McpMethod(EquilibriumMethod):
    """``"mcp"``: the stacked KKT conditions as one complementarity problem, solved by IPOPT.

    A start IPOPT does not solve (near the edge of ``D`` it can be drawn past
    it) is solved again by the damped Newton method of ``"mcp-newton"`` from
    the same start, which keeps every iterate inside ``D``; the run says so.

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.
    """

    name = "mcp"
    summary = "both players' KKT conditions as one complementarity problem, solved by IPOPT (default)"

    def prepare(self, context: SolveContext) -> None:
        # The warm solver serves most starts; the robust one is built when a start needs it.
        _ = mcp_solver(context.system.cm.graphs).warm

    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        system = context.system
        r = run_mcp(system, start, known)
        if r.success:
            return r
        n = run_newton(system, start)
        return Run(
            start,
            n.p,
            n.q,
            n.success,
            f"{r.status} -> newton {n.status}",
            f"IPOPT: {r.message}; Newton (smoothed Fischer-Burmeister) from the same start: {n.message}",
            r.nit + n.nit,
            r.nfev + n.nfev,
            r.ngev + n.ngev,
            r.wall_time_s + n.wall_time_s,
        )
