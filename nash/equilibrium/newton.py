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
from collections.abc import Sequence

import casadi as ca
import numpy as np

from model.cost_graphs import CostGraphs
from model.numeric import sx_function
from model.pace import Pace

from ..kkt import KKT_TOL, KKTSystem
from ..options import integer_option, positive_option
from .base import EquilibriumMethod, SolveContext
from .results import Run

__all__ = ["NewtonMethod", "fischer_burmeister", "run_newton"]

#: Newton steps of one run.
NEWTON_MAX_ITER = 100
#: Initial smoothing of the Fischer–Burmeister function (it shrinks with the residual).
NEWTON_EPS0 = 1e-2
#: Converged when the unsmoothed residual is below this, relative to the size of ``F`` ...
NEWTON_RESIDUAL_RTOL = 1e-13
#: ... and the smoothing below this, likewise: the precision floor.
NEWTON_SMOOTHING_FLOOR = 1e-12
#: The backtracking gives up below this step length.
NEWTON_MIN_STEP = 1e-8
#: Sufficient decrease of the backtracking (Armijo's constant).
NEWTON_ARMIJO = 1e-4
#: A decrease within this of the size of ``F`` is rounding and accepted.
NEWTON_ROUNDING = 1e-15
#: Each step shrinks the smoothing to at most this fraction of its last value.
NEWTON_SMOOTHING_RATE = 0.2


def fischer_burmeister(graphs: CostGraphs) -> ca.Function:
    """``(x, eps, theta) -> (R, JR)``: the smoothed box Fischer–Burmeister residual and its Jacobian.

    Built once per graph structure and kept with the graphs.

    Parameters
    ----------
    graphs : model.CostGraphs
        The cost graphs of one structure and backend.

    Returns
    -------
    casadi.Function
    """
    return graphs.persistent("fischer_burmeister", lambda: _build_fischer_burmeister(graphs))


def _build_fischer_burmeister(graphs: CostGraphs) -> ca.Function:
    sym = graphs.symbol
    x = sym.sym("x", 2)
    eps = sym.sym("eps")
    theta = sym.sym("theta", graphs.n_theta)
    F = graphs.kkt.call({"p": x[0], "q": x[1], "theta": theta})["F"]

    def fb(u, v):
        return u + v - ca.sqrt(u**2 + v**2 + 2 * eps**2)

    R = ca.vertcat(*[fb(x[i], -fb(1 - x[i], -F[i])) for i in range(2)])
    return sx_function("fb", [x, eps, theta], [R, ca.jacobian(R, x)], ["x", "eps", "theta"], ["R", "JR"])


def run_newton(
    system: KKTSystem, start: tuple[float, float], max_iter: int = NEWTON_MAX_ITER, eps0: float = NEWTON_EPS0
) -> Run:
    """Damped, projected Newton on the smoothed Fischer–Burmeister system from ``start``.

    Parameters
    ----------
    system : KKTSystem
        The first-order map of the game.
    start : (float, float)
        The start point (clipped to the box).
    max_iter : int
        Newton steps at most.
    eps0 : float
        Initial smoothing.

    Returns
    -------
    Run

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    t0 = time.perf_counter()
    fb = fischer_burmeister(system.cm.graphs)
    theta = system.cm.theta
    x = np.clip(np.array(start, dtype=float), 0.0, 1.0)
    eps = eps0
    nfev = 0
    status, message = "max_iter", f"no convergence in {max_iter} Newton steps"

    # Under a command's clock (model.pace): refused when the next evaluation would end past the
    # limit (at n = 100 one evaluation of the residual and its Jacobian takes seconds).
    pace = Pace(
        "the Newton steps",
        None,
        "residual evaluation",
        "fewer --starts or a smaller max_iter (--option max_iter=N)",
    )

    def residual(xv, e):
        nonlocal nfev
        out = fb.call({"x": xv, "eps": e, "theta": theta})
        nfev += 1
        pace.tick(nfev)
        return np.array(out["R"]).ravel(), np.array(out["JR"])

    def admissible(xv):
        # The exact test that needs no eigenvalue: at n = 100 rho at one point took 18.6 s, the test one solve.
        return system.inside(xv[0], xv[1])

    k = 0
    for k in range(1, max_iter + 1):
        R, JR = residual(x, eps)
        R0 = residual(x, 0.0)[0]
        scale = max(1.0, float(np.max(np.abs(system.F(x[0], x[1])))))
        if np.max(np.abs(R0)) <= NEWTON_RESIDUAL_RTOL * scale and eps <= NEWTON_SMOOTHING_FLOOR * scale:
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
        while t > NEWTON_MIN_STEP:
            xn = np.clip(x + t * step, 0.0, 1.0)
            if admissible(xn):
                Rn = residual(xn, eps)[0]
                if (
                    np.all(np.isfinite(Rn))
                    and np.linalg.norm(Rn) <= (1 - NEWTON_ARMIJO * t) * norm + NEWTON_ROUNDING * scale
                ):
                    break
            t *= 0.5
        else:
            # No decrease: either at the precision floor (accept) or stuck.
            if eps <= NEWTON_SMOOTHING_FLOOR * scale and system.natural_residual(x[0], x[1]) <= KKT_TOL:
                status, message = "converged", "no further decrease at the precision floor"
            else:
                status, message = (
                    "line_search_failed",
                    f"no decrease along the Newton step at ({x[0]:g}, {x[1]:g})",
                )
            break
        x = xn
        # Shrink the smoothing with the true residual (superlinear once close).
        r0 = float(np.max(np.abs(residual(x, 0.0)[0])))
        eps = min(NEWTON_SMOOTHING_RATE * eps, r0)
    p, q, point = system.polish(float(x[0]), float(x[1]))
    if status != "converged" and point.residual <= KKT_TOL:
        # Degenerate complementarity slows Newton down; the active-set polish finished it.
        status = "converged"
    if status == "converged":
        ok, message = system.accept(p, q, True, status, point)
    else:
        ok = False
    return Run(start, p, q, ok, status, message, k, nfev, nfev, time.perf_counter() - t0)


class NewtonMethod(EquilibriumMethod):
    """``"mcp-newton"``: the complementarity problem as a smoothed square system, damped projected Newton.

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.
    """

    name = "mcp-newton"
    summary = "the same complementarity problem, Billups' smoothed Fischer-Burmeister form, damped Newton"
    options = (
        integer_option("max_iter", NEWTON_MAX_ITER, 1, "Newton steps per start"),
        positive_option("eps0", NEWTON_EPS0, "initial smoothing of the Fischer-Burmeister function"),
    )

    def prepare(self, context: SolveContext) -> None:
        fischer_burmeister(context.system.cm.graphs)

    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        return run_newton(context.system, start, **self.settings)
