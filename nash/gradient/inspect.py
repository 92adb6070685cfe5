"""The four derivative sources at one point, side by side."""

from __future__ import annotations

import itertools

import numpy as np

from model import DEFAULT_TRUNCATION, CostModel, Game, cost_model, discretize, truncation_bound

from .checks import admissible_point, check_finite, check_step, checked
from .finite_differences import DEFAULT_FD_HESSIAN_STEP, DEFAULT_FD_STEP, finite_difference_derivatives
from .results import SOURCES, GradientReport, SourceDerivatives, discrepancy
from .sylvester import sylvester_derivatives

__all__ = ["ad_derivatives", "inspect_gradients"]


def ad_derivatives(cm: CostModel, p: float, q: float, source: str) -> SourceDerivatives:
    t = cm.theta
    g1 = [float(v) for v in cm.grad_J1(p, q, t)]
    g2 = [float(v) for v in cm.grad_J2(p, q, t)]
    return SourceDerivatives(
        source=source, label=f"{source} [{cm.backend.label()}]",
        dJ1_dp=g1[0], dJ1_dq=g1[1], dJ2_dp=g2[0], dJ2_dq=g2[1],
        hess_J1=np.array(cm.hess_J1(p, q, t)), hess_J2=np.array(cm.hess_J2(p, q, t)),
    )


def inspect_gradients(
    game: Game, p: float, q: float, truncation: int = DEFAULT_TRUNCATION,
    fd_step: float = DEFAULT_FD_STEP, fd_hessian_step: float = DEFAULT_FD_HESSIAN_STEP,
) -> GradientReport:
    """Derivatives of ``J1``, ``J2`` at ``(p, q)`` from four independent sources.

    Parameters
    ----------
    game : Game
    p, q : float
        Probabilities of not transmitting; the point must be admissible.
    truncation : int
        ``t_p`` of the ``"truncated"`` source (default 400).
    fd_step, fd_hessian_step : float
        Finite-difference steps (defaults 1e-6 and 1e-4).

    Returns
    -------
    GradientReport

    Raises
    ------
    ProbabilityError
        ``p`` or ``q`` not a number in ``[0, 1]``.
    InadmissibleError
        ``ρ(p, q) ≥ 1``: Σ∞ does not exist, there is nothing to inspect.
    OptionError
        Invalid ``truncation`` or step, or a step too large for a point near
        the edge of the admissible set.
    NumericalRangeError
        A value or derivative at the point is not finite (it overflows double
        precision); no ``inf`` or ``NaN`` is ever reported.

    Notes
    -----
    The ``"truncated"`` source carries the truncation error of the series,
    ``O(t_p ρ^{t_p})`` for the derivatives, so it departs from the others
    near the edge of the admissible set; the others agree to rounding and
    finite-difference error.

    Examples
    --------
    >>> from model import load_game
    >>> r = inspect_gradients(load_game("examples/scalar.toml"), 0.3, 0.6)   # doctest: +SKIP
    >>> r["sylvester"].dJ1_dp, r.max_discrepancy                              # doctest: +SKIP
    """
    p, q, rho = admissible_point(game, p, q)
    check_step("fd_step", fd_step)
    check_step("fd_hessian_step", fd_hessian_step)
    exact = cost_model(game, "exact", None)
    trunc = cost_model(game, "truncated", truncation)
    sources: dict[str, SourceDerivatives] = {}
    with np.errstate(all="ignore"):
        J1, J2 = float(exact.J1(p, q, exact.theta)), float(exact.J2(p, q, exact.theta))
        bound = truncation_bound(discretize(game), p, q, int(trunc.truncation), rho)
        check_finite(game, p, q, rho, {"J1": J1, "J2": J2, "truncation_bound": bound})
        # The analytic sources first: if they overflow, that (not the stencil) is the answer.
        for name, compute in (("ad", lambda: ad_derivatives(exact, p, q, "ad")),
                              ("truncated", lambda: ad_derivatives(trunc, p, q, "truncated")),
                              ("sylvester", lambda: sylvester_derivatives(game, p, q))):
            sources[name] = checked(game, p, q, rho, compute())
        fd, stencil = finite_difference_derivatives(game, p, q, fd_step, fd_hessian_step)
        sources["fd"] = checked(game, p, q, rho, fd)
    grad_d: dict[str, float] = {}
    hess_d: dict[str, float] = {}
    for a, b in itertools.combinations(SOURCES, 2):
        grad_d[f"{a}-{b}"] = discrepancy(sources[a].gradient, sources[b].gradient)
        hess_d[f"{a}-{b}"] = discrepancy(sources[a].hessians, sources[b].hessians)
    return GradientReport(
        p=p, q=q, rho=rho, J1=J1, J2=J2,
        truncation=int(trunc.truncation), truncation_bound=bound,
        fd_step=float(fd_step), fd_hessian_step=float(fd_hessian_step), fd_stencil=stencil,
        sources=sources, discrepancy=grad_d, hessian_discrepancy=hess_d,
        max_discrepancy=max(grad_d.values()), max_hessian_discrepancy=max(hess_d.values()),
    )
