"""Best-response methods by name.

:data:`BEST_RESPONSE_METHODS` maps each name :func:`nash.best_response` accepts
to the class implementing it (a subclass of
:class:`~nash.best_response.base.BestResponseMethod`) as ``"module:Class"``,
so that the names are known without importing the solvers.  A new method is
one new class and one entry here.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import BestResponseMethod

__all__ = ["BEST_RESPONSE_METHODS", "BR_METHODS", "DEFAULT_BR_METHOD", "make_best_response_method"]

BEST_RESPONSE_METHODS: dict[str, str] = {
    "ipopt": "nash.best_response.scan:IpoptPolish",
    "newton": "nash.best_response.scan:NewtonPolish",
    "pgd": "nash.best_response.pgd:ProjectedGradient",
}
#: Every best-response method name.
BR_METHODS: tuple[str, ...] = tuple(BEST_RESPONSE_METHODS)
#: The method :func:`nash.best_response` takes when none is named.
DEFAULT_BR_METHOD = "ipopt"


def make_best_response_method(name: Any, options: Mapping[str, Any] | None = None) -> BestResponseMethod:
    """The best-response method called ``name`` with its ``options`` checked.

    Parameters
    ----------
    name : str
        One of :data:`BR_METHODS`.
    options : mapping, optional
        The method's options by name (the others take their defaults).

    Returns
    -------
    BestResponseMethod

    Raises
    ------
    OptionError
        Unknown name (the message lists the valid ones) or option, or a bad value.
    """
    if not isinstance(name, str) or name not in BEST_RESPONSE_METHODS:
        from model import OptionError

        raise OptionError(f"method must be one of {list(BR_METHODS)}, got {name!r}")
    module, cls = BEST_RESPONSE_METHODS[name].split(":")
    return getattr(importlib.import_module(module), cls)(options)
