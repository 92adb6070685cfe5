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
from math import comb

import numpy as np

from .blas import single_threaded
from .discretization import ErrorModel
from .krylov import EIG_COND_MAX
from .parallel import FORK_MIN_N, forked_map
from .perron import DENSE_RHO_MAX_N, RHO_TOL, SUBSPACE_SOLVE_RTOL, PerronRoot
from .stein_solve import GMRES_MAXITER, GMRES_RTOL, SolveInfo, SteinSolver

__all__ = [
    "EIG_COND_MAX",
    "GMRES_MAXITER",
    "GMRES_RTOL",
    "RHO_TOL",
    "SolveInfo",
    "StructuredStein",
    "structured_stein",
]

#: Iterations the first solve of a point gets before the admissibility of the point is decided
#: otherwise (points outside D, or at its edge, need many and mean nothing).
DECIDE_MAXITER = 120
#: Residual the identity test's solves aim at.  Its verdict needs only ‖R‖₂ < 1/2 (see
#: :meth:`StructuredStein.admissible`), and ``g = 1/tr X`` of the edge search carries about this
#: relative error (the error of ``X`` lies mostly along the Perron part, as ``X`` does).
SIGN_RTOL = 1e-6
#: Residual the solves of :meth:`StructuredStein.level_test` aim at: the verdict needs only
#: ``‖R‖₂ < 1/2``, and the edge search that uses ``g = 1/tr X`` aims short of its
#: extrapolated root by more than this relative error (:data:`model.admissible_edges.EDGE_AIM_SHORT`).
LEVEL_TEST_RTOL = 1e-3
#: Up to this n, :meth:`StructuredStein.derivatives` decides admissibility by ρ's dense eigenvalues
#: before solving; above, by the solve for Σ∞ itself, which then costs less than the eigenvalues
#: (O(n⁶) for the dense vech operator).
RHO_FIRST_MAX_N = 4
#: Points whose Σ∞ and derivatives a :class:`StructuredStein` keeps.
DERIVATIVE_POINTS_KEPT = 8
#: Rounding of one application of ``X ↦ Φ X Φ'``, per unit of ``N ‖Φ‖₂² ‖X‖_F`` (a few ulp).
CONGRUENCE_ROUNDING = 1e-15


class StructuredStein(SteinSolver):
    """Σ∞ and its derivatives, ``ρ`` and the admissibility tests of one error model, on :class:`SteinSolver`.

    Parameters
    ----------
    Phi, W : ndarray
        ``Φ`` (N×N) and ``W`` (N×N symmetric), ``N = 2n``.
    method : {"auto", "eig", "schur"}
        Factorisation behind ``S⁻¹`` (:class:`~model.stein_solve.SteinSolver`).
    """

    def __init__(self, Phi: np.ndarray, W: np.ndarray, method: str = "auto") -> None:
        super().__init__(Phi, W, method)
        self.perron = PerronRoot(self.Phi)
        self._cache: OrderedDict[tuple[float, float], dict[tuple[int, int], np.ndarray]] = OrderedDict()
        #: How the solves of each point kept in ``_cache`` ended (the worst of them).
        self._info: dict[tuple[float, float], SolveInfo] = {}
        #: Points solved ahead by :meth:`prefetch`, each moved into ``_cache`` when first asked for.
        self._prefetched: dict[tuple[float, float], tuple[dict, SolveInfo | None]] = {}
        self.last_info: SolveInfo | None = None
        #: ‖Φ‖₂², for the rounding allowance of the test by Σ∞ (:meth:`_inside_by`).
        norm = float(np.linalg.norm(self.Phi, 2)) if np.isfinite(self.Phi).all() else math.inf
        self._phi_norm2 = norm * norm if norm < 1e150 else math.inf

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
            A ``time.monotonic()`` time past which :class:`model.perron.RhoDeadline` is raised.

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
