"""Derivatives of the costs by finite differences of cost values (the exact backend's where it fits).

Second-order stencils: central where every point of the stencil lies in the
box and the admissible set, one-sided (mirrored) otherwise.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

from model import CostModel, Game, OptionError, cost_model, discretize
from model.admissible import admissible_points

from ..names import DEFAULT_FD_HESSIAN_STEP, DEFAULT_FD_STEP
from .checks import admissible_point, check_step
from .results import SourceDerivatives

__all__ = ["DEFAULT_FD_HESSIAN_STEP", "DEFAULT_FD_STEP", "finite_difference_derivatives"]


# Offsets (in steps) and weights (times h^-order) of second-order-accurate stencils.
_FIRST = {
    "central": ((-1, 1), (-0.5, 0.5)),
    "forward": ((0, 1, 2), (-1.5, 2.0, -0.5)),
    "backward": ((0, -1, -2), (1.5, -2.0, 0.5)),
}
_SECOND = {
    "central": ((-1, 0, 1), (1.0, -2.0, 1.0)),
    "forward": ((0, 1, 2, 3), (2.0, -5.0, 4.0, -1.0)),
    "backward": ((0, -1, -2, -3), (2.0, -5.0, 4.0, -1.0)),
}
# Central first; then one-sided in one variable; then in both.
_PREFERENCE = [
    ("central", "central"),
    ("forward", "central"),
    ("backward", "central"),
    ("central", "forward"),
    ("central", "backward"),
] + [(a, b) for a in ("forward", "backward") for b in ("forward", "backward")]


def _gradient_points(kinds: tuple[str, str], h: float) -> list[tuple[float, float]]:
    (op, _), (oq, _) = _FIRST[kinds[0]], _FIRST[kinds[1]]
    return [(o * h, 0.0) for o in op] + [(0.0, o * h) for o in oq]


def _hessian_points(kinds: tuple[str, str], h: float) -> list[tuple[float, float]]:
    (sp, _), (sq, _) = _SECOND[kinds[0]], _SECOND[kinds[1]]
    (fp, _), (fq, _) = _FIRST[kinds[0]], _FIRST[kinds[1]]
    pts = [(o * h, 0.0) for o in sp] + [(0.0, o * h) for o in sq]
    return pts + [(a * h, b * h) for a, b in itertools.product(fp, fq)]


def _choose_stencil(
    game: Game,
    p: float,
    q: float,
    h: float,
    points: Callable[[tuple[str, str], float], list[tuple[float, float]]],
    what: str,
) -> tuple[str, str]:
    em = discretize(game)
    for kinds in _PREFERENCE:
        pts = [(p + dp, q + dq) for dp, dq in points(kinds, h)]
        # Admissibility by the exact test, which needs no eigenvalue above n = 8 (there ρ can take
        # seconds a point, on a strongly non-normal game the better part of a minute).
        if (
            all(0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 for a, b in pts)
            and admissible_points(em, [a for a, _ in pts], [b for _, b in pts]).all()
        ):
            return kinds
    step_name = "fd_step (--fd-step)" if what == "gradient" else "fd_hessian_step (--fd-hessian-step)"
    raise OptionError(
        f"{step_name} = {h:g} is too large at (p, q) = ({p:g}, {q:g}): every second-order "
        f"finite-difference stencil for the {what} leaves [0, 1]^2 or the admissible set rho < 1, or "
        "has a point that could not be shown inside it (the point is admissible but within a few steps "
        "of its edge); use a smaller step"
    )


def finite_difference_derivatives(
    game: Game,
    p: float,
    q: float,
    step: float = DEFAULT_FD_STEP,
    hessian_step: float = DEFAULT_FD_HESSIAN_STEP,
    values: CostModel | None = None,
) -> tuple[SourceDerivatives, dict[str, dict[str, str]]]:
    """Derivatives by finite differences of cost values.

    Parameters
    ----------
    game : Game
        The game.
    p, q : float
        A point of the admissible set.
    step : float
        Step of the first differences (gradients), default 1e-6.
    hessian_step : float
        Step of the second differences (Hessians), default 1e-4.
    values : CostModel, optional
        Whose values are differenced (default: the exact backend's; above
        its size, :func:`nash.gradient.inspect.value_backend` gives the
        structured one, whose values carry its GMRES tolerance, relative
        1e-13 of the residual, partly cancelled in the differences of nearby
        points; divided by the step, it sets the accuracy of the differences).

    Returns
    -------
    derivatives : SourceDerivatives
        Labelled with the stencil kind and steps.
    stencil : dict
        ``{"gradient": {"p": kind, "q": kind}, "hessian": {...}}``.

    Raises
    ------
    ProbabilityError, InadmissibleError
        ``(p, q)`` outside ``[0, 1]²`` or with ``ρ(p, q) ≥ 1``.
    OptionError
        A step outside ``(0, 0.01]``, or too large for the point: every
        stencil leaves ``[0, 1]²`` or the admissible set (the point is within
        a few steps of its edge).

    Notes
    -----
    Every stencil is second-order accurate.  Central (``(f(x+h) − f(x−h))/2h``
    and ``(f(x+h) − 2f(x) + f(x−h))/h²``) where all its points lie in
    ``[0, 1]²`` and in ``{ρ < 1}``; otherwise one-sided
    (``(−3f(x) + 4f(x+h) − f(x+2h))/2h`` and
    ``(2f(x) − 5f(x+h) + 4f(x+2h) − f(x+3h))/h²``, or mirrored).  The mixed
    second derivative is the product of the two first-difference stencils
    with the Hessian step.
    """
    p, q, _ = admissible_point(game, p, q)
    h = check_step("fd_step", step)
    hh = check_step("fd_hessian_step", hessian_step)
    cm = values if values is not None else cost_model(game, "exact", None)
    gk = _choose_stencil(game, p, q, h, _gradient_points, "gradient")
    hk = _choose_stencil(game, p, q, hh, _hessian_points, "Hessian")
    cache: dict[tuple[float, float], tuple[float, float]] = {}

    def J(a: float, b: float) -> tuple[float, float]:
        if (a, b) not in cache:
            cache[(a, b)] = (float(cm.J1(a, b, cm.theta)), float(cm.J2(a, b, cm.theta)))
        return cache[(a, b)]

    def first(kind: str, axis: int, step_: float) -> np.ndarray:
        offsets, weights = _FIRST[kind]
        total = np.zeros(2)
        for o, w in zip(offsets, weights):
            pt = (p + o * step_, q) if axis == 0 else (p, q + o * step_)
            total += w * np.array(J(*pt))
        return total / step_

    def second(kind: str, axis: int) -> np.ndarray:
        offsets, weights = _SECOND[kind]
        total = np.zeros(2)
        for o, w in zip(offsets, weights):
            pt = (p + o * hh, q) if axis == 0 else (p, q + o * hh)
            total += w * np.array(J(*pt))
        return total / hh**2

    def mixed() -> np.ndarray:
        (op, wp), (oq, wq) = _FIRST[hk[0]], _FIRST[hk[1]]
        total = np.zeros(2)
        for (a, wa), (b, wb) in itertools.product(zip(op, wp), zip(oq, wq)):
            total += wa * wb * np.array(J(p + a * hh, q + b * hh))
        return total / hh**2

    d_p, d_q = first(gk[0], 0, h), first(gk[1], 1, h)
    h_pp, h_qq, h_pq = second(hk[0], 0), second(hk[1], 1), mixed()
    H1 = np.array([[h_pp[0], h_pq[0]], [h_pq[0], h_qq[0]]])
    H2 = np.array([[h_pp[1], h_pq[1]], [h_pq[1], h_qq[1]]])
    stencil = {"gradient": {"p": gk[0], "q": gk[1]}, "hessian": {"p": hk[0], "q": hk[1]}}
    kind = "central" if gk == ("central", "central") else "one-sided"
    d = SourceDerivatives(
        source="fd",
        label=f"fd [{kind}, h={h:g}/{hh:g}"
        + ("" if cm.backend.name == "exact" else f", {cm.backend.label()} values")
        + "]",
        dJ1_dp=float(d_p[0]),
        dJ1_dq=float(d_q[0]),
        dJ2_dp=float(d_p[1]),
        dJ2_dq=float(d_q[1]),
        hess_J1=H1,
        hess_J2=H2,
    )
    return d, stencil
