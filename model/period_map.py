"""The spectral radius of a schedule pair's period map, applied matrix-free (:mod:`model.periodic`).

The period map ``𝓐 = 𝓛_{L−1} ∘ … ∘ 𝓛_0`` on ``vech`` is formed on every unit vector at once
(:func:`period_matrix`, ``L`` batched congruences) for LAPACK's eigenvalues (:func:`formed_radius`),
or applied one vector at a time for ARPACK, with the power iteration where ARPACK does not
converge (:func:`arpack_radius`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["POWER_ITERATIONS_MAX", "arpack_radius", "formed_radius", "period_matrix"]

#: Iterations of the power method when ARPACK does not converge on the period map.
POWER_ITERATIONS_MAX = 2000


def formed_radius(Phi: np.ndarray, masks: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> float:
    """Spectral radius of the period map formed on every unit vector of ``vech`` at once.

    Parameters
    ----------
    Phi : numpy.ndarray
        The error's transition matrix.
    masks : numpy.ndarray
        Each step's mask on ``vech``, ``L × K``.
    rows, cols : numpy.ndarray
        The ``vech`` index pairs.

    Returns
    -------
    float
        ``ρ`` (``inf`` where the map overflows).
    """
    A = period_matrix(Phi, masks, rows, cols)
    if not np.all(np.isfinite(A)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def period_matrix(Phi: np.ndarray, masks: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The period map on ``vech``, column ``j`` its image of unit vector ``j`` (``L`` batched congruences).

    Parameters
    ----------
    Phi : numpy.ndarray
        The error's transition matrix.
    masks : numpy.ndarray
        Each step's mask on ``vech``, ``L × K``.
    rows, cols : numpy.ndarray
        The ``vech`` index pairs.

    Returns
    -------
    numpy.ndarray
        ``K × K``.
    """
    K = len(rows)
    N = Phi.shape[0]
    X = np.zeros((K, N, N))
    k = np.arange(K)
    X[k, rows, cols] = 1.0
    X[k, cols, rows] = 1.0
    with np.errstate(all="ignore"):
        for v in masks:
            Y = (Phi @ X @ Phi.T)[:, rows, cols] * v  # row j: the image of unit vector j
            X = np.zeros((K, N, N))
            X[:, rows, cols] = Y
            X[:, cols, rows] = Y
        return X[:, rows, cols].T  # column j: the map applied to unit vector j


def arpack_radius(period_map: Any, identity: np.ndarray, K: int) -> float:
    """Spectral radius of the (positive) period map applied matrix-free.

    The map sends positive semidefinite matrices to positive semidefinite ones
    (congruence, then a Schur product with a PSD mask), so ``𝓐(I) = 0`` means
    ``𝓐 = 0``: a step at which both players transmit zeroes every entry, and
    then ``ρ = 0`` exactly (ARPACK breaks down on such a map).  Otherwise ARPACK;
    where it does not converge, the power iteration from ``I``, whose norm ratio
    tends to ``ρ`` for a positive map.
    """
    from scipy.sparse.linalg import LinearOperator, eigs

    with np.errstate(all="ignore"):
        y = period_map(identity)
    if not np.all(np.isfinite(y)):
        return math.inf
    if not np.any(y):
        return 0.0
    op = LinearOperator((K, K), matvec=period_map, dtype=float)
    try:
        with np.errstate(all="ignore"):
            values = eigs(op, k=1, which="LM", return_eigenvectors=False, tol=1e-10)
    except Exception:  # noqa: BLE001 - ARPACK's failures (no convergence, breakdown): the power iteration decides
        values = np.array([math.nan])
    rho = float(np.max(np.abs(values)))
    if math.isfinite(rho):
        return rho
    x = identity / np.linalg.norm(identity)
    ratio = math.nan
    with np.errstate(all="ignore"):
        for _ in range(POWER_ITERATIONS_MAX):
            y = period_map(x)
            size = float(np.linalg.norm(y))
            if not math.isfinite(size):
                return math.inf
            if size == 0.0:
                return 0.0
            if abs(size - ratio) <= 1e-12 * size:
                return size
            ratio, x = size, y / size
    return ratio
