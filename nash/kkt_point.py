"""The first-order conditions at one point, as numbers: natural residuals, held coordinates, the Newton step.

An equilibrium ``x = (p, q)`` solves the mixed complementarity problem
``x ∈ [0, 1]² ⊥ F(x)``, ``F = [∂J1/∂p, −∂J2/∂q]`` (:mod:`nash.kkt`).  Given
``x``, ``F`` and its Jacobian at one point — a :class:`KKTPoint` — this module
computes what every solver and certificate asks of them: the natural residual
``|x − Π[0,1](x − F)|`` (relative to the cost scale ``max(1, |J1|, |J2|)``), the
coordinates a bound holds, and the Newton step on ``F = 0`` in the others, in
closed form (two unknowns at most).  Nothing here evaluates a cost model; that
is :class:`nash.kkt.KKTSystem`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "KKTPoint",
    "clip_unit",
    "cost_scale",
    "free_coordinates",
    "natural_residuals",
    "newton_step",
]

#: A pivot of the 2×2 Newton matrix below this fraction of its largest entry (squared, for the
#: determinant) counts as singular.
PIVOT_RTOL = 1e-14


def cost_scale(J1: float, J2: float) -> float:
    """``max(1, |J1|, |J2|)``; 1 when either is not finite.

    Parameters
    ----------
    J1, J2 : float
        The costs at a point.

    Returns
    -------
    float
        The scale residuals are divided by, so that a game whose costs are
        multiplied by a constant is solved to the same digits.
    """
    if not (math.isfinite(J1) and math.isfinite(J2)):
        return 1.0
    return max(1.0, abs(J1), abs(J2))


def natural_residuals(x: np.ndarray, F: np.ndarray) -> np.ndarray:
    """``|x_i − Π[0,1](x_i − F_i)|`` for each coordinate (zero exactly at a KKT point).

    Parameters
    ----------
    x : array_like
        The point ``(p, q)``.
    F : array_like
        The first-order map there.

    Returns
    -------
    numpy.ndarray
        One residual per coordinate.

    Examples
    --------
    >>> from nash.kkt import natural_residuals
    >>> natural_residuals([0.0, 0.5], [2.0, -0.25]).tolist()
    [0.0, 0.25]
    """
    x = np.asarray(x, dtype=float)
    return np.abs(x - np.clip(x - np.asarray(F, dtype=float), 0.0, 1.0))


def free_coordinates(x: np.ndarray, F: np.ndarray) -> list[int]:
    """The coordinates not held at a bound (``x_i = 0`` with ``F_i ≥ 0``, ``x_i = 1`` with ``F_i ≤ 0``).

    Parameters
    ----------
    x : array_like
        The point ``(p, q)``.
    F : array_like
        The first-order map there.

    Returns
    -------
    list of int
        Indices of the free coordinates.
    """
    return [i for i in range(len(x)) if not _held(float(x[i]), float(F[i]))]


def newton_step(F: np.ndarray, JF: np.ndarray, free: list[int]) -> np.ndarray | None:
    """Newton step ``d`` on ``F = 0`` over ``free`` (zero elsewhere); ``None`` if singular or not finite.

    Two unknowns at most: solved in closed form (numpy's general solver costs
    more than an evaluation of ``F`` here); a pivot below :data:`PIVOT_RTOL`
    of the matrix's size counts as singular.

    Parameters
    ----------
    F : array_like
        The first-order map, 2 entries.
    JF : array_like
        Its 2×2 Jacobian.
    free : list of int
        The coordinates to step in (:func:`free_coordinates`).

    Returns
    -------
    numpy.ndarray or None
        The step, zero in the held coordinates.
    """
    d = _step(
        float(F[0]),
        float(F[1]),
        float(JF[0, 0]),
        float(JF[0, 1]),
        float(JF[1, 0]),
        float(JF[1, 1]),
        0 in free,
        1 in free,
    )
    return None if d is None else np.array(d)


def clip_unit(v: float) -> float:
    """``v`` clipped to ``[0, 1]``: the projection on the box of one coordinate.

    Parameters
    ----------
    v : float
        A coordinate.

    Returns
    -------
    float
    """
    return 0.0 if v < 0.0 else min(v, 1.0)


def _held(x: float, f: float) -> bool:
    return (x == 0.0 and f >= 0.0) or (x == 1.0 and f <= 0.0)


def _step(
    f1: float, f2: float, a: float, b: float, c: float, e: float, free1: bool, free2: bool
) -> tuple[float, float] | None:
    size = max(abs(a), abs(b), abs(c), abs(e))
    if free1 and free2:
        det = a * e - b * c
        if not abs(det) > PIVOT_RTOL * size * size:
            return None
        d = ((-f1 * e + b * f2) / det, (c * f1 - a * f2) / det)
    elif free1:
        if not abs(a) > PIVOT_RTOL * size:
            return None
        d = (-f1 / a, 0.0)
    elif free2:
        if not abs(e) > PIVOT_RTOL * size:
            return None
        d = (0.0, -f2 / e)
    else:
        d = (0.0, 0.0)
    return d if math.isfinite(d[0]) and math.isfinite(d[1]) else None


@dataclass(frozen=True)
class KKTPoint:
    """The first-order map at one point ``(p, q)``, from one evaluation.

    Attributes
    ----------
    p, q, J1, J2 : float
        The point and the costs there.
    F1, F2 : float
        ``F = [∂J1/∂p, −∂J2/∂q]``.
    JF : tuple of float
        Its Jacobian, row by row: ``(∂F1/∂p, ∂F1/∂q, ∂F2/∂p, ∂F2/∂q)``.
    scale : float
        ``max(1, |J1|, |J2|)``.
    """

    p: float
    q: float
    J1: float
    J2: float
    F1: float
    F2: float
    JF: tuple[float, float, float, float]
    scale: float

    @property
    def x(self) -> np.ndarray:
        """The point as an array ``[p, q]``."""
        return np.array([self.p, self.q])

    @property
    def F(self) -> np.ndarray:
        """The first-order map as an array ``[F1, F2]``."""
        return np.array([self.F1, self.F2])

    @property
    def jacobian(self) -> np.ndarray:
        """The Jacobian as a 2×2 array."""
        return np.array(self.JF).reshape(2, 2)

    @property
    def finite(self) -> bool:
        """Whether both entries of ``F`` are finite numbers."""
        return math.isfinite(self.F1) and math.isfinite(self.F2)

    @property
    def residuals(self) -> tuple[float, float]:
        """Natural residual of each coordinate, absolute."""
        return abs(self.p - clip_unit(self.p - self.F1)), abs(self.q - clip_unit(self.q - self.F2))

    @property
    def residual(self) -> float:
        """Largest natural residual relative to the cost scale."""
        s = self.scale
        return max(
            abs(self.p - clip_unit(self.p - self.F1 / s)), abs(self.q - clip_unit(self.q - self.F2 / s))
        )

    def newton_step(self, free: tuple[bool, bool] | None = None) -> tuple[float, float] | None:
        """Newton step on the coordinates not held at a bound (or on ``free``); ``None`` if singular.

        Parameters
        ----------
        free : pair of bool, optional
            Which coordinates to step in (default: those no bound holds).

        Returns
        -------
        tuple of float or None
            The step ``(dp, dq)``; ``None`` if the matrix is singular or the
            step not finite.
        """
        if free is None:
            free = (not _held(self.p, self.F1), not _held(self.q, self.F2))
        return _step(self.F1, self.F2, *self.JF, *free)
