"""Σ∞ as the paper's truncated Neumann series (Thm 3).

``Σ^(t_p) = Σ_{j=0..t_p} L^j(M ∘ W)``, unrolled into the graph term by term.
Every result carries a bound on ``‖Σ∞ − Σ^(t_p)‖_F``
(:func:`model.admissible.truncation_bound`).
"""

from __future__ import annotations

import casadi as ca

from ..admissible import truncation_bound
from ..discretization import ErrorModel
from ..names import DEFAULT_TRUNCATION, MAX_TRUNCATION
from ..stein import mask_vech, stein_matrix, unvech_symbolic, vech
from .base import SigmaBackend, SizeEstimate

__all__ = ["DEFAULT_TRUNCATION", "MAX_TRUNCATION", "SX_MAX_N", "TruncatedSigma"]

#: Largest n whose series is built as an SX graph (:meth:`TruncatedSigma.graph_symbol`).  Each
#: term multiplies the dense k×k operator into the last one, ``k = n(2n+1)``: in SX those are
#: k² scalar nodes per term, built, differentiated and eliminated one by one, in MX one
#: matrix-vector node.  For the smallest games the scalar graph evaluates faster and builds as
#: fast; from n = 3 the MX graph builds several times faster and evaluates as fast or faster.
SX_MAX_N = 2
#: SX graph: instructions of the six cost Functions (J1, J2, their gradients and Hessians) per
#: term and ``k²``: each term multiplies the dense k×k operator T into the last one, 2k²
#: instructions for Σ^(t_p) itself (calibrated to built graphs at n = 1).
INSTRUCTIONS_PER_TERM_K2 = 47.0
#: SX graph: peak memory of building the six cost Functions and one evaluation of each, bytes
#: per term and ``k²`` (calibrated to measured peaks at n ≤ 2, rounded up).
BYTES_PER_TERM_K2 = 2800.0
#: MX graph: floating-point operations of one evaluation of each of the six cost Functions, per
#: term and ``k²``.  The product with T, 2k² operations, is evaluated once per term in J1 and J2,
#: twice in each gradient (its forward and reverse sweeps) and six times in each Hessian, 36k²
#: in all, and the elementwise operations add the rest (calibrated to the operations counted in
#: built graphs at n = 3 to 16: 36 to 40).
MX_FLOPS_PER_TERM_K2 = 40.0
#: MX graph: peak memory of building the six cost Functions and one evaluation of each, bytes per
#: term (its nodes, about a hundred per term in all the Functions) ...
MX_BYTES_PER_TERM = 5e4
#: ... per term and vech entry (the values the sweeps keep, eight doubles per term and entry) ...
MX_BYTES_PER_TERM_K = 64.0
#: ... and per entry of T (a working copy of it in each Function): calibrated to measured peaks
#: at n = 3 to 16, rounded up.
MX_BYTES_PER_K2 = 48.0


class TruncatedSigma(SigmaBackend):
    """The paper's truncated Neumann series ``Σ_{j=0..t_p} L^j(M ∘ W)``.

    Parameters
    ----------
    truncation : int
        ``t_p``, the number of terms after the first (checked by
        :func:`model.sigma.resolve_truncation`).
    """

    name = "truncated"

    def __init__(self, truncation: int = DEFAULT_TRUNCATION) -> None:
        self.truncation = truncation

    def estimate(self, n: int) -> SizeEstimate:
        """:meth:`SigmaBackend.estimate` of the graph :meth:`graph_symbol` builds, ``k = n(2n+1)``.

        The SX graph's instructions, work and memory grow as ``t_p k²``; the MX graph has no
        scalar instructions to bound, its work grows as ``t_p k²`` and its memory as
        ``t_p k`` and ``k²``.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        SizeEstimate
            From :data:`INSTRUCTIONS_PER_TERM_K2` and :data:`BYTES_PER_TERM_K2` (SX), or
            :data:`MX_FLOPS_PER_TERM_K2`, :data:`MX_BYTES_PER_TERM`,
            :data:`MX_BYTES_PER_TERM_K` and :data:`MX_BYTES_PER_K2` (MX).
        """
        k = float(n * (2 * n + 1))
        t = float(self.truncation)
        if self.graph_symbol(n) is ca.SX:
            instructions = INSTRUCTIONS_PER_TERM_K2 * t * k * k
            return SizeEstimate(
                memory=BYTES_PER_TERM_K2 * t * k * k, flops=instructions, instructions=instructions
            )
        memory = t * (MX_BYTES_PER_TERM + MX_BYTES_PER_TERM_K * k) + MX_BYTES_PER_K2 * k * k
        return SizeEstimate(memory=memory, flops=MX_FLOPS_PER_TERM_K2 * t * k * k, instructions=0.0)

    def graph_symbol(self, n: int) -> type:
        """:meth:`SigmaBackend.graph_symbol`: SX up to :data:`SX_MAX_N`, MX above.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        type
            ``casadi.SX`` for ``n <= SX_MAX_N``, else ``casadi.MX``.
        """
        return ca.SX if n <= SX_MAX_N else ca.MX

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        """:meth:`SigmaBackend.build`: the series unrolled term by term.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : casadi.SX or casadi.MX
            Symbolic probabilities (:meth:`graph_symbol`).

        Returns
        -------
        casadi.SX or casadi.MX
            Σ^(t_p)(p, q), 2n×2n: in SX each term's k² products are scalar nodes, in MX
            one matrix-vector product node.
        """
        T = stein_matrix(model)
        # In SX the entries of T are numbers in each product.  In MX T is one node, held as the
        # transpose of the constant T': a DM operand would become a new constant at every term,
        # copied at every evaluation, and the reverse sweep, which multiplies by T', would
        # transpose T at every term; the transpose of this node is the constant itself.
        op = ca.MX(ca.DM(T.T)).T if isinstance(p, ca.MX) else ca.DM(T)
        m = mask_vech(p, q, model.n)
        y = m * ca.DM(vech(model.W))
        total = y
        for _ in range(self.truncation):
            y = m * (op @ y)
            total = total + y
        return unvech_symbolic(total, 2 * model.n)

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        """:meth:`SigmaBackend.bound`: the rigorous bound of :func:`model.admissible.truncation_bound`.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : float
            The point.
        rho : float
            ``ρ(p, q)``.

        Returns
        -------
        float
            The bound; ``inf`` outside the admissible set.
        """
        return truncation_bound(model, p, q, self.truncation, rho)
