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
"""

from __future__ import annotations

import math
import time
from functools import lru_cache

import casadi as ca
import numpy as np

from model import CostModel

from ..kkt import IPOPT_DEFAULTS, KKTSystem
from .results import Run

__all__ = ["McpSolver", "mcp_solver", "run_mcp"]


class McpSolver:
    """The IPOPT form of the complementarity problem of one cost model."""

    def __init__(self, cm: CostModel) -> None:
        p, q = ca.SX.sym("p"), ca.SX.sym("q")
        F = cm.kkt.call({"p": p, "q": q})["F"]
        a = ca.SX.sym("a", 2)
        b = ca.SX.sym("b", 2)
        z = ca.vertcat(p, q, a[0], b[0], a[1], b[1])          # z = (p, q, a1, b1, a2, b2)
        diag = ca.diag(cm.Sigma.call({"p": p, "q": q})["Sigma"])
        s = ca.SX.sym("s")
        g = ca.vertcat(F / s - a + b, diag)
        self.n_diag = int(diag.numel())
        comp = a[0] * p + b[0] * (1 - p) + a[1] * q + b[1] * (1 - q)
        self.solver = ca.nlpsol("mcp", "ipopt", {"x": z, "p": s, "f": comp, "g": g}, IPOPT_DEFAULTS)


@lru_cache(maxsize=32)
def mcp_solver(cm: CostModel) -> McpSolver:
    """The :class:`McpSolver` of a cost model, built once."""
    return McpSolver(cm)


def run_mcp(system: KKTSystem, start: tuple[float, float]) -> Run:
    """One IPOPT solve of the complementarity problem from ``start``."""
    t0 = time.perf_counter()
    mcp = mcp_solver(system.cm)
    p0, q0 = start
    F0, s0 = system.F_and_scale(p0, q0)
    F0 = F0 / s0
    a0, b0 = np.maximum(F0, 0.0), np.maximum(-F0, 0.0)
    z0 = [p0, q0, a0[0], b0[0], a0[1], b0[1]]
    sol = mcp.solver(
        x0=z0, p=s0, lbx=[0.0] * 6, ubx=[1.0, 1.0] + [math.inf] * 4,
        lbg=[0.0] * (2 + mcp.n_diag), ubg=[0.0, 0.0] + [math.inf] * mcp.n_diag,
    )
    st = mcp.solver.stats()
    z = np.array(sol["x"]).ravel()
    nit = int(st.get("iter_count", 0))
    nfev = int(st.get("n_call_nlp_f", 0)) + int(st.get("n_call_nlp_g", 0))
    ngev = int(st.get("n_call_nlp_grad_f", 0)) + int(st.get("n_call_nlp_jac_g", 0))
    status = st["return_status"]
    p, q = system.polish(float(z[0]), float(z[1]))
    ok, message = system.accept(p, q, bool(st["success"]), status)
    return Run(start, p, q, ok, status, message, nit, nfev, ngev, time.perf_counter() - t0)
