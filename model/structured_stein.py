"""The covariance equation solved without a Kronecker matrix: O(n³) per solve.

The mask splits as ``M ∘ Y = pq·Y + blockdiag(p(1−q)·Y11, q(1−p)·Y22)``
(:mod:`model.stein`), so ``Σ∞ = M ∘ (Φ Σ∞ Φ' + W)`` reads

    S(Σ) − B(Φ Σ Φ') = M ∘ W,     S(X) = X − pq·Φ X Φ',
                                   B(Y) = blockdiag(p(1−q)·Y11, q(1−p)·Y22),

a three-term generalised Stein equation whose dominant part ``S`` is an
ordinary Stein operator.  ``S`` and ``B∘(Φ·Φ')`` are both positive maps and
``S⁻¹ = Σ_k (pq)^k Φ^k · Φ'^k`` is positive where ``pq ρ(Φ)² < 1`` (which
holds in ``D``: ``L ⪰ pq Φ·Φ'`` as positive maps), so ``I − L = S − B(Φ·Φ')``
is a regular splitting: the fixed point ``Σ ← S⁻¹(M∘W + B(ΦΣΦ'))``
converges exactly when ``ρ(L) < 1``, at the rate ``ρ(S⁻¹B(Φ·Φ'))``.

The splitting is one preconditioner of GMRES on the true equation
``(I − L)Σ = C`` (right preconditioning), which converges in a few
iterations where the fixed point needs hundreds.  The one used first keeps
more of the mask: applied block by block with the diagonal blocks of ``Φ``
only, ``P(X)_ij = X_ij − M_ij Φ_ii X_ij Φ_jj'``, three n×n Stein–Sylvester
equations with each block's own weight ``p``, ``pq``, ``q`` where ``S``
weighs all by ``pq``.  Where one player rarely transmits (``p → 1``, the
edge of D) ``S`` misses most of that player's block and GMRES needs many
iterations with it, the block form far fewer (:meth:`model.krylov.Preconditioners.get`
says where each serves).  The residual GMRES drives to zero is that of the
unpreconditioned equation, so the answer's accuracy does not depend on how
accurately either is applied.

Both come from factorisations computed once per game and reused for every
``(p, q)``.  For ``S⁻¹`` the eigendecomposition ``Φ = V diag(λ) V⁻¹`` makes it
an entrywise division, ``S⁻¹(C) = V [(V⁻¹ C V⁻ᴴ) ⊘ (1 − pq λ λ̄ᵀ)] Vᴴ`` (four
matrix products, BLAS 3, vectorised over several right-hand sides).  When
``V`` is ill-conditioned (a nearly defective ``Φ``) the complex Schur form
``Φ = Z T Zᴴ`` is used instead, with a column recursion (O(N³), N steps).
The block form uses the eigendecompositions of ``Φ₁₁`` and ``Φ₂₂`` the same
way, on n×n blocks.

Derivatives follow by the implicit function theorem: differentiating the
equation, ``Σ^(i,j) = ∂^{i+j}Σ/∂p^i ∂q^j`` solves the same equation,

    (I − L) Σ^(i,j) = Σ_{(a,b) ≠ (0,0), a ≤ min(i,1), b ≤ min(j,1)}
                      C(i,a) C(j,b) M^(a,b) ∘ Y^(i−a, j−b),

with ``Y^(0,0) = ΦΣΦ' + W``, ``Y^(k,l) = Φ Σ^(k,l) Φ'`` otherwise, and
``M^(1,0) = ∂M/∂p``, ``M^(0,1) = ∂M/∂q``, ``M^(1,1) = ∂²M/∂p∂q`` (the mask is
bilinear, so no other derivative of it is non-zero).

``ρ(p, q)`` is found without forming the operator either (:mod:`model.perron`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from math import comb

import numpy as np

from .blas import single_threaded
from .discretization import ErrorModel
from .krylov import EIG_COND_MAX, Preconditioners, gmres
from .parallel import FORK_MIN_N, forked_map
from .perron import DENSE_RHO_MAX_N, RHO_TOL, SUBSPACE_SOLVE_RTOL, PerronRoot

__all__ = [
    "EIG_COND_MAX",
    "GMRES_MAXITER",
    "GMRES_RTOL",
    "RHO_TOL",
    "SolveInfo",
    "StructuredStein",
    "structured_stein",
]

#: GMRES stops when the residual of ``(I − L)Σ = C`` is below this times ``‖C‖``; the error
#: of Σ is about the residual times the condition number ~ 1/(1 − ρ) (1e-10 at ρ = 0.999).
GMRES_RTOL = 1e-13
#: Iterations the first solve of a point gets before the admissibility of the point is decided
#: otherwise (points outside D, or at its edge, need many and mean nothing).
DECIDE_MAXITER = 120
#: Iterations the block preconditioner is given before the solve goes on with the Stein one
#: (where the blocks' coupling through Φ₁₂, Φ₂₁ dominates, near some edges of D, it stalls).
BLOCK_MAXITER = 60
#: A solve stopped early at the edge of D (``SolveInfo.at_rounding``) counts as solved up to this
#: residual: there the condition number ~ 1/(1 − ρ) leaves no digits for more iterations to gain,
#: and the answer is as accurate as a dense Kronecker solve in double precision.
ROUNDING_ACCEPT = 1e-6
#: A solve whose relative residual ends above this is reported failed (its values NaN).
GMRES_ACCEPT = 1e-10
#: Residual the identity test's solves aim at.  Its verdict needs only ‖R‖₂ < 1/2 (see
#: :meth:`StructuredStein.admissible`), and ``g = 1/tr X`` of the edge search carries about this
#: relative error (the error of ``X`` lies mostly along the Perron part, as ``X`` does).
SIGN_RTOL = 1e-6
#: Residual the solves of :meth:`StructuredStein.level_test` aim at: the verdict needs only
#: ``‖R‖₂ < 1/2``, and the edge search that uses ``g = 1/tr X`` aims short of its
#: extrapolated root by more than this relative error (:data:`model.admissible.EDGE_AIM_SHORT`).
LEVEL_TEST_RTOL = 1e-3
#: Largest number of GMRES iterations per solve (Krylov vectors kept: N² = 4n² each, so the cap
#: bounds the memory too).  Solves close to the edge of D need the most.
GMRES_MAXITER = 200
#: Passes of GMRES on the true residual per solve at most (:meth:`StructuredStein.solve`).
GMRES_PASSES = 4
#: Up to this n, :meth:`StructuredStein.derivatives` decides admissibility by ρ's dense eigenvalues
#: before solving; above, by the solve for Σ∞ itself, which then costs less than the eigenvalues
#: (O(n⁶) for the dense vech operator).
RHO_FIRST_MAX_N = 4
#: Points whose Σ∞ and derivatives a :class:`StructuredStein` keeps.
DERIVATIVE_POINTS_KEPT = 8
#: Rounding of one application of ``X ↦ Φ X Φ'``, per unit of ``N ‖Φ‖₂² ‖X‖_F`` (a few ulp).
CONGRUENCE_ROUNDING = 1e-15


@dataclass(frozen=True)
class SolveInfo:
    """How one solve of ``(I − L)X = C`` ended.

    Attributes
    ----------
    success : bool
        The relative residual reached the target, or at least :data:`GMRES_ACCEPT`
        (:data:`ROUNDING_ACCEPT` when it stopped early, ``at_rounding``).
    nit : int
        GMRES iterations (each one application of ``L`` and of the preconditioner).
    residual : float
        ``‖C − (I − L)X‖_F / ‖C‖_F``.
    message : str
        How it ended: the preconditioners used, the iterations and the residual.
    at_rounding : bool
        The solve stopped early under the Stein preconditioner because its true
        residual no longer fell while GMRES's own estimate did, or fell too
        slowly to reach its target (``max(rtol, GMRES_ACCEPT)``) within the
        iterations allowed (:func:`model.krylov.gmres`): right at the edge of D,
        where ``X`` is huge and rounding is large against ``‖C‖``, more
        iterations would not give more digits.  The message says which.
    """

    success: bool
    nit: int
    residual: float
    message: str
    at_rounding: bool = False


class StructuredStein:
    """Solves ``X = M(p, q) ∘ (Φ X Φ') + C`` for one error model, any ``(p, q)``.

    Parameters
    ----------
    Phi, W : ndarray
        ``Φ`` (N×N) and ``W`` (N×N symmetric), ``N = 2n``.
    method : {"auto", "eig", "schur"}
        Factorisation behind ``S⁻¹``; ``"auto"`` takes the eigendecomposition
        when its eigenvector matrix has condition number at most
        :data:`EIG_COND_MAX`, else the Schur form.
    """

    def __init__(self, Phi: np.ndarray, W: np.ndarray, method: str = "auto") -> None:
        self.Phi = np.asarray(Phi, dtype=float)
        self.PhiT = np.ascontiguousarray(self.Phi.T)
        self.W = np.asarray(W, dtype=float)
        self.N = N = self.Phi.shape[0]
        self.n = N // 2
        self.krylov = Preconditioners(self.Phi, method)
        # Indicators of the mask's three kinds of block (np.block per call costs more than a solve step).
        n = self.n
        P11, P12, P22 = (np.zeros((N, N)) for _ in range(3))
        P11[:n, :n] = 1.0
        P12[:n, n:] = P12[n:, :n] = 1.0
        P22[n:, n:] = 1.0
        self._patterns = (P11, P12, P22)
        self.method = self.krylov.method
        self.perron = PerronRoot(self.Phi)
        self._cache: OrderedDict[tuple[float, float], dict[tuple[int, int], np.ndarray]] = OrderedDict()
        #: How the solves of each point kept in ``_cache`` ended (the worst of them).
        self._info: dict[tuple[float, float], SolveInfo] = {}
        #: Points solved ahead by :meth:`prefetch`, each moved into ``_cache`` when first asked for.
        self._prefetched: dict[tuple[float, float], tuple[dict, SolveInfo | None]] = {}
        self.last_info: SolveInfo | None = None
        self._basis: np.ndarray | None = None
        #: ‖Φ‖₂², for the rounding allowance of the test by Σ∞ (:meth:`_inside_by`).
        norm = float(np.linalg.norm(self.Phi, 2)) if np.isfinite(self.Phi).all() else math.inf
        self._phi_norm2 = norm * norm if norm < 1e150 else math.inf

    # ------------------------------------------------------------ the operators

    def mask(self, p: float, q: float) -> np.ndarray:
        """``M(p, q)``: ``p`` on the (1,1) block, ``pq`` off the diagonal, ``q`` on the (2,2) block.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        numpy.ndarray
            The mask, N×N.
        """
        P11, P12, P22 = self._patterns
        return p * P11 + (p * q) * P12 + q * P22

    def _dmask(self, a: int, b: int, p: float, q: float) -> np.ndarray:
        """``∂^{a+b} M / ∂p^a ∂q^b`` at ``(p, q)`` for ``a, b ∈ {0, 1}``, not both 0."""
        P11, P12, P22 = self._patterns
        if (a, b) == (1, 0):
            return P11 + q * P12
        if (a, b) == (0, 1):
            return p * P12 + P22
        return P12

    def congruence(self, X: np.ndarray) -> np.ndarray:
        """``Φ X Φ'``.

        Parameters
        ----------
        X : numpy.ndarray
            Of shape (N, N) or a stack (K, N, N).

        Returns
        -------
        numpy.ndarray
            ``Φ X Φ'``, of the shape of ``X``.
        """
        return self.Phi @ X @ self.PhiT

    def stein_inverse(self, c: float, C: np.ndarray) -> np.ndarray:
        """``X`` with ``X − c Φ X Φ' = C`` (:meth:`model.krylov.Preconditioners.stein_inverse`).

        Parameters
        ----------
        c : float
            The weight of ``Φ X Φ'``.
        C : numpy.ndarray
            Of shape (N, N) or a stack (K, N, N).

        Returns
        -------
        numpy.ndarray
            ``X``, of the shape of ``C``.
        """
        return self.krylov.stein_inverse(c, C)

    # ------------------------------------------------------------ the solve

    def _workspace(self, rows: int, stack: int = 1) -> np.ndarray:
        """Rows for the Krylov basis of a stack of ``stack`` right-hand sides, kept between solves
        (a fresh basis of ``maxiter`` × N² doubles would cost its page faults on every solve)."""
        width = stack * self.N * self.N
        basis = self._basis
        if basis is None or basis.shape[0] < rows or basis.shape[1] < width:
            basis = self._basis = np.empty(
                (
                    max(rows, 1, 0 if basis is None else basis.shape[0]),
                    max(width, 0 if basis is None else basis.shape[1]),
                )
            )
        return basis[:, :width] if basis.shape[1] != width else basis

    @single_threaded
    def solve(
        self,
        p: float,
        q: float,
        C: np.ndarray,
        rtol: float = GMRES_RTOL,
        maxiter: int = GMRES_MAXITER,
        level: float = 1.0,
        preconditioner: str = "auto",
    ) -> tuple[np.ndarray, SolveInfo]:
        """``X`` with ``X = M(p, q) ∘ (Φ X Φ') / level + C``: right-preconditioned GMRES
        (:meth:`model.krylov.Preconditioners.get`).

        The residual GMRES drives to zero is that of the unpreconditioned
        equation; the true residual is recomputed after each pass and the solve
        repeated on it (at most :data:`GMRES_PASSES` passes in all) while it falls, so
        an inaccurate preconditioner costs iterations, not digits.

        ``C`` may be a stack (K, N, N) of right-hand sides with the same
        ``(p, q)``: they are solved together, each scaled to unit norm, in one
        GMRES run on the stack (the derivatives of one order share theirs), and
        the residual reported is the largest relative one.

        It never loops beyond ``maxiter`` iterations.  Meaningful only where
        ``ρ(p, q) < 1`` (outside ``D`` the equation may still have a
        solution, with no meaning: the callers check ρ).

        Parameters
        ----------
        p, q : float
            The point.
        C : numpy.ndarray
            Right-hand side (N, N), or a stack (K, N, N).
        rtol : float
            Target of the relative residual.
        maxiter : int
            GMRES iterations at most, over all passes.
        level : float
            Solve with ``L / level`` (the level test of an edge of D).
        preconditioner : {"auto", "stein"}
            ``"auto"`` starts with the block preconditioner where it serves.

        Returns
        -------
        X : numpy.ndarray
            The symmetrised solution, of the shape of ``C`` (NaN where the
            right-hand side is not finite).
        info : SolveInfo
            How the solve ended.

        Raises
        ------
        ValueError
            ``preconditioner`` is neither ``"auto"`` nor ``"stein"`` (an
            internal argument, not user input).
        """
        if preconditioner not in ("auto", "stein"):
            raise ValueError(f"preconditioner must be 'auto' or 'stein', got {preconditioner!r}")
        C = np.asarray(C, dtype=float)
        stacked = C.ndim == 3
        Cs = C if stacked else C[None]
        scales = np.sqrt(np.einsum("kij,kij->k", Cs, Cs))
        if not np.isfinite(scales).all() or not scales.any():
            zero = not scales.any()
            info = SolveInfo(
                zero,
                0,
                0.0 if zero else math.nan,
                "zero right-hand side" if zero else "right-hand side not finite",
            )
            self.last_info = info
            return (np.zeros(C.shape) if zero else np.full(C.shape, np.nan)), info
        scales = np.where(scales > 0.0, scales, 1.0)[:, None, None]
        X, info = self._gmres_passes(p, q, Cs / scales, rtol, maxiter, level, preconditioner)
        X = X * scales
        self.last_info = info
        return (X if stacked else X[0]), info

    def _gmres_passes(
        self, p: float, q: float, C: np.ndarray, rtol: float, maxiter: int, level: float, preconditioner: str
    ) -> tuple[np.ndarray, SolveInfo]:
        """:meth:`solve` on a stack of right-hand sides of unit norm."""
        M = self.mask(p, q) / level
        prec, kind = self.krylov.get(p, q, level, preconditioner)
        X = np.zeros(C.shape)
        at_rounding = False
        stop = ""
        total = 0
        residual = 1.0
        r = C
        used = [kind]

        def relres(R: np.ndarray) -> float:
            return float(np.sqrt(np.einsum("kij,kij->k", R, R)).max())

        for _restart in range(GMRES_PASSES):
            # The block preconditioner gets BLOCK_MAXITER iterations; if they do not reach the
            # target, the solve goes on from there with the Stein preconditioner.
            budget = maxiter - total if kind == "stein" else min(BLOCK_MAXITER, maxiter - total)

            def op(Y: np.ndarray, prec=prec) -> np.ndarray:
                Z = prec(Y)
                return Z - M * (self.Phi @ Z @ self.PhiT)

            # The stack's norm below rtol keeps every member's below rtol.
            Y, nit, early = gmres(
                op, r, rtol, budget, self._workspace(budget + 1, C.shape[0]), reach=max(rtol, GMRES_ACCEPT)
            )
            total += nit
            X = X + prec(Y)
            r = C - (X - M * (self.Phi @ X @ self.PhiT))
            new = relres(r)
            if new <= rtol or total >= maxiter:
                residual = new
                break
            # The true residual stopped following GMRES's own, or falls too slowly to reach even
            # GMRES_ACCEPT within the cap.  Under the block preconditioner that is its own
            # inaccuracy (a growing block): the Stein one takes over.  Under the Stein one it is
            # the edge of D (rounding, or a nearly singular operator): no pass would do better,
            # and the answer counts as one at its rounding level.
            if kind == "stein" and early:
                residual, at_rounding = new, True
                stop = (
                    "its rounding level"
                    if early == "stalled"
                    else f"stopped: at its rate it would not reach {max(rtol, GMRES_ACCEPT):.0e} within "
                    f"the {maxiter} iterations allowed"
                )
                break
            if kind == "block" and (early or nit >= budget or not new < 0.5 * residual):
                c = p * q / level
                prec, kind = (lambda Z, c=c: self.stein_inverse(c, Z)), "stein"
                used.append(kind)
            elif not new < 0.5 * residual:
                # A Stein pass that converged by GMRES's own estimate while the true residual
                # did not halve: the rounding level again.
                residual, at_rounding = new, True
                stop = "its rounding level"
                break
            residual = new
        X = 0.5 * (X + np.swapaxes(X, -1, -2))
        ok = math.isfinite(residual) and (
            residual <= max(rtol, GMRES_ACCEPT) or (at_rounding and residual <= ROUNDING_ACCEPT)
        )
        if at_rounding and residual > max(rtol, GMRES_ACCEPT):
            stop += (
                f"; accepted, as at most {ROUNDING_ACCEPT:.0e}"
                if ok
                else f"; above {ROUNDING_ACCEPT:.0e}, not accepted"
            )
        info = SolveInfo(
            ok,
            total,
            residual,
            f"GMRES ({', then '.join(used)} preconditioner): {total} "
            f"iterations, relative residual {residual:.2e}" + (f" ({stop})" if at_rounding else ""),
            at_rounding,
        )
        return X, info

    @single_threaded
    def fixed_point(
        self, p: float, q: float, C: np.ndarray, rtol: float = GMRES_RTOL, maxiter: int = 100_000
    ) -> tuple[np.ndarray, int]:
        """The plain regular-splitting iteration ``X ← S⁻¹(C + B(ΦXΦ'))``, for comparison with :meth:`solve`.

        Parameters
        ----------
        p, q : float
            The point.
        C : numpy.ndarray
            Right-hand side, N×N.
        rtol : float
            Stop when a step changes ``X`` by less than this, relative.
        maxiter : int
            Iterations at most.

        Returns
        -------
        X : numpy.ndarray
            The last iterate.
        iterations : int
            Iterations used (``maxiter`` if it did not converge).
        """
        M = self.mask(p, q)
        c = p * q
        Bm = M - c
        X0 = self.stein_inverse(c, C)
        X = X0
        for k in range(1, maxiter + 1):
            Xn = X0 + self.stein_inverse(c, Bm * (self.Phi @ X @ self.PhiT))
            if np.linalg.norm(Xn - X) <= rtol * np.linalg.norm(Xn):
                return Xn, k
            X = Xn
        return X, maxiter

    @single_threaded
    def derivatives(self, p: float, q: float, order: int) -> dict[tuple[int, int], np.ndarray]:
        """``Σ^(i,j)`` for every ``i + j ≤ order``, by the implicit function theorem (module docstring).

        The last :data:`DERIVATIVE_POINTS_KEPT` points are kept, so that a
        higher order at a point reuses its lower ones.  A point outside ``D``,
        or one that cannot be shown inside, gives NaN matrices and says why in
        :attr:`last_info`.

        Parameters
        ----------
        p, q : float
            The point.
        order : int
            Highest total order ``i + j``.

        Returns
        -------
        dict
            ``(i, j) -> Σ^(i,j)`` (N×N); NaN where a solve failed or the point
            is not admissible.
        """
        key = (float(p), float(q))
        have = self._cache.get(key)
        if have is None:
            have, info = self._prefetched.pop(key, ({}, None))
            self._cache[key] = have
            if info is not None:
                self._info[key] = info
            while len(self._cache) > DERIVATIVE_POINTS_KEPT:
                self._info.pop(self._cache.popitem(last=False)[0], None)
        else:
            self._cache.move_to_end(key)
        if key in self._info:
            self.last_info = self._info[key]
        M = None
        infos = []
        if (0, 0) not in have:
            M = self.mask(p, q)
            undecided = False
            if self.n <= RHO_FIRST_MAX_N:
                inside = self.rho(p, q) < 1.0
            else:
                # Σ∞ itself usually shows the point inside (M ∘ W ≻ 0, Σ∞ ≻ 0); else the identity test.
                # Only a proof admits a point: a point whose identity solve does not decide is
                # refused (at the edge of D, where Σ∞ has no digits left anyway).
                C = M * self.W
                X, info = self.solve(p, q, C, maxiter=DECIDE_MAXITER)
                inside = self._inside_by(C, X, info)
                if not inside:
                    _, inside, decided = self._identity_solve(p, q, 1.0, GMRES_MAXITER)
                    undecided = not decided
                    if inside and not info.success and not info.at_rounding:
                        X, info = self.solve(p, q, C)
                if inside:
                    infos.append(info)
                    have[(0, 0)] = X if info.success else np.full((self.N, self.N), np.nan)
            if not inside:
                # Outside D the linear equation may still have a (finite, meaningless) solution:
                # refuse it, and say why.
                nan = np.full((self.N, self.N), np.nan)
                for total in range(order + 1):
                    for i in range(total + 1):
                        have.setdefault((total - i, i), nan)
                # ρ's value where it is cheap (dense up to n = 8, or known): above, it costs many solves.
                known = self.perron.known(p, q)
                if known is None and self.n <= DENSE_RHO_MAX_N:
                    known = self.rho(p, q)
                if undecided:
                    rho = "rho not computed" if known is None else f"rho = {known:.6g}"
                    why = (
                        f"(p, q) = ({p:g}, {q:g}) could not be shown inside the admissible set ({rho}): the "
                        "solve of (I - L) X = I did not get its residual low enough to decide, as at the edge "
                        "of D; Sigma_inf is not returned there (NaN)"
                    )
                else:
                    rho = "rho >= 1" if known is None else f"rho = {known:.6g}"
                    why = (
                        f"(p, q) = ({p:g}, {q:g}) is outside the admissible set: {rho} ((I - L)^-1(I) is not "
                        "positive definite); Sigma_inf is not defined there (NaN)"
                    )
                self.last_info = self._info[key] = SolveInfo(False, 0, math.nan, why)
                return have
        for total in range(order + 1):
            # Every derivative of one order has its right-hand side from lower orders only: one
            # solve for all of them.
            todo = [(i, total - i) for i in range(total, -1, -1) if (i, total - i) not in have]
            if not todo:
                continue
            if M is None:
                M = self.mask(p, q)
            rhs = []
            for i, j in todo:
                if (i, j) == (0, 0):
                    rhs.append(M * self.W)
                    continue
                C = np.zeros((self.N, self.N))
                for a in range(min(i, 1) + 1):
                    for b in range(min(j, 1) + 1):
                        if (a, b) == (0, 0):
                            continue
                        src = have[(i - a, j - b)]
                        Y = self.congruence(src)
                        if (i - a, j - b) == (0, 0):
                            Y = Y + self.W
                        C += comb(i, a) * comb(j, b) * self._dmask(a, b, p, q) * Y
                rhs.append(C)
            X, info = self.solve(p, q, np.stack(rhs))
            infos.append(info)
            for k, ij in enumerate(todo):
                # never an unconverged number
                have[ij] = X[k] if info.success else np.full((self.N, self.N), np.nan)
        if infos:
            if key in self._info:
                infos.append(self._info[key])
            self.last_info = self._info[key] = max(infos, key=lambda s: s.residual)
        return have

    def prefetch(self, points: list[tuple[float, float]], order: int) -> None:
        """Solve :meth:`derivatives` at every point now, the points shared among processes.

        What a mapped evaluation of the cost graphs is about to ask for, point by point: the
        solves run in forked copies of this process (:func:`model.parallel.forked_map`), and
        the results wait here until :meth:`derivatives` asks for them (each point once; what
        an earlier prefetch left unasked is dropped).  Below :data:`model.parallel.FORK_MIN_N` states, or
        with fewer than two points not yet known, it does nothing: there a fork costs more than
        it saves.  The values are those :meth:`derivatives` computes itself.

        Parameters
        ----------
        points : list of (float, float)
            The points ``(p, q)``.
        order : int
            Highest total order ``i + j`` wanted.
        """
        self._prefetched = {}
        if self.n < FORK_MIN_N:
            return
        wanted = [(i, j) for total in range(order + 1) for i in range(total + 1) for j in (total - i,)]

        def known(key: tuple[float, float]) -> bool:
            have = self._cache.get(key)
            return have is not None and all(ij in have for ij in wanted)

        todo = [key for key in dict.fromkeys((float(p), float(q)) for p, q in points) if not known(key)]
        if len(todo) < 2:
            return

        def one(key: tuple[float, float]) -> tuple[dict, SolveInfo | None]:
            have = self.derivatives(key[0], key[1], order)
            return {ij: have[ij] for ij in wanted if ij in have}, self._info.get(key)

        self._prefetched = dict(zip(todo, forked_map(one, todo)))

    # ------------------------------------------------------------ ρ

    @single_threaded
    def rho(self, p: float, q: float, tol: float = RHO_TOL, deadline: float | None = None) -> float:
        """``ρ(p, q)``, the spectral radius of ``L`` (:meth:`model.perron.PerronRoot.rho`).

        Parameters
        ----------
        p, q : float
            The point.
        tol : float
            Relative accuracy asked of ARPACK (its fallback above n = 8).
        deadline : float, optional
            A :func:`time.monotonic` time past which :class:`model.perron.RhoDeadline` is raised.

        Returns
        -------
        float
            ``ρ(p, q)``.
        """

        def solve(C: np.ndarray, level: float) -> tuple[np.ndarray, bool]:
            X, info = self.solve(p, q, C, rtol=SUBSPACE_SOLVE_RTOL, level=level)
            return X, info.success

        return self.perron.rho(p, q, self.mask(p, q), tol, solve, deadline)

    def _identity_solve(
        self, p: float, q: float, level: float, maxiter: int, rtol: float = SIGN_RTOL
    ) -> tuple[np.ndarray, bool, bool]:
        """``X = (I − L/level)⁻¹(I)``, whether it proves ``ρ < level``, and whether its residual decides at all.

        The residual decides when it is below 1/2 in the 2-norm with the
        rounding of computing it (:meth:`_proves`); then ``X ≻ 0`` (Cholesky) is
        the verdict, rigorous both ways: inside D the solution is ``⪰ I``, and
        outside no ``X ≻ 0`` with ``X − L(X) = I − R ≻ 0`` exists.
        """
        X, info = self.solve(p, q, np.eye(self.N), rtol=rtol, level=level, maxiter=maxiter)
        slack = self._slack(X, info.residual * math.sqrt(self.N))
        if not slack < 0.5:
            return X, False, False
        return X, self._proves(np.eye(self.N), X, slack), True

    @single_threaded
    def admissible(
        self, p: float, q: float, level: float = 1.0, maxiter: int = GMRES_MAXITER
    ) -> tuple[bool, float]:
        """Whether ``ρ(p, q) < 1``, decided without an eigenvalue: ``X = (I − L)⁻¹(I)`` is positive definite.

        For a positive map ``L``: if ``ρ < 1`` then ``X = Σ L^j(I) ⪰ I``; if some
        ``X ≻ 0`` has ``X − L(X) = I − R ≻ 0`` (``R`` the residual, ``‖R‖₂ < 1/2``
        with its rounding) then ``ρ < 1``: a computed ``X`` that passes
        Cholesky proves the point inside.  Returns the verdict and an estimate
        of the bound ``ρ ≤ 1 − 1/‖X‖_∞`` (``‖X‖_∞ ≥ λ_max``; it ignores ``R``;
        ``nan`` when the verdict is no).  With ``level = r`` the same test on
        ``L/r`` decides ``ρ < r``.  A solve that does not get its residual below
        that level within ``maxiter`` iterations gives no.

        Parameters
        ----------
        p, q : float
            The point.
        level : float
            Decide ``ρ < level``.
        maxiter : int
            GMRES iterations of the identity solve at most.

        Returns
        -------
        inside : bool
            Whether ``ρ(p, q) < level`` is proved.
        bound : float
            The estimate ``level (1 − 1/‖X‖_∞)``; ``nan`` when not inside.
        """
        X, inside, _ = self._identity_solve(p, q, level, maxiter)
        if not inside:
            return False, math.nan
        return True, level * (1.0 - 1.0 / float(np.abs(X).sum(axis=1).max()))

    @single_threaded
    def level_test(
        self, p: float, q: float, level: float = 1.0, maxiter: int = DECIDE_MAXITER
    ) -> tuple[bool, float]:
        """The verdict of :meth:`admissible` and ``g = 1/tr X``, a smooth function through the edge of ``D``.

        Near ``ρ = level`` the solution is ``X ≈ Π/(1 − ρ/level)`` (``Π ⪰ 0`` the
        Perron part), so ``g`` is positive inside, goes to zero linearly at
        the edge and is negative just past it: a root-finder on ``g`` locates
        the edge in a few solves where bisection of the verdict needs one per
        bit.  ``g`` is ``nan``, and the verdict no, when the solve's residual
        does not decide (edges move inwards, never out).

        Parameters
        ----------
        p, q : float
            The point.
        level : float
            Decide ``ρ < level``.
        maxiter : int
            GMRES iterations of the identity solve at most.

        Returns
        -------
        inside : bool
            Whether ``ρ(p, q) < level`` is proved.
        g : float
            ``1/tr X``; ``nan`` when the residual does not decide.
        """
        X, inside, decided = self._identity_solve(p, q, level, maxiter, LEVEL_TEST_RTOL)
        if not decided:
            return False, math.nan
        t = float(np.trace(X))
        return inside, (1.0 / t if t != 0.0 and math.isfinite(t) else math.nan)

    def _slack(self, X: np.ndarray, residual_norm: float) -> float:
        """A bound on ``‖R‖₂`` for the residual ``R = C − (X − L(X))`` of ``X``: twice its computed
        Frobenius norm plus the rounding of computing ``L(X)``."""
        return 2.0 * residual_norm + CONGRUENCE_ROUNDING * self.N * self._phi_norm2 * float(np.linalg.norm(X))

    def _proves(self, C: np.ndarray, X: np.ndarray, slack: float) -> bool:
        """``X ≻ 0`` and ``C − slack·I ≻ 0`` (Cholesky): then ``X − L(X) ≻ 0`` and ``ρ < 1``.

        For a positive map ``L`` any ``X ≻ 0`` with ``X − L(X) ≻ 0`` gives
        ``L(X) ⪯ (1 − c) X`` for some ``c > 0``, so ``ρ(L) < 1``; ``X − L(X) =
        C − R`` with ``‖R‖₂ ≤ slack``.
        """
        if not (math.isfinite(slack) and np.isfinite(X).all()):
            return False
        try:
            np.linalg.cholesky(C - slack * np.eye(self.N))
            np.linalg.cholesky(X)
        except np.linalg.LinAlgError:
            return False
        return True

    def _inside_by(self, C: np.ndarray, X: np.ndarray, info: SolveInfo) -> bool:
        """Whether a solve of ``(I − L)X = C`` with ``C ≻ 0`` already shows ``ρ(p, q) < 1`` (:meth:`_proves`).

        Where ``C = M ∘ W`` is singular or nearly so (``p`` or ``q`` at 0, a
        noise that misses some states) this says nothing and the identity test
        decides.
        """
        return info.success and self._proves(C, X, self._slack(X, info.residual * float(np.linalg.norm(C))))


def structured_stein(model: ErrorModel) -> StructuredStein:
    """The :class:`StructuredStein` of an error model, built once and kept on it.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.

    Returns
    -------
    StructuredStein
        The solver for ``model``'s ``Φ`` and ``W``.
    """
    s = model.__dict__.get("_structured_stein")
    if s is None:
        s = StructuredStein(model.Phi, model.W)
        # The error model is frozen; the factorisation is derived data and is kept on it.
        object.__setattr__(model, "_structured_stein", s)
    return s
