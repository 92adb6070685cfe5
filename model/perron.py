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

__all__ = ["ARNOLDI_ATTEMPTS", "DENSE_RHO_MAX_N", "PERRON_PSD_TOL", "RHO_TOL", "PerronRoot"]

#: Relative accuracy ARPACK is asked for in ρ.
RHO_TOL = 1e-14
#: Up to this n, ρ comes from the dense vech operator (as in :mod:`model.admissible`).
DENSE_RHO_MAX_N = 8
#: The ARPACK runs tried in turn, (eigenvalues, Krylov basis, restarts), until one ends with the
#: Perron pair (a real eigenvalue of largest modulus with a semidefinite eigenvector) among its
#: converged pairs.  One eigenvalue is the cheap run and usually suffices; it fails where the
#: Perron root ties in modulus with complex pairs (weak controllers, Φ nearly block diagonal:
#: ARPACK does not converge) or where several eigenvalues cluster just below ρ (a short step:
#: it converges to a neighbour).  More eigenvalues with a wider basis separate them.
ARNOLDI_ATTEMPTS = ((1, 20, 300), (4, 40, 300), (12, 60, 1000))
#: The Perron eigenvector, as a symmetric matrix, is positive semidefinite: a computed one
#: whose smallest eigenvalue is below −this × its largest belongs to another eigenvalue.
PERRON_PSD_TOL = 1e-6
#: Eigenvalues within this fraction of the largest modulus tie with it (the real one is taken).
MODULUS_TIE_RTOL = 1e-10
#: An eigenvalue whose imaginary part is below this fraction of its modulus counts as real.
REAL_RTOL = 1e-8
#: Points whose ρ a :class:`PerronRoot` keeps (a sweep or a root-finder revisits recent ones).
RHO_KEPT = 256


class PerronRoot:
    """``ρ(p, q)`` of one game's ``Φ`` (N×N); the values of the last :data:`RHO_KEPT` points are kept.

    Parameters
    ----------
    Phi : numpy.ndarray
        The error model's ``Φ``, ``N × N`` with ``N = 2n``.
    """

    def __init__(self, Phi: np.ndarray) -> None:
        self.Phi = np.asarray(Phi, dtype=float)
        self.PhiT = np.ascontiguousarray(self.Phi.T)
        self.N = self.Phi.shape[0]
        self.n = self.N // 2
        self._cache: OrderedDict[tuple[float, float], float] = OrderedDict()
        self._perron: np.ndarray | None = None
        self._T: np.ndarray | None = None

    def known(self, p: float, q: float) -> float | None:
        """``ρ(p, q)`` if it was computed already, else ``None``.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        float or None
            The kept value, or ``None`` when the point is not among the last
            :data:`RHO_KEPT`.
        """
        return self._cache.get((float(p), float(q)))

    def rho(self, p: float, q: float, M: np.ndarray, tol: float = RHO_TOL) -> float:
        """``ρ(p, q)`` (``M`` the mask there): dense eigenvalues up to n = 8, else Arnoldi (ARPACK).

        Up to :data:`DENSE_RHO_MAX_N`, the dense vech operator's LAPACK
        eigenvalues.  Above, ARPACK on the eigenvalues of largest magnitude
        (``L`` is a positive map, so ``ρ`` is itself an eigenvalue with a
        positive semidefinite eigenvector, Krein–Rutman), started from the
        eigenvector found at the previous point: one eigenvalue first, then
        more with wider bases (:data:`ARNOLDI_ATTEMPTS`) until the Perron pair
        is among the converged ones.  With a short step many eigenvalues lie
        close to ``ρ`` (``Φ ≈ I + hĀ``), and weak controllers make some tie
        with it in modulus; requiring the semidefinite eigenvector is what
        tells the Perron pair from those neighbours.  The
        values of the last :data:`RHO_KEPT` points are kept.  Where no attempt finds the
        Perron pair the largest converged modulus is returned (``nan`` if none
        converged).  Σ∞ itself does not rely on this value: the Callback
        refuses a point by the positive-definiteness test of
        :meth:`model.structured_stein.StructuredStein.admissible`, which is
        exact.

        Parameters
        ----------
        p, q : float
            The point.
        M : numpy.ndarray
            The mask at ``(p, q)`` (:func:`model.stein.mask`), N×N.
        tol : float
            Relative accuracy asked of ARPACK.

        Returns
        -------
        float
            ``ρ(p, q)``; ``inf`` when ``Φ`` (or ``Φ ⊗ Φ``) is not finite,
            ``nan`` when no Arnoldi run converged.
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
                value = math.inf  # Φ ⊗ Φ overflows: ρ is beyond double precision
            else:
                value = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.any() else 0.0
        else:
            value = self._arnoldi(M, tol)
        self._cache[key] = value
        while len(self._cache) > RHO_KEPT:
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
        # One eigenvalue first.  Where ARPACK does not converge (eigenvalues of equal modulus: the
        # Perron root beside complex pairs, as when Φ is nearly block diagonal) or converges to a
        # neighbour (its eigenvector is not semidefinite), more at once with a wider basis, until
        # the Perron pair is among them.  Every converged value is an eigenvalue, so the largest
        # modulus seen is ρ or just below it.
        best = math.nan
        for k, ncv, maxiter in ARNOLDI_ATTEMPTS:
            got, vecs = self._eigs(op, v0, tol, k, ncv, maxiter)
            if len(got) == 0:
                continue
            top = float(np.abs(got).max())
            best = top if math.isnan(best) else max(best, top)
            perron = self._perron_vector(got, vecs)
            if perron is not None:
                self._perron = perron
                return top
        return best

    def _eigs(
        self, op, v0: np.ndarray, tol: float, k: int, ncv: int, maxiter: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """ARPACK's ``k`` eigenvalues of largest modulus, those it converged if it did not finish."""
        size = self.N * self.N
        k = min(k, size - 2)
        try:
            return spla.eigs(
                op, k=k, which="LM", tol=tol, v0=v0, ncv=min(size - 1, max(ncv, 2 * k + 1)), maxiter=maxiter
            )
        except spla.ArpackNoConvergence as err:
            return err.eigenvalues, err.eigenvectors

    def _perron_vector(self, vals: np.ndarray, vecs: np.ndarray) -> np.ndarray | None:
        """The warm start for the next point, if the pair of largest modulus is the Perron pair: a
        real eigenvalue whose eigenvector, as a symmetric matrix, is semidefinite; else ``None``."""
        if len(vals) == 0:
            return None
        top = np.abs(vals).max()
        tied = np.flatnonzero(np.abs(vals) >= (1.0 - MODULUS_TIE_RTOL) * top)
        i = int(tied[np.argmax(vals[tied].real)])  # of a tie in modulus, the real one
        lam = vals[i]
        if abs(lam.imag) > REAL_RTOL * abs(lam):
            return None
        X = vecs[:, i].real.reshape(self.N, self.N)
        X = X + X.T
        if np.trace(X) < 0:
            X = -X
        scale = float(np.abs(X).max())
        if not (scale > 0 and np.isfinite(scale)):
            return None
        w = np.linalg.eigvalsh(X / scale)
        if w[0] < -PERRON_PSD_TOL * w[-1]:
            return None
        return (X / scale).ravel() + np.eye(self.N).ravel()
