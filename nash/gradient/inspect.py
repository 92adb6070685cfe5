"""The derivative sources at one point, side by side."""

from __future__ import annotations

import itertools

import numpy as np

from model import (
    DEFAULT_TRUNCATION,
    CostModel,
    Game,
    ProblemSizeError,
    cost_model,
    discretize,
    truncation_bound,
)
from model.sigma import make_sigma_backend, size_refusal

from .checks import admissible_point, check_finite, check_step, checked
from .finite_differences import DEFAULT_FD_HESSIAN_STEP, DEFAULT_FD_STEP, finite_difference_derivatives
from .results import SOURCES, GradientReport, SourceDerivatives, discrepancy
from .sylvester import sylvester_derivatives, sylvester_refusal

__all__ = ["ad_derivatives", "inspect_gradients", "value_backend"]


def ad_derivatives(cm: CostModel, p: float, q: float, source: str) -> SourceDerivatives:
    """Gradients and Hessians of one backend's cost graphs by CasADi's algorithmic differentiation.

    Parameters
    ----------
    cm : CostModel
        The cost model of the backend.
    p, q : float
        The point (admissible; not checked here).
    source : str
        The source's name in the report (``"ad"``, ``"structured"``, ``"truncated"``).

    Returns
    -------
    SourceDerivatives
        Labelled with the source and the backend.
    """
    t = cm.theta
    g1 = [float(v) for v in cm.grad_J1(p, q, t)]
    g2 = [float(v) for v in cm.grad_J2(p, q, t)]
    return SourceDerivatives(
        source=source,
        label=f"{source} [{cm.backend.label()}]",
        dJ1_dp=g1[0],
        dJ1_dq=g1[1],
        dJ2_dp=g2[0],
        dJ2_dq=g2[1],
        hess_J1=np.array(cm.hess_J1(p, q, t)),
        hess_J2=np.array(cm.hess_J2(p, q, t)),
    )


def value_backend(game: Game) -> str:
    """The backend whose cost values the report quotes and the finite differences use: ``"exact"``
    (one LU node, values to rounding) where it fits, else ``"structured"``.

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    str
        ``"exact"`` or ``"structured"``.

    Raises
    ------
    ProblemSizeError
        Neither fits the game.
    """
    if size_refusal("exact", game.n) is None:
        return "exact"
    why = size_refusal("structured", game.n)
    if why is None:
        return "structured"
    raise ProblemSizeError(f"the gradient inspection cannot run: {why}")


def inspect_gradients(
    game: Game,
    p: float,
    q: float,
    truncation: int = DEFAULT_TRUNCATION,
    fd_step: float = DEFAULT_FD_STEP,
    fd_hessian_step: float = DEFAULT_FD_HESSIAN_STEP,
) -> GradientReport:
    """Derivatives of ``J1``, ``J2`` at ``(p, q)`` from up to five independent sources.

    Sources whose size estimate exceeds its limits for the game's ``n`` are
    not run; the report names them and says why (``GradientReport.not_run``),
    and compares the others.

    Parameters
    ----------
    game : Game
        The game.
    p, q : float
        Probabilities of not transmitting; the point must be admissible.
    truncation : int
        ``t_p`` of the ``"truncated"`` source (default 400).
    fd_step, fd_hessian_step : float
        Finite-difference steps (defaults 1e-6 and 1e-4).

    Returns
    -------
    GradientReport
        Every source's derivatives and their pairwise discrepancies.

    Raises
    ------
    ProblemSizeError
        Neither the exact nor the structured backend fits the game.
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
    >>> r = inspect_gradients(load_game("examples/scalar.toml"), 0.3, 0.6)
    >>> list(r.sources)
    ['ad', 'structured', 'truncated', 'sylvester', 'fd']
    >>> round(r["sylvester"].dJ1_dp, 6), r.max_discrepancy < 1e-6
    (-7.391568, True)
    """
    check_step("fd_step", fd_step)
    check_step("fd_hessian_step", fd_hessian_step)
    t_p = int(make_sigma_backend("truncated", truncation).truncation)  # validated even if not run
    values = cost_model(game, value_backend(game), None)  # before ρ: refuses a game too large for all
    p, q, rho = admissible_point(game, p, q)
    not_run: dict[str, str] = {}
    models: dict[str, CostModel] = {}
    for source, sigma, t in (
        ("ad", "exact", None),
        ("structured", "structured", None),
        ("truncated", "truncated", truncation),
    ):
        why = size_refusal(sigma, game.n, t)
        if why is None:
            models[source] = cost_model(game, sigma, t)
        else:
            not_run[source] = why
    why = sylvester_refusal(game.n)
    if why is not None:
        not_run["sylvester"] = why
    trunc = models.get("truncated")
    sources: dict[str, SourceDerivatives] = {}
    with np.errstate(all="ignore"):
        J1, J2 = float(values.J1(p, q, values.theta)), float(values.J2(p, q, values.theta))
        bound = truncation_bound(discretize(game), p, q, t_p, rho) if trunc is not None else None
        check_finite(
            game, p, q, rho, {"J1": J1, "J2": J2, **({} if bound is None else {"truncation_bound": bound})}
        )
        # The analytic sources first: if they overflow, that (not the stencil) is the answer.
        for name in SOURCES[:-1]:
            if name in not_run:
                continue
            d = (
                sylvester_derivatives(game, p, q)
                if name == "sylvester"
                else ad_derivatives(models[name], p, q, name)
            )
            sources[name] = checked(game, p, q, rho, d)
        fd, stencil = finite_difference_derivatives(game, p, q, fd_step, fd_hessian_step, values)
        sources["fd"] = checked(game, p, q, rho, fd)
    grad_d: dict[str, float] = {}
    hess_d: dict[str, float] = {}
    for a, b in itertools.combinations([s for s in SOURCES if s in sources], 2):
        grad_d[f"{a}-{b}"] = discrepancy(sources[a].gradient, sources[b].gradient)
        hess_d[f"{a}-{b}"] = discrepancy(sources[a].hessians, sources[b].hessians)
    return GradientReport(
        p=p,
        q=q,
        rho=rho,
        J1=J1,
        J2=J2,
        values=values.backend.label(),
        truncation=t_p,
        truncation_bound=bound,
        fd_step=float(fd_step),
        fd_hessian_step=float(fd_hessian_step),
        fd_stencil=stencil,
        sources=sources,
        not_run=not_run,
        discrepancy=grad_d,
        hessian_discrepancy=hess_d,
        max_discrepancy=max(grad_d.values()),
        max_hessian_discrepancy=max(hess_d.values()),
    )
