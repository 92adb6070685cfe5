"""Equilibrium methods by name.

:data:`EQUILIBRIUM_METHODS` maps each name :func:`nash.solve` accepts to the
class that implements it (a subclass of
:class:`~nash.equilibrium.base.EquilibriumMethod`, one module each), as
``"module:Class"``: the names are known without importing the solvers, so
that the command line lists them at once.  A new method is one new module
and one entry here.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import EquilibriumMethod

__all__ = ["DEFAULT_METHOD", "EQUILIBRIUM_METHODS", "METHODS", "make_method", "method_class"]

EQUILIBRIUM_METHODS: dict[str, str] = {
    "mcp": "nash.equilibrium.mcp:McpMethod",
    "mcp-newton": "nash.equilibrium.newton:NewtonMethod",
    "iterative": "nash.equilibrium.iterative:IterativeMethod",
    "exhaustive": "nash.equilibrium.exhaustive:ExhaustiveMethod",
    "pgd": "nash.equilibrium.pgd:PgdMethod",
}
#: Every method name, in the order of the documentation.
METHODS: tuple[str, ...] = tuple(EQUILIBRIUM_METHODS)
#: The method :func:`nash.solve` takes when none is named.
DEFAULT_METHOD = "mcp"


def method_class(name: Any) -> type[EquilibriumMethod]:
    """The class of the method called ``name``.

    Parameters
    ----------
    name : str
        One of :data:`METHODS`.

    Returns
    -------
    type
        A subclass of :class:`~nash.equilibrium.base.EquilibriumMethod`.

    Raises
    ------
    OptionError
        Unknown name; the message lists the valid ones.
    """
    if not isinstance(name, str) or name not in EQUILIBRIUM_METHODS:
        from model import OptionError

        raise OptionError(f"method must be one of {list(METHODS)}, got {name!r}")
    module, cls = EQUILIBRIUM_METHODS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_method(name: Any, options: Mapping[str, Any] | None = None) -> EquilibriumMethod:
    """The method called ``name`` with its ``options`` checked.

    Parameters
    ----------
    name : str
        One of :data:`METHODS`.
    options : mapping, optional
        The method's options (see each method's ``options``).

    Returns
    -------
    EquilibriumMethod

    Raises
    ------
    OptionError
        Unknown name or option, or a bad value.
    """
    return method_class(name)(options)
