"""``"pgd"``: the paper's Algorithm 1, projected gradient steps, the baseline.

``x ← Π[0,1](x − η f'(x))`` until ``|x_new − x| ≤ κ`` (paper: ``η = κ = 1e-4``).
With ``η = κ`` it stops as soon as ``|f'| ≤ 1``: a stationary point only to
that accuracy, and no global check.  Its derivative is the one of the cost
itself (:mod:`model.cost_graphs`), not the paper's printed sign.  Each step is one
plain ``casadi.Function`` call (no numeric buffers): as a baseline it is the
algorithm written plainly, and its timings compare with the paper's, not
with this package's fast paths.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from model.pace import Pace

from ..names import PGD_SERIES_MAX_N
from ..options import integer_option, positive_option, probability_option
from .base import BestResponseMethod
from .problem import PlayerProblem
from .results import BestResponseResult, Tally

__all__ = ["ProjectedGradient", "pgd_best_response", "projected_gradient"]

#: The paper's step and stopping tolerance of Algorithm 1.
PAPER_ETA = PAPER_KAPPA = 1e-4
#: Steps of one run of Algorithm 1 at most.
PGD_MAX_STEPS = 100_000


def projected_gradient(
    gradient: Callable[[float], float], x0: float, eta: float, kappa: float, max_iter: int
) -> tuple[float, int, str]:
    """The paper's Algorithm 1: ``x ← Π[0,1](x − η f'(x))`` until ``|x_new − x| ≤ κ``.

    Parameters
    ----------
    gradient : callable
        ``f'(x)``.
    x0 : float
        The start.
    eta : float
        The step ``η``.
    kappa : float
        Stop when a step moves at most ``κ``.
    max_iter : int
        Steps at most.

    Returns
    -------
    x : float
        The last iterate.
    steps : int
        Gradient evaluations.
    status : str
        ``"converged"``, ``"max_iter"`` or ``"non_finite"`` (a gradient that
        is not a finite number; ``x`` is then the point where it was taken).

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    x = x0
    # Under a command's clock (model.pace): refused when the next step would end past the limit.
    pace = Pace("the projected-gradient steps", None, "step", "a larger eta or a smaller max_iter (--option)")
    for k in range(1, max_iter + 1):
        pace.tick(k - 1)
        g = gradient(x)
        if not math.isfinite(g):
            return x, k, "non_finite"
        x_new = min(1.0, max(0.0, x - eta * g))
        if abs(x_new - x) <= kappa:
            return x_new, k, "converged"
        x = x_new
    return x, max_iter, "max_iter"


def pgd_best_response(
    problem: PlayerProblem, y: float, x0: float, eta: float, kappa: float, max_iter: int, t0: float
) -> BestResponseResult:
    """Algorithm 1 on the player's own objective, with the verdict on its end point.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    x0, eta, kappa : float
        Start, step and stopping tolerance (:func:`projected_gradient`).
    max_iter : int
        Steps at most.
    t0 : float
        ``time.perf_counter()`` when the request began.

    Returns
    -------
    BestResponseResult
        ``success`` when Algorithm 1 converged inside ``D``; never verified as global.
    """
    x, k, status = projected_gradient(lambda v: problem.gradient(v, y), x0, eta, kappa, max_iter)
    tally = Tally(nit=k, nfev=1, ngev=k)
    none = {"multiplier": 0.0, "active_bound": None, "interval": None, "edge": None}
    if status == "non_finite":
        return problem.result(
            y,
            "pgd",
            t0,
            tally,
            x=x,
            f=math.nan,
            success=False,
            status="non_finite",
            message=f"the gradient is not finite at x = {x:g}",
            **none,
        )
    if not problem.rho(x, y) < 1.0:
        return problem.result(
            y,
            "pgd",
            t0,
            tally,
            x=x,
            f=math.nan,
            success=False,
            status="left_admissible_set",
            message=f"the iterate x = {x:g} left the admissible set (rho >= 1); the cost graph means "
            "nothing there",
            **none,
        )
    if status == "max_iter":
        return problem.result(
            y,
            "pgd",
            t0,
            tally,
            x=x,
            f=problem.value(x, y),
            success=False,
            status="max_iter",
            message=f"no convergence in {max_iter} projected-gradient steps",
            **none,
        )
    active = "upper" if x == 1.0 else "lower" if x == 0.0 else None
    # At an active bound the multiplier is the derivative pushing against it (CasADi's sign).
    mult = -problem.gradient(x, y) if active else 0.0
    return problem.result(
        y,
        "pgd",
        t0,
        tally,
        x=x,
        f=problem.value(x, y),
        success=True,
        status="converged",
        message=f"|x_new - x| <= kappa = {kappa:g} after {k} steps (Algorithm 1; a stationary point "
        "to the accuracy eta*|gradient| <= kappa, not a verified global best response)",
        multiplier=mult,
        active_bound=active,
        interval=None,
        edge=None,
    )


class ProjectedGradient(BestResponseMethod):
    """``"pgd"``: the paper's Algorithm 1 from ``x0``, the baseline; its answers are not verified as global.

    Parameters
    ----------
    options : mapping, optional
        ``x0``, ``eta``, ``kappa``, ``max_iter`` (see :attr:`options`).
    """

    name = "pgd"
    summary = "the paper's Algorithm 1: projected gradient steps, a local stationary point"
    options = (
        probability_option("x0", 0.5, "the start"),
        positive_option("eta", PAPER_ETA, "the step"),
        positive_option("kappa", PAPER_KAPPA, "stop when a step moves at most this much"),
        integer_option("max_iter", PGD_MAX_STEPS, 1, "steps at most"),
    )

    @classmethod
    def default_sigma(cls, game: Any) -> str | None:
        # The paper's truncated series on the games small enough for its steps, as the paper's
        # equilibrium method.
        return "truncated" if game.n <= PGD_SERIES_MAX_N else None

    def run(self, problem: PlayerProblem, y: float, t0: float) -> BestResponseResult:
        o = self.settings
        return pgd_best_response(problem, y, o["x0"], o["eta"], o["kappa"], o["max_iter"], t0)
