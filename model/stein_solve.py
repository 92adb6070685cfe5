"""The covariance equation ``X = M(p, q) ∘ (Φ X Φ') + C`` solved by GMRES, without a Kronecker matrix.

:class:`SteinSolver` holds one error model's ``Φ`` and ``W``, the operator ``L(X) = M ∘ (Φ X Φ')``
and the preconditioned GMRES solve of ``(I − L/level) X = C`` at any ``(p, q)``, O(n³) per
iteration (the splitting and the preconditioners: :mod:`model.structured_stein` and
:mod:`model.krylov`).  :class:`model.structured_stein.StructuredStein` builds Σ∞, its
derivatives, ``ρ`` and the admissibility tests on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .blas import single_threaded
from .krylov import Preconditioners, gmres

__all__ = [
    "BLOCK_MAXITER",
    "GMRES_ACCEPT",
    "GMRES_MAXITER",
    "GMRES_PASSES",
    "GMRES_RTOL",
    "ROUNDING_ACCEPT",
    "SolveInfo",
    "SteinSolver",
]

#: GMRES stops when the residual of ``(I − L)Σ = C`` is below this times ``‖C‖``; the error
#: of Σ is about the residual times the condition number ~ 1/(1 − ρ) (1e-10 at ρ = 0.999).
GMRES_RTOL = 1e-13
#: Iterations the block preconditioner is given before the solve goes on with the Stein one
#: (where the blocks' coupling through Φ₁₂, Φ₂₁ dominates, near some edges of D, it stalls).
BLOCK_MAXITER = 60
#: A solve stopped early at the edge of D (``SolveInfo.at_rounding``) counts as solved up to this
#: residual: there the condition number ~ 1/(1 − ρ) leaves no digits for more iterations to gain,
#: and the answer is as accurate as a dense Kronecker solve in double precision.
ROUNDING_ACCEPT = 1e-6
#: A solve whose relative residual ends above this is reported failed (its values NaN).
GMRES_ACCEPT = 1e-10
#: Largest number of GMRES iterations per solve (Krylov vectors kept: N² = 4n² each, so the cap
#: bounds the memory too).  Solves close to the edge of D need the most.
GMRES_MAXITER = 200
#: Passes of GMRES on the true residual per solve at most (:meth:`SteinSolver.solve`).
GMRES_PASSES = 4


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


class SteinSolver:
    """Solves ``X = M(p, q) ∘ (Φ X Φ') / level + C`` for one error model, any ``(p, q)``, by GMRES.

    Parameters
    ----------
    Phi, W : ndarray
        ``Φ`` (N×N) and ``W`` (N×N symmetric), ``N = 2n``.
    method : {"auto", "eig", "schur"}
        Factorisation behind ``S⁻¹``; ``"auto"`` takes the eigendecomposition
        when its eigenvector matrix has condition number at most
        :data:`model.krylov.EIG_COND_MAX`, else the Schur form.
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
        self._basis: np.ndarray | None = None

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
