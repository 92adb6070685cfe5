"""Checks shared by the derivative sources: an admissible point, a finite answer, a valid step."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from model import Game, InadmissibleError, OptionError, discretize, spectral_radius
from model.errors import NumericalRangeError
from model.validation import check_probability

from .results import SourceDerivatives

__all__ = ["MAX_FD_STEP", "admissible_point", "check_finite", "check_step", "checked"]

#: Largest finite-difference step accepted.
MAX_FD_STEP = 0.01


def admissible_point(game: Game, p: Any, q: Any) -> tuple[float, float, float]:
    """``(p, q)`` checked as probabilities and as a point of the admissible set, with ``ρ`` there.

    Parameters
    ----------
    game : Game
        The game.
    p, q : object
        The point as given.

    Returns
    -------
    p, q : float
        The point.
    rho : float
        ``ρ(p, q) < 1``.

    Raises
    ------
    ProbabilityError
        ``p`` or ``q`` not a number in ``[0, 1]``.
    InadmissibleError
        ``ρ(p, q) ≥ 1``.
    """
    p = check_probability("p", p)
    q = check_probability("q", q)
    rho = spectral_radius(discretize(game), p, q)
    if not rho < 1.0:
        raise InadmissibleError(
            f"(p, q) = ({p:g}, {q:g}) is outside the admissible set: rho(p, q) = {rho:.6g} >= 1, "
            "the error covariance has no steady state and there is nothing meaningful to inspect"
        )
    return p, q, rho


def check_finite(game: Game, p: float, q: float, rho: float, values: dict[str, Any]) -> None:
    """Raise :class:`NumericalRangeError` naming the first value that is not finite.

    At an admissible point every derivative exists; one that is ``inf`` or
    ``NaN`` has overflowed double precision (for instance ``∂J1/∂p ≈ 1e520`` for
    the scalar example at ``h = 200``), and is said so rather than reported.

    Parameters
    ----------
    game : Game
        The game (for the hint: an unstable mode, or entries too far apart).
    p, q, rho : float
        The point and ``ρ`` there, for the message.
    values : dict
        Name → value (a number or an array) to check.

    Raises
    ------
    NumericalRangeError
        A value is not finite.
    """
    for name, value in values.items():
        if not np.all(np.isfinite(value)):
            mu = float(np.max(np.linalg.eigvals(discretize(game).A_bar).real))
            hint = (
                f"with the unstable mode mu = {mu:.4g} of A the error model grows like e^(2 h mu) "
                f"(h = {game.h:g}); a smaller h keeps it in range"
                if mu > 0
                else "the entries of A, G, Q, R1, R2 span too many orders of magnitude for double precision"
            )
            raise NumericalRangeError(
                f"{name} at (p, q) = ({p:g}, {q:g}) is not a finite number although rho = {rho:.6g} < 1: "
                f"it overflows double precision; {hint}"
            )


def checked(game: Game, p: float, q: float, rho: float, d: SourceDerivatives) -> SourceDerivatives:
    """``d`` if every derivative in it is finite, else :class:`NumericalRangeError`.

    Parameters
    ----------
    game : Game
        The game.
    p, q, rho : float
        The point and ``ρ`` there.
    d : SourceDerivatives
        One source's derivatives.

    Returns
    -------
    SourceDerivatives
        ``d``.

    Raises
    ------
    NumericalRangeError
        A gradient entry or a Hessian is not finite.
    """
    check_finite(game, p, q, rho, {f"{k} ({d.label})": v for k, v in d.to_dict().items()})
    check_finite(
        game, p, q, rho, {f"Hessian of J1 ({d.label})": d.hess_J1, f"Hessian of J2 ({d.label})": d.hess_J2}
    )
    return d


def check_step(name: str, value: Any) -> float:
    """A finite-difference step as a float in ``(0, MAX_FD_STEP]``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The step as given.

    Returns
    -------
    float

    Raises
    ------
    OptionError
        Not a number, or outside ``(0,`` :data:`MAX_FD_STEP` ``]``.
    """
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a number in (0, {MAX_FD_STEP:g}], got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(h) or h <= 0.0 or h > MAX_FD_STEP:
        raise OptionError(f"{name} must be a number in (0, {MAX_FD_STEP:g}], got {value!r}")
    return h
