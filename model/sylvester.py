"""Quasi-triangular Sylvester equations in matrix products: ``S X − X Rᵀ = C``.

LAPACK's ``trsyl`` solves ``S X − X Rᵀ = C`` for quasi-upper-triangular ``S`` and ``R`` (real
Schur forms) one entry, or 2×2 bump, at a time: O(n³) flops at matrix–vector speed.  The
preconditioners of :mod:`model.krylov` apply it thousands of times per certified solve where an
eigenbasis of ``Φ`` is ill-conditioned (a long chain of agents), and there it was most of the time.

:func:`triangular_sylvester` splits the larger of the two dimensions in half (never through a
2×2 bump of the Schur form), solves the trailing half, moves its contribution to the other
half's right-hand side with one matrix product, and recurses; blocks of at most
:data:`LEAF_SIZE` go to ``trsyl``.  The flops are the same; almost all of them are now matrix
products.  The answer is the same up to rounding (each half is an exact solve of its own
equation).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["LEAF_SIZE", "triangular_sylvester"]

#: Blocks of at most this many rows and columns are solved by LAPACK's ``trsyl`` directly.
LEAF_SIZE = 64


def _split(T: np.ndarray, lo: int, hi: int) -> int:
    """A split point of ``T[lo:hi, lo:hi]`` near its middle that cuts no 2×2 bump."""
    m = (lo + hi) // 2
    if T[m, m - 1] != 0.0:
        m += 1
    return m


def triangular_sylvester(S: np.ndarray, R: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, int]:
    """``X`` with ``S X − X Rᵀ = C``, for ``S`` (m×m) and ``R`` (n×n) quasi-upper-triangular.

    Parameters
    ----------
    S, R : numpy.ndarray
        Real Schur forms (quasi-upper-triangular, 2×2 bumps for complex pairs).
    C : numpy.ndarray
        Right-hand side, shape ``(m, n)``.

    Returns
    -------
    X : numpy.ndarray
        The solution, shape ``(m, n)``.
    info : int
        LAPACK's ``info`` of the leaves: 0, or 1 where an eigenvalue of ``S`` and one of ``R``
        nearly coincide and ``trsyl`` perturbed them (as LAPACK reports it for the whole).
        Where a leaf had to scale its answer down to avoid overflow, the whole equation is
        handed to ``trsyl`` instead, so that one scale factor holds for all of ``X``.
    """
    S = np.asarray(S, dtype=float)
    R = np.asarray(R, dtype=float)
    X = np.array(C, dtype=float, order="C", copy=True)
    info = [0]
    ok = _solve(S, R, X, 0, S.shape[0], 0, R.shape[0], info)
    if not ok:
        Y, scale, code = sla.lapack.dtrsyl(S, R, np.asarray(C, dtype=float), tranb="T", isgn=-1)
        return Y / scale, int(code)
    return X, info[0]


def _solve(S, R, X, r0, r1, c0, c1, info) -> bool:
    """Solve the block ``X[r0:r1, c0:c1]`` in place; ``False`` where a leaf scaled its answer."""
    rows, cols = r1 - r0, c1 - c0
    if rows <= LEAF_SIZE and cols <= LEAF_SIZE:
        Y, scale, code = sla.lapack.dtrsyl(
            S[r0:r1, r0:r1], R[c0:c1, c0:c1], X[r0:r1, c0:c1], tranb="T", isgn=-1
        )
        if scale != 1.0 or code < 0:
            return False
        info[0] = max(info[0], int(code))
        X[r0:r1, c0:c1] = Y
        return True
    if rows >= cols:
        m = _split(S, r0, r1)
        # S22 X2 − X2 Rᵀ = C2, then S11 X1 − X1 Rᵀ = C1 − S12 X2.
        if not _solve(S, R, X, m, r1, c0, c1, info):
            return False
        X[r0:m, c0:c1] -= S[r0:m, m:r1] @ X[m:r1, c0:c1]
        return _solve(S, R, X, r0, m, c0, c1, info)
    m = _split(R, c0, c1)
    # Rᵀ is lower block triangular: S X2 − X2 R22ᵀ = C2, then S X1 − X1 R11ᵀ = C1 + X2 R12ᵀ.
    if not _solve(S, R, X, r0, r1, m, c1, info):
        return False
    X[r0:r1, c0:m] += X[r0:r1, m:c1] @ R[c0:m, m:c1].T
    return _solve(S, R, X, r0, r1, c0, m, info)
