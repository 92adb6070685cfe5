"""Σ∞ solved exactly by a numeric linear-solve node in an MX graph.

The vech form of the Stein equation, ``(I − diag(vech M) T) vech Σ =
vech(M ∘ W)`` (:mod:`model.stein`), is one ``N(N+1)/2``-unknown linear
system.  The graph holds it as a single LAPACK LU solve node
(``casadi.solve(A, b, "lapacklu")`` on MX): the matrix is formed and factorised
numerically at each evaluation, with partial pivoting, and the derivatives
are solves with the same matrix.  A symbolic factorisation written into an SX
graph (:class:`SymbolicExactSigma`) grows as about n⁶ instructions and loses digits
near ρ → 1 (it does not pivot on values); the numeric LU keeps the graph's size
linear in the matrix's ``(N(N+1)/2)²`` entries and the accuracy of a dense
solve.  The cost of an evaluation is the factorisation, O(n⁶): this is the
reference backend for small games (tested against the Kronecker solve), and
:mod:`model.sigma.structured` serves the large ones.
"""

from __future__ import annotations

from typing import ClassVar

import casadi as ca

from ..discretization import ErrorModel
from ..stein import mask_vech, stein_matrix, unvech_symbolic, vech
from .base import SigmaBackend, SizeEstimate

__all__ = ["ExactSigma", "SymbolicExactSigma"]

#: Solve nodes of the exact backend's cost graphs: Σ∞ and its first and second derivatives,
#: each one O(k³) factorisation, and about as many k×k matrices held at once.
LU_SOLVES = 6
#: Instructions of the symbolic backend's graphs per ``k³`` (``k = N(N+1)/2``): about a third for
#: Σ∞, the rest for the derivative graphs (calibrated to built graphs).
SYMBOLIC_INSTRUCTIONS_PER_K3 = 30.0
#: Peak memory of a certified solve on the symbolic backend, bytes per ``k³`` (calibrated to the
#: peaks that ``benchmarks/bench_scale.py`` reports).
SYMBOLIC_BYTES_PER_K3 = 2.8e4


class ExactSigma(SigmaBackend):
    """Σ∞ from the linear equation ``(I − diag(vech M) T) vech Σ = vech(M ∘ W)``, one LU node."""

    name = "exact"
    symbol: ClassVar[type] = ca.MX

    def estimate(self, n: int) -> SizeEstimate:
        """:meth:`SigmaBackend.estimate`: ``k = N(N+1)/2`` unknowns, :data:`LU_SOLVES` k×k matrices and factorisations.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        SizeEstimate
            No scalar graph (its one node is numeric).
        """
        k = n * (2 * n + 1)
        return SizeEstimate(
            memory=LU_SOLVES * 8.0 * k * k, flops=LU_SOLVES * (2 / 3) * float(k) ** 3, instructions=0.0
        )

    def build(self, model: ErrorModel, p: ca.MX, q: ca.MX) -> ca.MX:
        """:meth:`SigmaBackend.build`: one LAPACK LU solve node on the vech system.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : casadi.MX
            Symbolic probabilities.

        Returns
        -------
        casadi.MX
            Σ∞(p, q), 2n×2n.
        """
        T = stein_matrix(model)
        k = T.shape[0]
        m = mask_vech(p, q, model.n)
        lhs = ca.DM.eye(k) - ca.repmat(m, 1, k) * ca.DM(T)
        rhs = m * ca.DM(vech(model.W))
        return unvech_symbolic(ca.solve(lhs, rhs, "lapacklu"), 2 * model.n)


class SymbolicExactSigma(ExactSigma):
    """The same solve written symbolically into an SX graph, with one step of iterative refinement.

    CasADi factorises the vech system symbolically (no pivoting on values), so
    the graph grows as about n⁶, and the plain solve loses digits near
    ρ → 1, where the system is ill-conditioned.  One step of refinement,
    ``x1 = x0 + A⁻¹(b − A x0)`` through the same factorisation (merged by
    common-subexpression elimination, so the graph grows only a little),
    restores the accuracy of the LU node of :class:`ExactSigma`.  For the
    smallest games (n ≤ :data:`~model.sigma.registry.AUTO_SYMBOLIC_MAX_N`)
    the scalar graph is small and the paper's examples solve faster on it
    than on the MX graph with its LU node, so ``sigma="auto"`` takes it
    there; it also gives what only a scalar graph can: printed expressions
    and self-contained C code (:mod:`nash.symbolic`).
    """

    name = "exact-symbolic"
    symbol: ClassVar[type] = ca.SX

    def estimate(self, n: int) -> SizeEstimate:
        """:meth:`SigmaBackend.estimate`: the graph and the memory grow as ``k³``, ``k = N(N+1)/2``.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        SizeEstimate
            From :data:`SYMBOLIC_INSTRUCTIONS_PER_K3` and :data:`SYMBOLIC_BYTES_PER_K3`.
        """
        k = n * (2 * n + 1)
        instructions = SYMBOLIC_INSTRUCTIONS_PER_K3 * float(k) ** 3
        return SizeEstimate(
            memory=SYMBOLIC_BYTES_PER_K3 * float(k) ** 3, flops=instructions, instructions=instructions
        )

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        """:meth:`SigmaBackend.build`: the symbolic solve and one step of refinement.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : casadi.SX
            Symbolic probabilities.

        Returns
        -------
        casadi.SX
            Σ∞(p, q), 2n×2n.
        """
        T = stein_matrix(model)
        m = mask_vech(p, q, model.n)
        lhs = ca.SX.eye(T.shape[0]) - ca.diag(m) @ ca.DM(T)
        rhs = m * ca.DM(vech(model.W))
        x0 = ca.solve(lhs, rhs)
        return unvech_symbolic(x0 + ca.solve(lhs, rhs - lhs @ x0), 2 * model.n)
