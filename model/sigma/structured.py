"""Σ∞ from the structured solver: a numeric node in an MX graph, derivatives by implicit differentiation.

The graph does not contain the solve: Σ∞(p, q) is a ``casadi.Callback``
whose evaluation calls :class:`model.structured_stein.StructuredStein`
(GMRES preconditioned by the Stein part of the mask splitting, one
factorisation of ``Φ`` per game, O(n³) per solve).  Its Jacobian is the
Callback of the next order, ``(p, q) -> (Σ_p, Σ_q)``, whose own Jacobian is
the second derivatives, and so on: each order solves the same equation with
other right-hand sides (implicit function theorem, see
:mod:`model.structured_stein`), and the solver keeps every derivative it
computed at the last few points, so a cost, its gradient and its Hessian at
one point share their solves.  ``nlpsol``, ``rootfinder`` and ``jacobian``
use the node unchanged.

The graph is an MX graph (``symbol = ca.MX``): a Callback cannot be inlined
into SX.
"""

from __future__ import annotations

from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..discretization import ErrorModel
from ..numeric import note_interrupt
from ..structured_stein import GMRES_MAXITER, StructuredStein, structured_stein
from .base import SigmaBackend, SizeEstimate

__all__ = ["SigmaDerivatives", "StructuredSigma", "sigma_function"]

#: The size guard's memory estimate for the structured backend: N×N matrices kept besides
#: the Krylov basis (eigenbases, the derivative cache).
ESTIMATE_MATRICES = 60


class SigmaDerivatives(ca.Callback):
    """``(p, q) -> (Σ^(k,0), Σ^(k−1,1), ..., Σ^(0,k))``: every derivative of order ``k``.

    Parameters
    ----------
    family : _Family
        Owns the solver and every Callback of the family (CasADi holds raw
        pointers to them; a Callback collected by Python would leave a
        dangling one).
    order : int
        The order ``k`` of the derivatives returned (0: Σ∞ itself).
    """

    def __init__(self, family: _Family, order: int) -> None:
        ca.Callback.__init__(self)
        self.family = family
        self.order = order
        self.N = family.solver.N
        self.construct(f"{family.name}_d{order}", {"enable_fd": False})

    def get_n_in(self) -> int:
        """CasADi's query: the number of inputs.

        Returns
        -------
        int
            2: ``p`` and ``q``.
        """
        return 2

    def get_n_out(self) -> int:
        """CasADi's query: the number of outputs.

        Returns
        -------
        int
            ``order + 1``, one derivative ``Σ^(k−i, i)`` each.
        """
        return self.order + 1

    def get_name_in(self, i: int) -> str:
        """CasADi's query: the name of input ``i``.

        Parameters
        ----------
        i : int
            The input's index.

        Returns
        -------
        str
            ``"p"`` or ``"q"``.
        """
        return ("p", "q")[i]

    def get_name_out(self, i: int) -> str:
        """CasADi's query: the name of output ``i``.

        Parameters
        ----------
        i : int
            The output's index.

        Returns
        -------
        str
            ``"Sigma"`` at order 0, else ``"Sigma_p{k−i}_q{i}"``.
        """
        k = self.order
        return "Sigma" if k == 0 else f"Sigma_p{k - i}_q{i}"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """CasADi's query: the sparsity of input ``i``.

        Parameters
        ----------
        i : int
            The input's index.

        Returns
        -------
        casadi.Sparsity
            Dense 1×1 (a scalar).
        """
        return ca.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        """CasADi's query: the sparsity of output ``i``.

        Parameters
        ----------
        i : int
            The output's index.

        Returns
        -------
        casadi.Sparsity
            Dense N×N.
        """
        return ca.Sparsity.dense(self.N, self.N)

    def eval(self, args: list[ca.DM]) -> list[ca.DM]:
        """The derivatives at ``(p, q)`` as DMs, for a direct ``cb.eval([p, q])``.

        Every call through CasADi goes to :meth:`eval_buffer` instead.

        Parameters
        ----------
        args : list of casadi.DM
            ``[p, q]``.

        Returns
        -------
        list of casadi.DM
            ``Σ^(k, 0), ..., Σ^(0, k)`` (NaN where the point is not admissible).
        """
        p, q = float(args[0]), float(args[1])
        k = self.order
        d = self.family.solver.derivatives(p, q, k)
        return [ca.DM(d[(k - i, i)]) for i in range(k + 1)]

    def has_eval_buffer(self) -> bool:
        """CasADi's query: whether :meth:`eval_buffer` is implemented.

        Returns
        -------
        bool
            True.
        """
        return True

    def eval_buffer(self, arg: list[memoryview], res: list[memoryview | None]) -> int:
        """Evaluate into CasADi's buffers (column-major; ``None`` for an output no one reads).

        Buffers, not DMs: a DM built from an array costs more than a small solve step.

        Parameters
        ----------
        arg : list of memoryview
            ``p`` and ``q``.
        res : list of memoryview or None
            The outputs' buffers.

        Returns
        -------
        int
            0 (success: failures are NaN values, which the callers check).
        """
        p = float(np.frombuffer(arg[0], dtype=float)[0])
        q = float(np.frombuffer(arg[1], dtype=float)[0])
        k = self.order
        try:
            d = self.family.solver.derivatives(p, q, k)
        except KeyboardInterrupt:
            note_interrupt()  # CasADi makes it a RuntimeError; the caller raises it again
            raise
        for i, out in enumerate(res):
            if out is not None:
                np.frombuffer(out, dtype=float).reshape(self.N, self.N).T[:] = d[(k - i, i)]
        return 0

    def has_jacobian(self) -> bool:
        """CasADi's query: whether :meth:`get_jacobian` is implemented.

        Returns
        -------
        bool
            True.
        """
        return True

    def get_jacobian(
        self, name: str, inames: list[str], onames: list[str], opts: dict[str, Any]
    ) -> ca.Function:
        """CasADi's request for the Jacobian: the Callback of the next order, outputs rearranged.

        Parameters
        ----------
        name : str
            The Function's name.
        inames, onames : list of str
            The names CasADi gives its inputs (``p``, ``q``, the nominal
            outputs) and outputs.
        opts : dict
            Options of the Function.

        Returns
        -------
        casadi.Function
            ``(p, q, outputs...) -> (∂out_i/∂p, ∂out_i/∂q for each i)``.
        """
        k = self.order
        nxt = self.family.callback(k + 1)
        p, q = ca.MX.sym("p"), ca.MX.sym("q")
        nominal = [ca.MX.sym(f"out{i}", self.N, self.N) for i in range(k + 1)]
        D = nxt(p, q)
        D = D if isinstance(D, (list, tuple)) else [D]
        # d Σ^(k−i, i)/dp = Σ^(k−i+1, i) = D[i],  d/dq = Σ^(k−i, i+1) = D[i+1]; outputs in
        # CasADi's order: for each output, for each input.
        outs = []
        for i in range(k + 1):
            outs += [ca.vec(D[i]), ca.vec(D[i + 1])]
        return ca.Function(name, [p, q, *nominal], outs, inames, onames, opts)


class _Family:
    """The solver of one error model and the derivative Callbacks built on it, kept alive together."""

    def __init__(self, solver: StructuredStein, name: str) -> None:
        self.solver = solver
        self.name = name
        self._callbacks: dict[int, SigmaDerivatives] = {}

    def callback(self, order: int) -> SigmaDerivatives:
        cb = self._callbacks.get(order)
        if cb is None:
            cb = self._callbacks[order] = SigmaDerivatives(self, order)
        return cb


def sigma_function(model: ErrorModel) -> SigmaDerivatives:
    """The Callback ``(p, q) -> Σ∞`` of an error model (built once, kept on the model with its family).

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.

    Returns
    -------
    SigmaDerivatives
        The order-0 Callback; its Jacobian is the order-1 one, and so on.
    """
    fam = model.__dict__.get("_structured_family")
    if fam is None:
        fam = _Family(structured_stein(model), "Sigma_structured")
        # The error model is frozen; the Callbacks are derived data and must outlive every graph using them.
        object.__setattr__(model, "_structured_family", fam)
    return fam.callback(0)


class StructuredSigma(SigmaBackend):
    """Σ∞ by the structured O(n³) solver, as a numeric Callback node with implicit derivatives."""

    name = "structured"
    symbol: ClassVar[type] = ca.MX
    serializable: ClassVar[bool] = False  # its graph holds Python Callbacks
    iterative: ClassVar[bool] = True  # GMRES, which stalls next to an edge of D

    def estimate(self, n: int) -> SizeEstimate:
        """:meth:`SigmaBackend.estimate`: the Krylov basis and a few N×N matrices; O(N³) per iteration.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        SizeEstimate
            Memory of the Krylov basis (``GMRES_MAXITER + 1`` vectors of the
            widest stack, the three second derivatives: ``3 N²`` each) and
            :data:`ESTIMATE_MATRICES` more.  No work: this backend's time is
            not estimated but predicted from measured solves, by the command
            line before it starts (:mod:`model.budget`); from Python a game
            that fits in memory is served however long it takes.
        """
        N = 2.0 * n
        return SizeEstimate(
            memory=8.0 * N * N * (3 * (GMRES_MAXITER + 1) + ESTIMATE_MATRICES),
            flops=0.0,
            instructions=0.0,
        )

    def prefetch(self, model: ErrorModel, points: list[tuple[float, float]], order: int) -> None:
        """:meth:`SigmaBackend.prefetch`: :meth:`model.structured_stein.StructuredStein.prefetch`.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        points : list of (float, float)
            The points ``(p, q)``.
        order : int
            Highest total order of the derivatives needed.
        """
        structured_stein(model).prefetch(points, order)

    def build(self, model: ErrorModel, p: ca.MX, q: ca.MX) -> ca.MX:
        """:meth:`SigmaBackend.build`: the Callback node of :func:`sigma_function`.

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
        return sigma_function(model)(p, q)
