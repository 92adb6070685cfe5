"""``ρ(p, q)``, the spectral radius of ``L(X) = M ∘ (Φ X Φ')``, without forming ``L`` above n = 8.

Up to :data:`DENSE_RHO_MAX_N` the dense vech operator's LAPACK eigenvalues
(at most 136 square).  Above, with a solver of ``(σ I − L) Y = C`` at hand
(:class:`model.structured_stein.StructuredStein` passes its own), a
shift-and-invert subspace iteration (:meth:`PerronRoot.subspace`); without
one, or where that does not converge, Arnoldi iteration (ARPACK) on
``X ↦ M ∘ (Φ X Φ')`` applied as two N×N products.

Why not Arnoldi alone: with a short step ``Φ ≈ I + hĀ``, and the eigenvalues
of ``L`` are the products of pairs of eigenvalues of ``Φ`` weighted by the
mask, thousands of them within a fraction of a percent of ``ρ``.  ARPACK then
needs thousands of products and restarts (15–40 s at n = 50 on the chain of
the benchmark); after the shift ``σ`` just above ``ρ`` and the inversion, the
Perron root stands alone, and a dozen solves of the structured Stein solver
find it.

:class:`model.structured_stein.StructuredStein` delegates its ``rho`` here.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
import scipy.sparse.linalg as spla

from .stein import mask_vech, stein_reduced

__all__ = [
    "ARNOLDI_ATTEMPTS",
    "DENSE_RHO_MAX_N",
    "PERRON_PSD_TOL",
    "RHO_TOL",
    "SUBSPACE_MAX_SOLVES",
    "SUBSPACE_RESIDUAL_RTOL",
    "SUBSPACE_SHIFT",
    "SUBSPACE_SOLVE_RTOL",
    "PerronRoot",
    "RhoDeadline",
]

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
#: The subspace iteration's shift sits this fraction above its best upper bound of ``ρ``: close
#: enough that the Perron root stands apart after the inversion, far enough that the solves stay
#: well conditioned (about ten GMRES iterations each on the benchmark's games).
SUBSPACE_SHIFT = 1e-4
#: Once a Perron Ritz pair ``(θ, x)`` has relative residual ``r``, the shift is taken above
#: ``θ (1 + max(this × r, SUBSPACE_SHIFT))`` where that is below the upper bound.
SUBSPACE_SHIFT_MARGIN = 10.0
#: Inverse-iteration steps that open the subspace (each tightens the upper bound and the shift).
SUBSPACE_OPENING = 3
#: Solves of the subspace iteration at most, before it gives way to ARPACK.
SUBSPACE_MAX_SOLVES = 40
#: It stops when the Ritz pair's residual ``‖L(x) − θ x‖`` is below this times ``θ ‖x‖``.
SUBSPACE_RESIDUAL_RTOL = 1e-13
#: Where the subspace stops growing (the next direction lies in it to rounding) or the solves run
#: out, a Ritz pair whose residual is below this, relative, is accepted all the same: in a tight
#: cluster (a player that never transmits, ``q = 1``, on the benchmark's chain) the residual
#: stalls near 1e-8 with ``θ`` within 2e-9 of ARPACK's ``ρ``.
SUBSPACE_STALL_RTOL = 1e-7
#: Accuracy asked of each solve (relative residual).
SUBSPACE_SOLVE_RTOL = 1e-6
#: A Ritz value above the Collatz–Wielandt upper bound by more than this, relative, is not ρ.
SUBSPACE_BOUND_RTOL = 1e-9
#: Points whose ρ a :class:`PerronRoot` keeps (a sweep or a root-finder revisits recent ones).
RHO_KEPT = 256


class RhoDeadline(Exception):
    """``ρ`` was not found by the time asked (:meth:`PerronRoot.rho` with a ``deadline``).

    Where many eigenvalues of ``L`` cluster just below ``ρ`` and ``L`` is far from normal (a
    long chain of nearly equal, mildly unstable agents), neither iteration separates the Perron
    root quickly; the caller then has what was proved on the way.

    Parameters
    ----------
    upper : float
        The best Collatz–Wielandt bound ``ρ ≤ upper`` found (``inf`` if none).
    """

    def __init__(self, upper: float) -> None:
        super().__init__(f"rho did not converge in the time given; rho <= {upper:.6g}")
        self.upper = upper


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
        #: The deadline of the computation under way, and the best upper bound it proved.
        self._deadline: float | None = None
        self._upper = math.inf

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

    def rho(
        self,
        p: float,
        q: float,
        M: np.ndarray,
        tol: float = RHO_TOL,
        solve: Callable[[np.ndarray, float], tuple[np.ndarray, bool]] | None = None,
        deadline: float | None = None,
    ) -> float:
        """``ρ(p, q)`` (``M`` the mask there): dense eigenvalues up to n = 8, else a subspace
        iteration on ``(σ I − L)⁻¹`` or Arnoldi (ARPACK).

        Up to :data:`DENSE_RHO_MAX_N`, the dense vech operator's LAPACK
        eigenvalues.  Above, on an edge ``p = 0`` or ``q = 0`` of the box, the
        closed form :meth:`edge_rho`; elsewhere, given ``solve``, :meth:`subspace`; where it does
        not converge, or without ``solve``, ARPACK on the eigenvalues of largest magnitude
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
        solve : callable, optional
            ``solve(C, level) -> (Y, converged)`` with ``Y = M ∘ (Φ Y Φ') / level + C``
            at this point (:meth:`model.stein_solve.SteinSolver.solve`).
        deadline : float, optional
            A ``time.monotonic()`` time: the iterations stop there (checked between solves
            and products) and :class:`RhoDeadline` is raised.

        Returns
        -------
        float
            ``ρ(p, q)``; ``inf`` when ``Φ`` (or ``Φ ⊗ Φ``) is not finite,
            ``nan`` when no Arnoldi run converged.

        Raises
        ------
        RhoDeadline
            ``deadline`` passed first (with the best upper bound found).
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
        elif p == 0.0 or q == 0.0:
            value = self.edge_rho(float(p), float(q))
        else:
            self._upper = math.inf
            self._deadline = deadline
            try:
                value = self.subspace(M, solve) if solve is not None else None
                if value is None:
                    value = self._arnoldi(M, tol)
            finally:
                self._deadline = None
        self._cache[key] = value
        while len(self._cache) > RHO_KEPT:
            self._cache.popitem(last=False)
        return value

    def edge_rho(self, p: float, q: float) -> float:
        """``ρ`` on an edge of the box where a player transmits at every step: ``q ρ(Φ₂₂)²`` at
        ``p = 0``, ``p ρ(Φ₁₁)²`` at ``q = 0``.

        At ``p = 0`` the mask keeps only the block ``(2, 2)``, so ``L(X) = E₂ Y E₂'``
        with ``Y = q (Φ X Φ')₂₂``, and from the second application on ``L`` acts
        through ``Y ↦ q Φ₂₂ Y Φ₂₂'``, whose spectral radius is ``q ρ(Φ₂₂)²``;
        ``ρ(L) = lim ‖Lᵏ‖^{1/k}`` is the same.  Likewise at ``q = 0``.  The
        eigenvalues of one n×n block, where the Perron vector is singular and
        both iterative routes struggle (it ties in modulus with complex pairs
        on a ring of agents).

        Parameters
        ----------
        p, q : float
            The point; one of them is 0.

        Returns
        -------
        float
            ``ρ(p, q)``.
        """
        n = self.n
        weight, block = (q, self.Phi[n:, n:]) if p == 0.0 else (p, self.Phi[:n, :n])
        if weight == 0.0:
            return 0.0
        return weight * float(np.max(np.abs(np.linalg.eigvals(block)))) ** 2

    def subspace(
        self, M: np.ndarray, solve: Callable[[np.ndarray, float], tuple[np.ndarray, bool]]
    ) -> float | None:
        """``ρ`` by a shift-and-invert subspace iteration; ``None`` where it does not converge.

        ``L`` is a positive map, so for any ``X ≻ 0`` the largest generalised
        eigenvalue ``t`` of ``(L(X), X)`` bounds ``ρ`` from above
        (Collatz–Wielandt), and for ``σ > ρ`` the inverse ``(σ I − L)⁻¹`` is a
        positive map too: inverse iteration from ``X ≻ 0`` (the previous
        point's Perron vector, else ``I``) stays positive definite and tightens
        ``t``.  :data:`SUBSPACE_OPENING` such steps, each with the shift
        ``σ = t (1 + SUBSPACE_SHIFT)``, open the subspace; then each step adds
        ``(σ I − L)⁻¹ r``, the inverted residual of the current Ritz pair
        ``(θ, x)`` (the real Ritz value of largest modulus whose Ritz vector, as a
        symmetric matrix, is semidefinite), until ``‖L(x) − θ x‖ ≤``
        :data:`SUBSPACE_RESIDUAL_RTOL` ``θ ‖x‖``; where the subspace stops
        growing or :data:`SUBSPACE_MAX_SOLVES` solves are spent, the best pair
        seen is taken if its residual is below :data:`SUBSPACE_STALL_RTOL`.  A
        Ritz value above the upper bound ``t`` is not taken; a failed solve, or
        no pair taken, gives ``None``.

        Parameters
        ----------
        M : numpy.ndarray
            The mask at the point, N×N.
        solve : callable
            ``solve(C, level) -> (Y, converged)`` with ``Y = L(Y) / level + C``.

        Returns
        -------
        float or None
            ``ρ``, or ``None``.
        """
        N = self.N
        if not M.any():
            return 0.0
        Phi, PhiT = self.Phi, self.PhiT

        def L(X: np.ndarray) -> np.ndarray:
            return M * (Phi @ X @ PhiT)

        X = self._perron.reshape(N, N) if self._perron is not None else np.eye(N)
        bound = self._upper_bound(X, L(X))
        if bound is None:
            return None
        if bound == 0.0:
            return 0.0
        Q = np.empty((N * N, SUBSPACE_MAX_SOLVES + 1))
        LQ = np.empty_like(Q)
        m = 0

        def extend(Y: np.ndarray) -> bool:
            nonlocal m
            v = Y.ravel().copy()
            norm0 = np.linalg.norm(v)
            for _ in range(2):  # Gram–Schmidt, twice
                v -= Q[:, :m] @ (Q[:, :m].T @ v)
            norm = np.linalg.norm(v)
            if not (norm > 1e-12 * norm0 and np.isfinite(norm)):
                return False
            Q[:, m] = v / norm
            LQ[:, m] = L(Q[:, m].reshape(N, N)).ravel()
            m += 1
            return True

        extend(X)
        residual = None
        best: tuple[float, float, np.ndarray] | None = None  # (relative residual, θ, warm start)

        def stalled() -> float | None:
            if best is not None and best[0] <= SUBSPACE_STALL_RTOL:
                self._perron = best[2]
                return best[1]
            return None

        level = bound  # the shift sits just above this: the bound, or a Ritz value near ρ
        for step in range(SUBSPACE_MAX_SOLVES):
            self._upper = min(self._upper, bound)
            self._check_deadline()
            sigma = level * (1.0 + SUBSPACE_SHIFT)
            opening = step < SUBSPACE_OPENING or residual is None
            if opening:
                C = X / np.linalg.norm(X)
            else:
                C = residual.reshape(N, N)
                C = 0.5 * (C + C.T)
            Y, ok = solve(C, sigma)
            if not ok or not np.isfinite(Y).all():
                return None
            Y = 0.5 * (Y + Y.T)
            if opening:
                tighter = self._upper_bound(Y, L(Y))
                if tighter is not None:
                    bound = min(bound, tighter)
                    level = min(level, bound)
                X = Y
            if not extend(Y):
                return stalled()
            H = Q[:, :m].T @ LQ[:, :m]
            vals, U = np.linalg.eig(H)
            real = np.abs(vals.imag) <= REAL_RTOL * np.abs(vals)
            if not real.any():
                residual = None  # the next step is one of inverse iteration again
                continue
            top = np.abs(vals).max()
            tied = np.flatnonzero(np.abs(vals) >= (1.0 - MODULUS_TIE_RTOL) * top)
            i = int(tied[np.argmax(vals[tied].real)])
            if not real[i]:
                i = int(np.argmax(np.where(real, vals.real, -np.inf)))
            theta, u = float(vals[i].real), U[:, i].real
            x = Q[:, :m] @ u
            residual = LQ[:, :m] @ u - theta * x
            perron = self._perron_vector(vals, Q[:, :m] @ U)
            if perron is None or theta > bound * (1.0 + SUBSPACE_BOUND_RTOL):
                continue  # not yet the Perron pair: expand on this residual
            rel = float(np.linalg.norm(residual) / (abs(theta) * np.linalg.norm(x)))
            if rel <= SUBSPACE_RESIDUAL_RTOL:
                self._perron = perron
                return theta
            if best is None or rel < best[0]:
                best = (rel, theta, perron)
            # Where the bound lags (a singular Perron vector), the shift follows the Ritz value,
            # with the residual as the margin that keeps it above ρ.
            level = min(level, theta * (1.0 + max(SUBSPACE_SHIFT_MARGIN * rel, SUBSPACE_SHIFT)))
        return stalled()

    def _check_deadline(self) -> None:
        if self._deadline is not None and time.monotonic() > self._deadline:
            raise RhoDeadline(self._upper)

    def _upper_bound(self, X: np.ndarray, LX: np.ndarray) -> float | None:
        """The Collatz–Wielandt bound ``λ_max(X^{-1/2} L(X) X^{-1/2}) ≥ ρ`` for ``X ≻ 0``; ``None`` if
        ``X`` is not positive definite."""
        try:
            C = np.linalg.cholesky(0.5 * (X + X.T))
        except np.linalg.LinAlgError:
            return None
        Ci = np.linalg.inv(C)
        B = Ci @ LX @ Ci.T
        value = float(np.linalg.eigvalsh(0.5 * (B + B.T))[-1])
        return value if math.isfinite(value) else None

    def _arnoldi(self, M: np.ndarray, tol: float) -> float:
        N = self.N
        if not M.any():
            return 0.0

        def mv(v):
            self._check_deadline()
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
