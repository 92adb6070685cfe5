"""GMRES and its two preconditioners for the covariance equation ``(I − L)X = C``.

:class:`Preconditioners` holds the factorisations of one game's ``Φ``,
computed once and reused for every ``(p, q)``: the eigendecomposition (or
complex Schur form) of ``Φ`` behind the Stein operator's inverse, and the
eigendecompositions of ``Φ₁₁`` and ``Φ₂₂`` behind the block-by-block one.
:func:`gmres` is the Krylov iteration itself, on arrays of any shape.  The
solver that uses them, and why these preconditioners, is
:mod:`model.structured_stein`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from .sylvester import triangular_sylvester

__all__ = ["BLOCK_GROWTH_MAX", "BLOCK_WHOLE_MAX_N", "EIG_COND_MAX", "STALL_CHECK", "Preconditioners", "gmres"]

#: Largest condition number of Φ's eigenvectors for which the eigendecomposition
#: preconditioner is used (it only preconditions: GMRES's true residual decides the
#: accuracy, so an inaccurate S⁻¹ costs iterations, not digits).
EIG_COND_MAX = 1e8
#: The block preconditioner is used only where ``w_ij |λ_i λ_j| ≤ BLOCK_GROWTH_MAX`` in every
#: block.  A block operator that grows over a step approximates ``I − L`` poorly, and near
#: ``ρ → 1`` the solve then keeps fewer digits than with the Stein preconditioner; a little room
#: above 1 keeps the block one at edges of D where a block barely grows, which is where the Stein
#: preconditioner needs the most iterations.
BLOCK_GROWTH_MAX = 1.01
#: Up to this n the block preconditioner solves its three blocks as one N×N problem (fewer,
#: larger products: the cost of a call dominates at small n), above it block by block (fewer flops).
BLOCK_WHOLE_MAX_N = 12
#: The block preconditioner is not used where some ``|1 − w_ij λ_i λ_j|`` is below this: its
#: division would amplify rounding without bound.
BLOCK_PIVOT_MIN = 1e-8

#: Iterations between two checks of GMRES's true residual (each costs one more application of the
#: operator).
STALL_CHECK = 20
#: Gram–Schmidt runs a second pass when the first left less than this fraction of the vector's
#: norm (Kahan–Parlett's "twice is enough" criterion, about ``1/√2``).
REORTHOGONALIZE_BELOW = 0.7


class Preconditioners:
    """The factorisations of ``Φ`` (N×N) behind both preconditioners.

    Parameters
    ----------
    Phi : ndarray
        The error model's ``Φ``, ``N × N`` with ``N = 2n``.
    method : {"auto", "eig", "schur"}
        Factorisation behind ``S⁻¹``; ``"auto"`` takes the eigendecomposition
        when its eigenvector matrix has condition number at most
        :data:`EIG_COND_MAX`, else Schur forms: the real ones of ``Φ⁻¹`` and ``Φ``
        for LAPACK's Sylvester solver where ``Φ`` is well-conditioned, else the
        complex one of ``Φ`` with a column recursion.
    """

    def __init__(self, Phi: np.ndarray, method: str = "auto") -> None:
        self.Phi = np.asarray(Phi, dtype=float)
        self.N = N = self.Phi.shape[0]
        self.n = N // 2
        self.method = "schur"
        if method in ("auto", "eig"):
            lam, V = np.linalg.eig(self.Phi)
            cond = np.linalg.cond(V) if np.isfinite(V).all() else math.inf
            if method == "eig" or cond <= EIG_COND_MAX:
                self.method = "eig"
                self.lam, self.V = lam, V
                self.Vinv = np.linalg.inv(V)
                self.VinvH = self.Vinv.conj().T
                self.VH = V.conj().T
                with np.errstate(over="ignore", invalid="ignore"):  # inf where Φ's eigenvalues overflow
                    self._lamlam = lam[:, None] * lam.conj()[None, :]
                self._Vinv_re, self._Vinv_im = self.Vinv.real.copy(), self.Vinv.imag.copy()
                self._VH_re, self._VH_im = self.VH.real.copy(), self.VH.imag.copy()
        self._sylvester: tuple | None = None
        if self.method == "schur":
            T, Z = sla.schur(self.Phi.astype(complex), output="complex")
            self.T, self.Z, self.ZH = T, Z, Z.conj().T
            self._eye = np.eye(N, dtype=complex)
            if np.isfinite(self.Phi).all() and np.linalg.cond(self.Phi) <= EIG_COND_MAX:
                # X − c Φ X Φ' = C as the Sylvester equation Φ⁻¹ X − X (c Φ)' = Φ⁻¹ C on real
                # Schur forms Φ⁻¹ = U S U', Φ = W R W' (model.sylvester, see _stein_sylvester).
                Phinv = np.linalg.inv(self.Phi)
                S, U = sla.schur(Phinv, output="real")
                R, W = sla.schur(self.Phi, output="real")
                self._sylvester = (S, U, U.T @ Phinv, R, W)
        self._blocks: tuple | None = None
        self._last: tuple | None = None

    def stein_inverse(self, c: float, C: np.ndarray) -> np.ndarray:
        """``X`` with ``X − c Φ X Φ' = C``; needs ``c λ_i λ̄_j ≠ 1``.

        Parameters
        ----------
        c : float
            The weight of ``Φ X Φ'``.
        C : numpy.ndarray
            Right-hand side, real, of shape ``(N, N)`` or a stack ``(K, N, N)``.

        Returns
        -------
        numpy.ndarray
            ``X``, real, of the shape of ``C``.
        """
        if self.method == "eig":
            # C is real: V⁻¹C as two real products, and only the real part of the last one.
            Ch = (self._Vinv_re @ C + 1j * (self._Vinv_im @ C)) @ self.VinvH
            Xh = self.V @ (Ch / (1.0 - c * self._lamlam))
            return Xh.real @ self._VH_re - Xh.imag @ self._VH_im
        if self._sylvester is not None:
            return self._stein_sylvester(c, C)
        return self._stein_schur(c, C)

    def _stein_sylvester(self, c: float, C: np.ndarray) -> np.ndarray:
        """``S_Y − Y (c R)' = U' Φ⁻¹ C W`` in ``Y = U' X W`` (real Schur forms), by :func:`model.sylvester.triangular_sylvester`."""
        S, U, L, R, W = self._sylvester
        cR = c * R
        stacked = C.ndim == 3
        Cs = C if stacked else C[None]
        out = np.empty_like(Cs, dtype=float)
        for k in range(Cs.shape[0]):
            Y, _ = triangular_sylvester(S, cR, L @ Cs[k] @ W)
            out[k] = U @ Y @ W.T
        return out if stacked else out[0]

    def _stein_schur(self, c: float, C: np.ndarray) -> np.ndarray:
        """Column recursion on ``X̃ − c T X̃ Tᴴ = Zᴴ C Z`` with ``T`` upper triangular."""
        T, N = self.T, self.N
        stacked = C.ndim == 3
        Cs = (C if stacked else C[None]).astype(complex)
        Ct = self.ZH @ Cs @ self.Z  # (K, N, N)
        X = np.zeros_like(Ct)
        Tc = T.conj()
        trtrs = sla.lapack.ztrtrs
        for j in range(N - 1, -1, -1):
            # X[:, j] − c conj(T_jj) T X[:, j] = C̃[:, j] + c T (X[:, j+1:] conj(T[j, j+1:])ᵀ)
            rhs = Ct[:, :, j]
            if j + 1 < N:
                rhs = rhs + c * (X[:, :, j + 1 :] @ Tc[j, j + 1 :]) @ T.T
            A = self._eye - (c * Tc[j, j]) * T
            sol, _ = trtrs(A, rhs.T)
            X[:, :, j] = sol.T
        out = (self.Z @ X @ self.ZH).real
        return out if stacked else out[0]

    def _block_factors(self) -> tuple | None:
        """Eigendecompositions of ``Φ₁₁`` and ``Φ₂₂`` for :meth:`get`, laid out for its products.

        ``None`` when either eigenvector matrix has condition number above
        :data:`EIG_COND_MAX` (the Stein preconditioner serves then).
        """
        if self._blocks is not None:
            return self._blocks or None
        n = self.n
        parts = []
        for P in (self.Phi[:n, :n], self.Phi[n:, n:]):
            lam, V = np.linalg.eig(P)
            if not (np.isfinite(V).all() and np.linalg.cond(V) <= EIG_COND_MAX):
                self._blocks = self._schur_block_factors() or ()
                return self._blocks or None
            parts.append((lam.astype(complex), V.astype(complex), np.linalg.inv(V).astype(complex)))
        (l1, V1, U1), (l2, V2, U2) = parts
        # X_ij − w_ij Φ_ii X_ij Φ_jj' = C_ij is solved by X_ij = V_i [(U_i C_ij U_j') ⊘ (1 − w_ij λ_i λ_jᵀ)] V_j'.
        if n <= BLOCK_WHOLE_MAX_N:
            # All blocks at once, with V = blockdiag(V₁, V₂), U = V⁻¹: fewer, larger products.
            U, V = sla.block_diag(U1, U2), sla.block_diag(V1, V2)
            lam = np.concatenate([l1, l2])
            with np.errstate(over="ignore", invalid="ignore"):
                lamlam = lam[:, None] * lam[None, :]
            self._blocks = (
                "whole",
                lamlam,
                (
                    U.real.copy(),
                    U.imag.copy(),
                    np.ascontiguousarray(U.T),
                    V,
                    V.T.real.copy(),
                    V.T.imag.copy(),
                ),
            )
        else:
            # The three blocks (1,1), (1,2), (2,2) as one stack of n×n products.
            # The outer factors split into real and imaginary parts, where the other factor is real.
            left_in, right_in = np.stack([U1, U1, U2]), np.stack([U1.T, U2.T, U2.T])
            left_out, right_out = np.stack([V1, V1, V2]), np.stack([V1.T, V2.T, V2.T])
            with np.errstate(over="ignore", invalid="ignore"):
                lamlam = np.stack(
                    [l1[:, None] * l1[None, :], l1[:, None] * l2[None, :], l2[:, None] * l2[None, :]]
                )
            self._blocks = (
                "blockwise",
                lamlam,
                (
                    left_in.real.copy(),
                    left_in.imag.copy(),
                    right_in,
                    left_out,
                    right_out.real.copy(),
                    right_out.imag.copy(),
                ),
            )
        return self._blocks

    def _schur_block_factors(self) -> tuple | None:
        """Real Schur forms for the block equations where an eigenbasis of ``Φ₁₁`` or ``Φ₂₂`` is
        ill-conditioned (a strongly non-normal coupling, as a long chain of agents); ``None`` where a
        diagonal block of ``Φ`` is singular or ill-conditioned.

        ``X − w Φ_ii X Φ_jj' = C`` is, multiplied by ``Φ_ii⁻¹``, the Sylvester equation
        ``Φ_ii⁻¹ X − X (w Φ_jj)' = Φ_ii⁻¹ C``; with ``Φ_ii⁻¹ = U_i S_i U_i'`` and
        ``Φ_jj = W_j R_j W_j'`` (real Schur forms) it is ``S_i Y − Y (w R_j)' = U_i' Φ_ii⁻¹ C W_j``
        in ``Y = U_i' X W_j``, quasi-triangular on both sides: :func:`model.sylvester.triangular_sylvester`, O(n³), in real
        arithmetic.  Its eigenvalues are ``1/λ_i`` and ``w λ_j``, so it is solvable exactly where
        the eigenvalue route is, ``w λ_i λ_j ≠ 1``.
        """
        n = self.n
        factors, eigs = [], []
        for P in (self.Phi[:n, :n], self.Phi[n:, n:]):
            if not (np.isfinite(P).all() and np.linalg.cond(P) <= EIG_COND_MAX):
                return None
            Pinv = np.linalg.inv(P)
            S, U = sla.schur(Pinv, output="real")
            R, W = sla.schur(P, output="real")
            factors.append((S, U, U.T @ Pinv, R, W))
            eigs.append(np.linalg.eigvals(P).astype(complex))
        l1, l2 = eigs
        with np.errstate(over="ignore", invalid="ignore"):
            lamlam = np.stack(
                [l1[:, None] * l1[None, :], l1[:, None] * l2[None, :], l2[:, None] * l2[None, :]]
            )
        return ("schur", lamlam, tuple(factors))

    @property
    def block_layout(self) -> str | None:
        """How the block preconditioner applies: ``"whole"`` (one N×N transform), ``"blockwise"``,
        ``"schur"`` (real Schur forms, where an eigenbasis of ``Φ₁₁`` or ``Φ₂₂`` is ill-conditioned),
        or ``None`` where it cannot serve (a singular or ill-conditioned block of ``Φ``)."""
        blocks = self._block_factors()
        return blocks[0] if blocks else None

    def get(self, p: float, q: float, level: float = 1.0, kind: str = "auto"):
        """The map ``Y ↦ P⁻¹(Y)`` that right-preconditions GMRES at ``(p, q)``, and its name.

        ``"block"``: the mask applied block by block to the diagonal blocks of
        ``Φ`` only, ``P(X)_ij = X_ij − M_ij Φ_ii X_ij Φ_jj' / level``, three
        n×n Stein–Sylvester equations solved through the eigendecompositions
        of ``Φ₁₁`` and ``Φ₂₂`` (block by block on the input's symmetric part,
        its antisymmetric part, rounding in the Krylov vectors, passing
        unchanged; in one N×N transform on all of it).
        It keeps each block's own weight ``p``, ``pq``, ``q``, where ``S⁻¹``
        below weighs every block by ``pq``, so it is the closer approximation
        of ``I − L`` and GMRES needs fewer iterations with it, most of all near
        the edge of D.  It is used where both factorisations are well-conditioned, no
        ``1 − w_ij λ_i λ_j`` is below :data:`BLOCK_PIVOT_MIN` and no block operator grows by more
        than :data:`BLOCK_GROWTH_MAX` (the block equations need not be stable,
        even inside D), and gives way to ``S⁻¹`` within a solve that it does
        not finish in ``model.stein_solve.BLOCK_MAXITER`` iterations.
        Up to n = :data:`BLOCK_WHOLE_MAX_N` the three blocks are solved as one
        N×N problem with ``blockdiag(V₁, V₂)`` (fewer calls, which is what
        costs at small n); above it block by block (fewer flops).

        ``kind="stein"`` asks for the second always.

        ``"stein"``: ``S⁻¹`` with ``S(X) = X − (pq/level) Φ X Φ'``, always
        solvable inside D (``pq ρ(Φ)² ≤ ρ(L) < 1``), whose complement
        ``B(Φ·Φ')`` in ``I − L`` makes a regular splitting (see the module's
        notes).

        The map of the last point asked for is kept (the derivatives at a point
        use the one its Σ∞ used).

        Parameters
        ----------
        p, q : float
            The point.
        level : float
            The operator is ``L / level`` (1 for Σ∞ itself; the level test of
            an edge of D uses ``level < 1``).
        kind : {"auto", "stein"}
            ``"auto"`` takes the block preconditioner where it serves.

        Returns
        -------
        tuple of (callable, str)
            The map ``Y ↦ P⁻¹(Y)`` (on ``(N, N)`` arrays or stacks of them) and
            its name, ``"block"`` or ``"stein"``.
        """
        key = (p, q, level, kind)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        blocks = self._block_factors() if kind != "stein" else None
        made = None
        if blocks is not None:
            made = self._block_map(p, q, level, blocks)
        if made is None:
            c = p * q / level
            made = (lambda Y: self.stein_inverse(c, Y)), "stein"
        self._last = (key, made)
        return made

    def _block_map(self, p: float, q: float, level: float, blocks: tuple):
        """The block preconditioner's map at ``(p, q)`` (:meth:`get`), or ``None`` where it does not serve."""
        n = self.n
        layout, lamlam, factors = blocks
        whole = layout == "whole"
        if whole:
            w = np.empty((self.N, self.N))
            w[:n, :n], w[:n, n:], w[n:, :n], w[n:, n:] = p, p * q, p * q, q
        else:
            w = np.array([p, p * q, q])[:, None, None]
        w = w / level
        E = 1.0 - w * lamlam
        # Not where a block operator grows by much (w |λ_i λ_j| well above 1): it then
        # approximates I − L poorly, and near ρ → 1 the answer keeps fewer digits.
        growth = float((w * np.abs(lamlam)).max())
        if not (
            np.isfinite(E).all() and float(np.abs(E).min()) >= BLOCK_PIVOT_MIN and growth <= BLOCK_GROWTH_MAX
        ):
            return None
        if layout == "schur":
            return self._schur_block_map(w[:, 0, 0], factors), "block"
        if whole:
            U_re, U_im, UT, V, VT_re, VT_im = factors

            def block(Y: np.ndarray) -> np.ndarray:
                # All four blocks solved, so any Y (not only a symmetric one) gets its exact
                # inverse.  Y is (N, N) or a stack (K, N, N); U, Vᵀ split into real and imaginary
                # parts where the other factor is real.
                Xh = V @ (((U_re @ Y + 1j * (U_im @ Y)) @ UT) / E)
                return Xh.real @ VT_re - Xh.imag @ VT_im

            return block, "block"
        in_re, in_im, right_in, left_out, out_re, out_im = factors

        def blockwise(Y: np.ndarray) -> np.ndarray:
            # The (2,1) block mirrors the (1,2) one: the symmetric part goes through the blocks and
            # the antisymmetric part (rounding in the Krylov vectors) passes unchanged, so that the
            # map stays non-singular.
            S = 0.5 * (Y + np.swapaxes(Y, -1, -2))
            C = np.stack([S[..., :n, :n], S[..., :n, n:], S[..., n:, n:]], axis=-3)
            Xh = left_out @ (((in_re @ C + 1j * (in_im @ C)) @ right_in) / E)
            Xb = Xh.real @ out_re - Xh.imag @ out_im
            out = Y - S
            out[..., :n, :n] += Xb[..., 0, :, :]
            out[..., :n, n:] += Xb[..., 1, :, :]
            out[..., n:, :n] += np.swapaxes(Xb[..., 1, :, :], -1, -2)
            out[..., n:, n:] += Xb[..., 2, :, :]
            return out

        return blockwise, "block"

    def _schur_block_map(self, weights: np.ndarray, factors: tuple):
        """The block map through real Schur forms (:meth:`_schur_block_factors`), block by block."""
        n = self.n
        pairs = ((0, 0), (0, 1), (1, 1))
        # (S_i, U_i, U_i' Φ_ii⁻¹, w R_j, W_j) for the blocks (1,1), (1,2), (2,2)
        solvers = [
            (factors[i][0], factors[i][1], factors[i][2], w * factors[j][3], factors[j][4])
            for (i, j), w in zip(pairs, weights)
        ]
        slices = ((slice(0, n), slice(0, n)), (slice(0, n), slice(n, None)), (slice(n, None), slice(n, None)))

        def schur_blocks(Y: np.ndarray) -> np.ndarray:
            # As the eigenbasis route: the symmetric part through the blocks, the (2,1) block
            # mirroring the (1,2) one, the antisymmetric part unchanged.
            S = 0.5 * (Y + np.swapaxes(Y, -1, -2))
            out = Y - S
            for k in np.ndindex(Y.shape[:-2]):
                for (Si, Ui, Li, wRj, Wj), (rows, cols) in zip(solvers, slices):
                    Z, _ = triangular_sylvester(Si, wRj, Li @ S[k][rows, cols] @ Wj)
                    X = Ui @ Z @ Wj.T
                    out[k][rows, cols] += X
                    if rows != cols:
                        out[k][cols, rows] += X.T
            return out

        return schur_blocks


def gmres(
    op,
    b: np.ndarray,
    atol: float,
    maxiter: int,
    V: np.ndarray,
    check_every: int = STALL_CHECK,
    reach: float | None = None,
) -> tuple[np.ndarray, int, str]:
    """GMRES (no restart) on arrays of any shape: ``X = V y``, iterations used, and why it stopped early.

    ``V`` is the workspace for the Krylov basis, at least ``maxiter + 1`` rows
    of ``b.size``; only rows written in this call are read.  Every
    ``check_every`` iterations the residual of the current iterate is
    computed afresh, ``‖b − op(X_k)‖``, and the iteration stops early when
    it has not halved since the last check and

    * ``"stalled"``: rounding has parted it from the recurrence's estimate
      (GMRES's own residual keeps falling, the true one no longer does —
      right at the edge of D, where the solution is huge), or
    * ``"slow"``: at its rate over the last check it would not reach
      ``reach`` (default ``atol``) within ``maxiter`` iterations.

    Parameters
    ----------
    op : callable
        The (preconditioned) operator, from and to arrays of ``b``'s shape.
    b : numpy.ndarray
        Right-hand side, any shape, not zero.
    atol : float
        Stop when GMRES's residual estimate is at most this.
    maxiter : int
        Iterations at most.
    V : numpy.ndarray
        Workspace for the Krylov basis, shape at least ``(maxiter + 1, b.size)``.
    check_every : int
        Iterations between checks of the true residual (0: never).
    reach : float, optional
        The residual the ``"slow"`` test aims at (default ``atol``).

    Returns
    -------
    X : numpy.ndarray
        The iterate, of ``b``'s shape (NaN where the operator overflowed).
    iterations : int
        Iterations used.
    reason : {"", "stalled", "slow"}
        Why it stopped before ``atol`` or ``maxiter``; ``""`` otherwise.
    """
    shape = b.shape
    m = max(1, maxiter)
    cols: list[list[float]] = []  # the rotated Hessenberg columns (upper triangular R)
    cs: list[float] = []
    sn: list[float] = []
    beta = math.sqrt(float(np.vdot(b, b)))
    g = [beta]
    V[0] = b.ravel() / beta
    k = 0
    last_true = beta

    def iterate(j: int) -> np.ndarray:
        """``V y`` with ``R y = g`` on the first ``j`` columns."""
        R = np.zeros((j, j))
        for i, col in enumerate(cols[:j]):
            R[: i + 1, i] = col[: i + 1]
        y = sla.solve_triangular(R, np.asarray(g[:j]), check_finite=False)
        return (y @ V[:j]).reshape(shape)

    for k in range(m):
        w = op(V[k].reshape(shape)).ravel()
        if not np.isfinite(w).all():
            # The operator overflowed (Φ with huge entries): no answer, which the caller's residual says.
            return np.full(shape, np.nan), k + 1, ""
        w_norm = math.sqrt(float(w @ w))
        # Classical Gram–Schmidt in matrix products, repeated when the first pass cancelled
        # most of w ("twice is enough", Kahan–Parlett): as stable as modified Gram–Schmidt.
        basis = V[: k + 1]
        h = basis @ w
        w = w - h @ basis
        hn = math.sqrt(float(w @ w))
        if hn < REORTHOGONALIZE_BELOW * w_norm:
            h2 = basis @ w
            w = w - h2 @ basis
            h = h + h2
            hn = math.sqrt(float(w @ w))
        col = h.tolist()
        col.append(hn)
        for i in range(k):
            c, s = cs[i], sn[i]
            a, b_ = col[i], col[i + 1]
            col[i] = c * a + s * b_
            col[i + 1] = c * b_ - s * a
        d = math.hypot(col[k], col[k + 1])
        if d == 0.0:
            break  # a singular Hessenberg column: stop with the first k (the caller checks)
        c, s = col[k] / d, col[k + 1] / d
        cs.append(c)
        sn.append(s)
        col[k] = d
        cols.append(col)
        gk = g[k]
        g.append(-s * gk)
        g[k] = c * gk
        if abs(g[k + 1]) <= atol or hn == 0.0 or not math.isfinite(hn):
            k += 1
            break
        V[k + 1] = w / hn
        if check_every and (k + 1) % check_every == 0 and k + 1 < m:
            X = iterate(k + 1)
            r = (b - op(X)).ravel()
            true = math.sqrt(float(r @ r))
            if not true < 0.5 * last_true:
                if true > 2.0 * abs(g[k + 1]):
                    return X, k + 1, "stalled"
                rate = true / last_true
                goal = atol if reach is None else reach
                needed = (
                    math.inf
                    if not rate < 1.0
                    else check_every * math.log(min(goal, true) / true) / math.log(rate)
                )
                if needed > m - k - 1:
                    return X, k + 1, "slow"
            last_true = true
    else:
        k = m
    return iterate(k), k, ""
