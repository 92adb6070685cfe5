"""Equilibrium methods by name.

:data:`EQUILIBRIUM_METHODS` maps each name :func:`nash.solve` accepts to the
class that implements it (a subclass of
:class:`~nash.equilibrium.base.EquilibriumMethod`, one module each), as
``"module:Class"``: the names are known without importing the solvers, so
that the command line lists them at once.  A new method of the package is one
new module and one entry here; a method defined elsewhere is added with
:func:`register_method`.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import EquilibriumMethod

__all__ = [
    "DEFAULT_METHOD",
    "EQUILIBRIUM_METHODS",
    "METHODS",
    "make_method",
    "method_class",
    "register_method",
]

EQUILIBRIUM_METHODS: dict[str, str] = {
    "mcp": "nash.equilibrium.mcp:McpMethod",
    "mcp-newton": "nash.equilibrium.newton:NewtonMethod",
    "iterative": "nash.equilibrium.iterative:IterativeMethod",
    "exhaustive": "nash.equilibrium.exhaustive:ExhaustiveMethod",
    "pgd": "nash.equilibrium.pgd:PgdMethod",
}
#: The package's method names, in the order of the documentation (the command line offers these).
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
    module, attr = EQUILIBRIUM_METHODS[name].split(":")
    cls = getattr(importlib.import_module(module), attr)
    from .base import EquilibriumMethod

    if not (isinstance(cls, type) and issubclass(cls, EquilibriumMethod) and cls.name == name):
        from model import OptionError

        raise OptionError(
            f"method {name!r} is registered as {EQUILIBRIUM_METHODS[name]!r}, which is not an "
            f"EquilibriumMethod subclass whose name is {name!r}"
        )
    return cls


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


def register_method(name: str, target: str) -> None:
    """Offer the equilibrium method at ``target`` as ``nash.solve(game, name)``.

    Parameters
    ----------
    name : str
        The method's name; it must be new and equal the class's :attr:`~.base.EquilibriumMethod.name`.
    target : str
        ``"module:Class"``; the module is imported when the method is first used.

    Raises
    ------
    OptionError
        The name is taken or empty, or ``target`` is not of the form ``"module:Class"``.

    Examples
    --------
    >>> register_method("mcp", "nash.equilibrium.mcp:McpMethod")
    Traceback (most recent call last):
    ...
    model.errors.OptionError: method 'mcp' is already registered (as 'nash.equilibrium.mcp:McpMethod')
    """
    from model import OptionError

    if not isinstance(name, str) or not name.strip():
        raise OptionError(f"a method's name must be a non-empty string, got {name!r}")
    if name in EQUILIBRIUM_METHODS:
        raise OptionError(f"method {name!r} is already registered (as {EQUILIBRIUM_METHODS[name]!r})")
    module, sep, attr = str(target).partition(":")
    if not (sep and module and attr):
        raise OptionError(f"target must be 'module:Class', got {target!r}")
    EQUILIBRIUM_METHODS[name] = f"{module}:{attr}"
