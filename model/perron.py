"""``ρ(p, q)``, the spectral radius of ``L(X) = M ∘ (Φ X Φ')``, without forming ``L`` above n = 8.

Up to :data:`DENSE_RHO_MAX_N` the dense vech operator's LAPACK eigenvalues
(at most 136 square); above, Arnoldi iteration (ARPACK) on ``X ↦ M ∘ (Φ X Φ')``
applied as two N×N products.  :class:`model.structured_stein.StructuredStein`
delegates its ``rho`` here.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import scipy.sparse.linalg as spla

from .stein import mask_vech, stein_reduced

__all__ = ["DENSE_RHO_MAX_N", "RHO_MAXITER", "RHO_TOL", "PerronRoot"]

#: Relative accuracy ARPACK is asked for in ρ.
RHO_TOL = 1e-14
#: Up to this n, ρ comes from the dense vech operator (as in :mod:`model.admissible`).
DENSE_RHO_MAX_N = 8
#: Restarts of ARPACK's implicitly restarted Arnoldi per ρ.
RHO_MAXITER = 3000


class PerronRoot:
    """``ρ(p, q)`` of one game's ``Φ`` (N×N); the values of the last 256 points are kept."""

    def __init__(self, Phi: np.ndarray) -> None:
        self.Phi = np.asarray(Phi, dtype=float)
        self.PhiT = np.ascontiguousarray(self.Phi.T)
        self.N = self.Phi.shape[0]
        self.n = self.N // 2
        self._cache: OrderedDict[tuple[float, float], float] = OrderedDict()
        self._perron: np.ndarray | None = None
        self._T: np.ndarray | None = None

    def known(self, p: float, q: float) -> float | None:
        """``ρ(p, q)`` if it was computed already, else ``None``."""
        return self._cache.get((float(p), float(q)))

    def rho(self, p: float, q: float, M: np.ndarray, tol: float = RHO_TOL) -> float:
        """``ρ(p, q)`` (``M`` the mask there): dense eigenvalues up to n = 8, else Arnoldi (ARPACK).

        Up to :data:`DENSE_RHO_MAX_N`, the dense vech operator's LAPACK
        eigenvalues.  Above, ARPACK is asked for the one eigenvalue of largest
        magnitude (``L`` is a positive map, so ``ρ`` is itself an eigenvalue,
        Krein–Rutman), started from the eigenvector found at the previous point;
        the values of the last 256 points are kept.  Limitation, measured: with
        ``h = 0.01`` many eigenvalues lie within 1e-5 of ``ρ`` and ARPACK can
        return a neighbour of the Perron root, up to 2e-6 relative below it
        (formation game, n = 16); random games n ≤ 8 agree with LAPACK to 1e-12.
        Σ∞ itself does not rely on this value: the Callback refuses a point by
        the positive-definiteness test of
        :meth:`model.structured_stein.StructuredStein.admissible`, which is exact.
        ``inf`` when ``Φ`` is not finite.
        """
        key = (float(p), float(q))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if not np.isfinite(self.Phi).all():
            return math.inf
        if self.n <= DENSE_RHO_MAX_N:
            # The vech operator is at most 136 square: LAPACK's eigenvalues cost less than Arnoldi.
            if self._T is None:
                self._T = stein_reduced(self.Phi)
            A = mask_vech(float(p), float(q), self.n)[:, None] * self._T
            if not np.isfinite(A).all():
                value = math.inf                  # Φ ⊗ Φ overflows: ρ is beyond double precision
            else:
                value = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.any() else 0.0
        else:
            value = self._arnoldi(M, tol)
        self._cache[key] = value
        while len(self._cache) > 256:
            self._cache.popitem(last=False)
        return value

    def _arnoldi(self, M: np.ndarray, tol: float) -> float:
        N = self.N
        if not M.any():
            return 0.0

        def mv(v):
            X = v.reshape(N, N)
            return (M * (self.Phi @ X @ self.PhiT)).ravel()

        op = spla.LinearOperator((N * N, N * N), matvec=mv, dtype=float)
        v0 = self._perron if self._perron is not None else np.eye(N).ravel()
        try:
            vals, vecs = spla.eigs(op, k=1, which="LM", tol=tol, v0=v0, ncv=min(N * N - 1, 20),
                                   maxiter=RHO_MAXITER)
        except spla.ArpackNoConvergence as err:
            vals, vecs = err.eigenvalues, err.eigenvectors
            if len(vals) == 0:
                return math.nan
        X = vecs[:, 0].real.reshape(N, N)
        X = X + X.T
        scale = float(np.abs(X).max())
        if scale > 0 and np.isfinite(scale):
            self._perron = (X if np.trace(X) >= 0 else -X).ravel() / scale + np.eye(N).ravel()
        return float(np.abs(vals[0]))
