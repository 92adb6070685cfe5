"""Σ∞ solved exactly by a numeric linear-solve node in an MX graph.

The vech form of the Stein equation, ``(I − diag(vech M) T) vech Σ =
vech(M ∘ W)`` (:mod:`model.stein`), is one ``N(N+1)/2``-unknown linear
system.  The graph holds it as a single LAPACK LU solve node
(``casadi.solve(A, b, "lapacklu")`` on MX): the matrix is formed and factorised
numerically at each evaluation, with partial pivoting, and the derivatives
are solves with the same matrix.  A symbolic factorisation written into an SX
graph (this backend before) grew as about n⁶ instructions and lost digits near
ρ → 1 (it does not pivot on values); the numeric LU keeps the graph's size
linear in the matrix's ``(N(N+1)/2)²`` entries and the accuracy of a dense
solve.  The cost of an evaluation is the factorisation, O(n⁶): this is the
reference backend for small games (tested against the Kronecker solve), and
:mod:`model.sigma.structured` serves the large ones.
"""

from __future__ import annotations

from typing import ClassVar

import casadi as ca
import numpy as np

from ..discretization import ErrorModel
from ..stein import mask_vech, stein_matrix, tri_indices, unvech_sx, vech
from .base import SigmaBackend, SizeEstimate

__all__ = ["ExactSigma", "SymbolicExactSigma", "unvech_index"]


def unvech_index(N: int) -> list[int]:
    """For each entry of an N×N matrix, column-major, its position in ``vech``."""
    rows, cols = tri_indices(N)
    pos = np.empty((N, N), dtype=int)
    pos[rows, cols] = np.arange(len(rows))
    pos[cols, rows] = pos[rows, cols]
    return pos.ravel(order="F").tolist()


class ExactSigma(SigmaBackend):
    """Σ∞ from the linear equation ``(I − diag(vech M) T) vech Σ = vech(M ∘ W)``, one LU node."""

    name = "exact"
    symbol: ClassVar[type] = ca.MX

    def estimate(self, n: int) -> SizeEstimate:
        # k = N(N+1)/2 unknowns: the operator T, the matrix of the solve and its LU (k² each,
        # a few copies), and one O(k³) factorisation per solve node (Σ∞ and its derivatives: ~6).
        k = n * (2 * n + 1)
        return SizeEstimate(memory=6 * 8.0 * k * k, flops=6 * (2 / 3) * float(k) ** 3, instructions=0.0)

    def build(self, model: ErrorModel, p: ca.MX, q: ca.MX) -> ca.MX:
        T = stein_matrix(model)
        k = T.shape[0]
        m = mask_vech(p, q, model.n)
        lhs = ca.DM.eye(k) - ca.repmat(m, 1, k) * ca.DM(T)
        rhs = m * ca.DM(vech(model.W))
        v = ca.solve(lhs, rhs, "lapacklu")
        N = 2 * model.n
        return ca.reshape(v[unvech_index(N)], N, N)


class SymbolicExactSigma(ExactSigma):
    """The same solve written symbolically into an SX graph, with one step of iterative refinement.

    CasADi factorises the vech system symbolically (no pivoting on values), so
    the graph grows as about n⁶ (n = 5: 1.7 M instructions), and the plain
    solve loses digits near ρ → 1 (relative 2e-6 at ρ = 0.998 on the test
    suite's near-one game).  One step of refinement, ``x1 = x0 + A⁻¹(b − A
    x0)`` through the same factorisation (merged by common-subexpression
    elimination: about 20 % more instructions), brings that to 7e-12, as
    accurate as the LU node of :class:`ExactSigma`.  For the smallest games
    (n ≤ :data:`~model.sigma.registry.AUTO_SYMBOLIC_MAX_N`) the scalar graph
    is small and the paper's examples solve 15–30 % faster on it than on the
    MX graph with its LU node, so ``sigma="auto"`` takes it there; it also gives what only a scalar graph
    can: printed expressions and self-contained C code (:mod:`nash.symbolic`).
    """

    name = "exact-symbolic"
    symbol: ClassVar[type] = ca.SX

    def estimate(self, n: int) -> SizeEstimate:
        # Measured: about 10 k³ instructions for Σ∞ (k = N(N+1)/2), three times that with
        # the derivative graphs; a certified solve's peak memory 1.36 GiB at n = 4 and
        # 4.7 GiB at n = 5 (benchmarks/bench_scale.py), i.e. about 2.8e4 k³ bytes.
        k = n * (2 * n + 1)
        instructions = 30.0 * float(k) ** 3
        return SizeEstimate(memory=2.8e4 * float(k) ** 3, flops=instructions, instructions=instructions)

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        T = stein_matrix(model)
        m = mask_vech(p, q, model.n)
        lhs = ca.SX.eye(T.shape[0]) - ca.diag(m) @ ca.DM(T)
        rhs = m * ca.DM(vech(model.W))
        x0 = ca.solve(lhs, rhs)
        return unvech_sx(x0 + ca.solve(lhs, rhs - lhs @ x0), 2 * model.n)
