"""The interface every Σ∞ backend implements.

A backend builds the symbolic 2n×2n matrix Σ∞(p, q) of one error model from
symbolic ``p`` and ``q``; :class:`model.costs.CostModel` turns it into the
cost graphs.  A backend that approximates Σ∞ reports a bound on its error
through :meth:`SigmaBackend.bound`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca

from ..discretization import ErrorModel
from ..formatting import backend_label

__all__ = ["MAX_FLOPS", "MAX_INSTRUCTIONS", "MAX_MEMORY", "SigmaBackend", "SizeEstimate"]

#: Largest estimated memory a backend may need for one game (bytes).
MAX_MEMORY = 2 * 2**30
#: Largest estimated floating-point work of one evaluation of Σ∞ and its first and
#: second derivatives (about a second at a few GFlop/s).
MAX_FLOPS = 2e10
#: Largest estimated number of instructions of a scalar (SX) cost graph: the limit bounds the
#: time to build it, which grows with its instructions and costs far more per instruction
#: than an evaluation does.  An MX graph holds matrix operations as single nodes and is
#: bounded by its memory and work alone.
MAX_INSTRUCTIONS = 3e7


@dataclass(frozen=True)
class SizeEstimate:
    """What a backend would need for a game of size n, estimated before anything is built.

    Attributes
    ----------
    memory : float
        Bytes.
    flops : float
        Floating-point operations of one evaluation of Σ∞ with its first and
        second derivatives.
    instructions : float
        Instructions of the scalar (SX) graph; 0 for an MX graph, whose build time
        does not grow with its scalar operations.
    """

    memory: float
    flops: float
    instructions: float

    def excess(self) -> str | None:
        """Which limit the estimate exceeds, as text; ``None`` if it fits.

        Returns
        -------
        str or None
            The first limit exceeded (memory, then work, then graph size) with
            the estimate and the limit, e.g. ``"about 3 GiB of memory (limit 2 GiB)"``.
        """
        if self.memory > MAX_MEMORY:
            return f"about {self.memory / 2**30:.3g} GiB of memory (limit {MAX_MEMORY / 2**30:.3g} GiB)"
        if self.flops > MAX_FLOPS:
            return f"about {self.flops:.2g} floating-point operations per evaluation (limit {MAX_FLOPS:.2g})"
        if self.instructions > MAX_INSTRUCTIONS:
            return f"a graph of about {self.instructions:.2g} instructions (limit {MAX_INSTRUCTIONS:.2g})"
        return None


class SigmaBackend(ABC):
    """How the graph of Σ∞(p, q) is built from symbolic ``p`` and ``q``.

    Subclasses set :attr:`name`, implement :meth:`build`, and are listed in
    :data:`model.sigma.SIGMA_BACKENDS`; callers select backends by name
    through :func:`model.sigma.make_sigma_backend`.
    """

    name: ClassVar[str]
    #: Symbol type of the graph the backend builds into: ``ca.SX`` (scalar expressions), or
    #: ``ca.MX`` for a backend whose graph holds matrix-valued or external nodes; the
    #: cost graphs and every solver built on them use the same type.  A backend whose best
    #: type depends on the game's size says so through :meth:`graph_symbol`.
    symbol: ClassVar[type] = ca.SX
    #: Whether the graphs built on this backend can be serialised and kept in the disk cache
    #: (:mod:`model.persistent`); a graph holding a Python ``Callback`` cannot.
    serializable: ClassVar[bool] = True
    #: Whether the backend's solves are iterative and can fail to converge next to an edge of ``D``
    #: (where the others, direct, still answer).  A best-response scan on such a backend tries its
    #: points nearest an edge of ``D`` towards it, and past one it cannot evaluate only the edge
    #: itself (``nash.best_response.sampling``): closer to the edge the solves only grow harder.
    iterative: ClassVar[bool] = False
    truncation: int | None = None

    def graph_symbol(self, n: int) -> type:
        """Symbol type of the graph for a game of size ``n`` (default: :attr:`symbol` at every size).

        :class:`model.cost_graphs.CostGraphs` builds the cost graphs, and the solvers built on them,
        in this type.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        type
            ``casadi.SX`` or ``casadi.MX``.
        """
        return self.symbol

    @abstractmethod
    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        """Return the symbolic 2n×2n matrix Σ∞(p, q).

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : casadi.SX or casadi.MX
            Symbolic probabilities, of type :meth:`graph_symbol` of the model's ``n``.

        Returns
        -------
        casadi.SX or casadi.MX
            Σ∞(p, q), of the type of ``p`` and ``q``.
        """

    @abstractmethod
    def estimate(self, n: int) -> SizeEstimate:
        """What building and evaluating this backend for a game of size ``n`` would need.

        Parameters
        ----------
        n : int
            Dimension of the plant state.

        Returns
        -------
        SizeEstimate
            Computed from ``n`` alone, before anything is built.
        """

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        """Bound on ``‖Σ∞ − built graph‖_F`` at ``(p, q)``; ``None`` if exact.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        p, q : float
            The point.
        rho : float
            ``ρ(p, q)``, already computed by the caller.

        Returns
        -------
        float or None
            The bound (``None`` for a backend exact up to rounding).
        """
        return None

    def prefetch(self, model: ErrorModel, points: list[tuple[float, float]], order: int) -> None:
        """Prepare the values the graph is about to be evaluated at, all at once (default: nothing).

        A backend whose graph calls a numeric solver (:class:`model.sigma.structured.StructuredSigma`)
        solves a batch of points together, shared among processes, before the graph's mapped
        evaluation asks for them one by one.  Nothing the graph returns changes.

        Parameters
        ----------
        model : ErrorModel
            The discretised error model.
        points : list of (float, float)
            The points ``(p, q)``.
        order : int
            Highest total order of the derivatives of Σ∞ the evaluation needs (0: Σ∞ itself).
        """

    def label(self) -> str:
        """The backend's name, with its ``t_p`` if it has one (:func:`model.formatting.backend_label`).

        Returns
        -------
        str
            ``"exact"`` or ``"truncated(t_p=400)"``, say.
        """
        return backend_label(self.name, self.truncation)
