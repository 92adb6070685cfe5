"""``"mcp-newton"``: the complementarity problem as a square system, solved by Newton's method.

Billups' Fischer–Burmeister function for boxes,

    φ(x, F) = fb(x, −fb(1 − x, −F)),    fb(u, v) = u + v − √(u² + v² + 2ε²),

is zero exactly where ``x ∈ [0, 1] ⊥ F`` (for ``ε = 0``).  The smoothed
system ``φ_ε(x, F(x)) = 0`` is solved by a damped Newton method whose steps
are projected on the box and backtracked to stay in the admissible set; the
smoothing ``ε`` shrinks with the true residual, so the convergence is
superlinear once close.  The end point is finished on its active set by
:meth:`nash.kkt.KKTSystem.polish`.
"""

from __future__ import annotations

import time
from functools import lru_cache

import casadi as ca
import numpy as np

from model import CostGraphs
from model.numeric import sx_function

from ..kkt import KKT_TOL, KKTSystem
from .results import Run

__all__ = ["fischer_burmeister", "run_newton"]


@lru_cache(maxsize=16)
def fischer_burmeister(graphs: CostGraphs) -> ca.Function:
    """``(x, eps, theta) -> (R, JR)``: the smoothed box Fischer–Burmeister residual and its Jacobian."""
    sym = graphs.symbol
    x = sym.sym("x", 2)
    eps = sym.sym("eps")
    theta = sym.sym("theta", graphs.symbols["theta"].numel())
    F = graphs.kkt.call({"p": x[0], "q": x[1], "theta": theta})["F"]

    def fb(u, v):
        return u + v - ca.sqrt(u**2 + v**2 + 2 * eps**2)

    R = ca.vertcat(*[fb(x[i], -fb(1 - x[i], -F[i])) for i in range(2)])
    return sx_function("fb", [x, eps, theta], [R, ca.jacobian(R, x)], ["x", "eps", "theta"], ["R", "JR"])


def run_newton(
    system: KKTSystem, start: tuple[float, float], max_iter: int = 100, eps0: float = 1e-2
) -> Run:
    """Damped, projected Newton on the smoothed Fischer–Burmeister system from ``start``."""
    t0 = time.perf_counter()
    fb = fischer_burmeister(system.cm.graphs)
    theta = system.cm.theta
    x = np.clip(np.array(start, dtype=float), 0.0, 1.0)
    eps = eps0
    nfev = 0
    status, message = "max_iter", f"no convergence in {max_iter} Newton steps"

    def residual(xv, e):
        nonlocal nfev
        nfev += 1
        out = fb.call({"x": xv, "eps": e, "theta": theta})
        return np.array(out["R"]).ravel(), np.array(out["JR"])

    def admissible(xv):
        return system.rho(xv[0], xv[1]) < 1.0

    k = 0
    for k in range(1, max_iter + 1):
        R, JR = residual(x, eps)
        R0 = residual(x, 0.0)[0]
        scale = max(1.0, float(np.max(np.abs(system.F(x[0], x[1])))))
        if np.max(np.abs(R0)) <= 1e-13 * scale and eps <= 1e-12 * scale:
            status, message = "converged", "Fischer-Burmeister residual at rounding level"
            break
        try:
            step = np.linalg.solve(JR, -R)
        except np.linalg.LinAlgError:
            status, message = "singular_jacobian", f"singular Newton matrix at (p, q) = ({x[0]:g}, {x[1]:g})"
            break
        if not np.all(np.isfinite(step)):
            status, message = "non_finite", f"non-finite Newton step at (p, q) = ({x[0]:g}, {x[1]:g})"
            break
        # Backtracking on the smoothed residual, staying in the box and in D.
        t = 1.0
        norm = np.linalg.norm(R)
        while t > 1e-8:
            xn = np.clip(x + t * step, 0.0, 1.0)
            if admissible(xn):
                Rn = residual(xn, eps)[0]
                if np.all(np.isfinite(Rn)) and np.linalg.norm(Rn) <= (1 - 1e-4 * t) * norm + 1e-15 * scale:
                    break
            t *= 0.5
        else:
            # No decrease: either at the precision floor (accept) or stuck.
            if eps <= 1e-12 * scale and system.natural_residual(x[0], x[1]) <= KKT_TOL:
                status, message = "converged", "no further decrease at the precision floor"
            else:
                status, message = ("line_search_failed",
                                   f"no decrease along the Newton step at ({x[0]:g}, {x[1]:g})")
            break
        x = xn
        # Shrink the smoothing with the true residual (superlinear once close).
        r0 = float(np.max(np.abs(residual(x, 0.0)[0])))
        eps = min(0.2 * eps, r0)
    p, q, point = system.polish(float(x[0]), float(x[1]))
    if status != "converged" and point.residual <= KKT_TOL:
        # Degenerate complementarity slows Newton down; the active-set polish finished it.
        status = "converged"
    if status == "converged":
        ok, message = system.accept(p, q, True, status, point)
    else:
        ok = False
    return Run(start, p, q, ok, status, message, k, nfev, nfev, time.perf_counter() - t0)
