"""Numeric evaluation of CasADi Functions through their buffer interface.

Calling a ``casadi.Function`` from Python on floats converts every argument to
a ``DM`` and every result back, which costs more than evaluating the small
graphs of this package.  :class:`NumericFunction` binds numpy
arrays to the Function's inputs and outputs once (``Function.buffer``), so an
evaluation is a copy of the arguments into place and one call into the
compiled evaluation.  Solvers use it on their hot paths; the named
``casadi.Function`` objects stay the public interface.

An instance holds one set of buffers: it is not for concurrent use from
several threads (processes each have their own).  :class:`BoundFunction`
shares one instance between every holder of the same Function — the games
of a sweep that differ only in their parameter vector — and binds the
holder's parameters when the holder changes, so that a new holder costs no
new buffers.  The shared instance of a Function of the cost graphs is kept
by the graphs (:meth:`model.cost_graphs.CostGraphs.numeric`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "CSE_MAX_NODES",
    "BoundFunction",
    "NumericFunction",
    "flat_function",
    "interrupted",
    "mapped",
    "note_interrupt",
    "small_cse",
    "sx_function",
]

# Set by a Python Callback that a KeyboardInterrupt went through: CasADi turns any exception
# raised in a Callback into a RuntimeError, which callers treat as a failed evaluation, so Ctrl-C
# during a long evaluation would otherwise be taken for a numerical failure and the work go on.
_interrupt = False


def note_interrupt() -> None:
    """Record, from inside a ``casadi.Callback``, that a ``KeyboardInterrupt`` is passing through it.

    The next :class:`NumericFunction` call that fails raises ``KeyboardInterrupt`` instead of
    CasADi's ``RuntimeError`` (:func:`interrupted`).
    """
    global _interrupt
    _interrupt = True


def interrupted() -> bool:
    """Whether a Callback recorded an interrupt since the last call (the record is cleared).

    Returns
    -------
    bool
    """
    global _interrupt
    was, _interrupt = _interrupt, False
    return was


#: Largest graph (nodes of all outputs: scalar operations in SX, matrix operations in MX) on which
#: :func:`sx_function` eliminates common subexpressions.
CSE_MAX_NODES = 10_000


class NumericFunction:
    """``f(*args) -> ndarray``: a Function with one dense output, evaluated on numbers.

    Parameters
    ----------
    f : casadi.Function
        Every input dense; exactly one output (use :func:`flat_function`).
    *bound : float or array_like
        Values of the last ``len(bound)`` inputs (a parameter vector such as
        the costs' ``theta``), set once; a call then passes only the others.
    """

    def __init__(self, f: ca.Function, *bound: float | np.ndarray) -> None:
        if f.n_out() != 1:
            raise ValueError(f"NumericFunction needs one output, {f.name()} has {f.n_out()}")
        if len(bound) > f.n_in():
            raise ValueError(f"{f.name()} has {f.n_in()} inputs, {len(bound)} bound values given")
        self.function = f
        self._buf, self._eval = f.buffer()
        self._args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._res = np.zeros(f.nnz_out(0))
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        self._buf.set_res(0, memoryview(self._res))
        self.owner: object | None = None
        self.bind(*bound)

    def bind(self, *bound: float | np.ndarray) -> None:
        """Set the last ``len(bound)`` inputs to new values.

        Parameters
        ----------
        *bound : float or array_like
            The values, in the order of the inputs they fill.
        """
        first = len(self._args) - len(bound)
        for a, v in zip(self._args[first:], bound):
            a[:] = np.asarray(v, dtype=float).ravel()

    def __call__(self, *args: float | np.ndarray) -> np.ndarray:
        for a, v in zip(self._args, args):
            a[:] = v
        try:
            self._eval()
        except RuntimeError:
            if interrupted():
                raise KeyboardInterrupt from None
            raise
        return self._res.copy()


class BoundFunction:
    """``f(*args) -> ndarray`` with the last inputs bound to this holder's values, on shared buffers.

    Every ``BoundFunction`` made from one :class:`NumericFunction` evaluates
    through its buffers; the bound values are copied in only when the
    previous call came from another holder.  Not for concurrent use from
    several threads.

    Parameters
    ----------
    shared : NumericFunction
        The shared buffers, e.g. :meth:`model.cost_graphs.CostGraphs.numeric` of a Function.
    *bound : float or array_like
        This holder's values of the last inputs.
    """

    __slots__ = ("_bound", "_shared")

    def __init__(self, shared: NumericFunction, *bound: float | np.ndarray) -> None:
        self._shared = shared
        self._bound = bound

    @property
    def function(self) -> ca.Function:
        """The ``casadi.Function`` evaluated."""
        return self._shared.function

    def __call__(self, *args: float | np.ndarray) -> np.ndarray:
        nf = self._shared
        if nf.owner is not self:
            nf.bind(*self._bound)
            nf.owner = self
        return nf(*args)


def sx_function(
    name: str, inputs: list[ca.SX], outputs: list[ca.SX], input_names: list[str], output_names: list[str]
) -> ca.Function:
    """``casadi.Function`` with named inputs and outputs, after common-subexpression elimination.

    The cost graphs repeat subexpressions that CasADi's differentiation
    creates apart; ``casadi.cse`` merges them with the same arithmetic, so
    that every evaluation does less work.  The elimination costs many times
    what building the graph does, node for node, so above
    :data:`CSE_MAX_NODES` (the truncated series with hundreds of terms, the
    exact backend from n = 3) it is skipped.

    Parameters
    ----------
    name : str
        The Function's name.
    inputs, outputs : list of casadi.SX
        Its symbolic inputs and outputs.
    input_names, output_names : list of str
        Their names.

    Returns
    -------
    casadi.Function
    """
    return ca.Function(name, inputs, small_cse(list(outputs)), input_names, output_names)


def small_cse(exprs: list[ca.SX]) -> list[ca.SX]:
    """``casadi.cse(exprs)`` when the graph has at most :data:`CSE_MAX_NODES` nodes, else ``exprs``.

    Parameters
    ----------
    exprs : list of casadi.SX
        The expressions, eliminated together.

    Returns
    -------
    list of casadi.SX
        The same values, with common subexpressions shared where eliminated.
    """
    return ca.cse(exprs) if ca.n_nodes(ca.veccat(*exprs)) <= CSE_MAX_NODES else exprs


def flat_function(
    name: str, inputs: list[ca.SX], outputs: list[ca.SX], input_names: list[str]
) -> ca.Function:
    """A Function whose single output stacks ``outputs``, each densified and column-major.

    The form :class:`NumericFunction` evaluates.

    Parameters
    ----------
    name : str
        The Function's name.
    inputs : list of casadi.SX
        Its symbolic inputs.
    outputs : list of casadi.SX
        The expressions stacked into the one output ``"out"``.
    input_names : list of str
        Names of the inputs.

    Returns
    -------
    casadi.Function
    """
    flat = ca.vertcat(*[ca.vec(ca.densify(o)) for o in outputs])
    return sx_function(name, inputs, [flat], input_names, ["out"])


def mapped(f: ca.Function, K: int) -> ca.Function:
    """``f`` over ``K`` points in one call; the last input (a parameter vector) is shared, not mapped.

    Parameters
    ----------
    f : casadi.Function
        The Function; its last input is the shared parameter vector.
    K : int
        Number of points.

    Returns
    -------
    casadi.Function
        Inputs of ``f`` with ``K`` columns each, but the last; outputs with ``K`` columns.
    """
    return f.map(f"{f.name()}_map{K}", "serial", K, [f.n_in() - 1], [])
