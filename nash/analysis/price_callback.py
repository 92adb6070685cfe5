"""IPOPT's view of a price design's inner map: values and Jacobians computed outside CasADi, as a Function.

The outer problems of both designs (:mod:`.design`, :mod:`.design_cost`) see
the equilibrium map (:class:`.price_map.EquilibriumMap`) through
:class:`PriceCallback`: its values and its implicit-function Jacobian are
numbers, so the Jacobian is supplied as a second ``casadi.Callback`` rather
than differentiated.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

__all__ = ["PriceCallback"]


class PriceCallback(ca.Callback):
    """``u -> value(u)`` (``m`` outputs of ``n`` log-prices) for IPOPT, its Jacobian from ``jacobian(u)`` (m×n).

    The outer problems of both designs see the equilibrium map through this:
    the values and the implicit-function Jacobian are numbers computed outside
    CasADi, so the Jacobian is supplied as a second Callback rather than
    differentiated.

    Parameters
    ----------
    name : str
        The Function's name.
    n, m : int
        Inputs (log-prices) and outputs.
    value : callable
        ``u -> value(u)``, ``m`` numbers.
    jacobian : callable
        ``u -> jacobian(u)``, an m×n array.
    """

    def __init__(
        self,
        name: str,
        n: int,
        m: int,
        value: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
    ) -> None:
        ca.Callback.__init__(self)
        self.n, self.m, self.value, self.jac = n, m, value, jacobian
        self.construct(name, {"enable_fd": False})

    def get_n_in(self) -> int:
        """CasADi's query: one input, the log-prices.

        Returns
        -------
        int
        """
        return 1

    def get_n_out(self) -> int:
        """CasADi's query: one output, the values.

        Returns
        -------
        int
        """
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """CasADi's query: the input is a dense n-vector.

        Parameters
        ----------
        i : int
            The input's index (0).

        Returns
        -------
        casadi.Sparsity
        """
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        """CasADi's query: the output is a dense m-vector.

        Parameters
        ----------
        i : int
            The output's index (0).

        Returns
        -------
        casadi.Sparsity
        """
        return ca.Sparsity.dense(self.m, 1)

    def eval(self, arg: list) -> list:
        """``value`` at the log-prices CasADi passes.

        Parameters
        ----------
        arg : list of casadi.DM
            ``[u]``.

        Returns
        -------
        list of casadi.DM
            ``[value(u)]``, m×1.
        """
        return [ca.DM(np.asarray(self.value(np.array(arg[0]).ravel()), dtype=float).reshape(self.m, 1))]

    def has_jacobian(self) -> bool:
        """CasADi's query: the Jacobian is supplied (:meth:`get_jacobian`).

        Returns
        -------
        bool
            True.
        """
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        """CasADi's request for the Jacobian: a Callback evaluating ``jacobian(u)``.

        Parameters
        ----------
        name : str
            The Function's name.
        inames, onames : list of str
            The names CasADi gives its inputs and outputs.
        opts : dict
            Options of the Function.

        Returns
        -------
        casadi.Function
            ``(u, value) -> jacobian(u)``, m×n.
        """
        # CasADi keeps no reference to the Jacobian Callback: this object must.
        self._jacobian_callback = _PriceJacobian(name, self, opts)
        return self._jacobian_callback


class _PriceJacobian(ca.Callback):
    def __init__(self, name: str, of: PriceCallback, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.of = of
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2  # the input and the (unused) output of the Callback

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.of.n, 1) if i == 0 else ca.Sparsity.dense(self.of.m, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.of.m, self.of.n)

    def eval(self, arg: list) -> list:
        J = np.asarray(self.of.jac(np.array(arg[0]).ravel()), dtype=float).reshape(self.of.m, self.of.n)
        return [ca.DM(J)]
