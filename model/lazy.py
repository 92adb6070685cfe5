"""Lazy package namespaces: a name is imported from its submodule the first time it is used.

Every package ``__init__`` of ccgame (``model``, ``model.sigma``, ``nash`` and
its subpackages, ``ccgame``) declares, in one table, which module provides
each name it offers, and lets :func:`attach` build the module's
``__getattr__`` and ``__dir__`` from it (the pattern of Scientific Python's
SPEC 1).  ``import model`` then costs almost nothing: CasADi, NumPy, SciPy and
python-control are imported only when a name that needs them is first read,
so ``ccgame --help`` answers without them.

A package ``__init__`` has four parts::

    from typing import TYPE_CHECKING

    from model.lazy import attach

    __all__ = ["Game", "load_game"]                      # the public names

    __getattr__, __dir__ = attach(__name__, {".game": ["Game", "load_game"]})

    if TYPE_CHECKING:                                    # what type checkers and IDEs read
        from .game import Game, load_game

To add a name: put it in the table under the module that defines it, in the
``TYPE_CHECKING`` imports, and in ``__all__`` if it is public (a name may be
importable from the package without being public).  The tests check that the
three agree and that every name resolves.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["LazyPackage", "attach"]


class LazyPackage(types.ModuleType):
    """The class of a lazy package: a submodule never hides a name of the package spelt like it.

    Importing ``model.simulate`` makes Python bind the submodule as the
    attribute ``simulate`` of ``model``; the package exports the *function*
    ``simulate`` under that name, so that binding is left out and the name
    keeps resolving through the table (the submodule stays in
    ``sys.modules``, where ``import model.simulate`` finds it).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if (
            isinstance(value, types.ModuleType)
            and value.__name__ == f"{self.__name__}.{name}"
            and name in self.__dict__.get("_lazy_names", ())
        ):
            return
        super().__setattr__(name, value)


def attach(
    package_name: str, submodules: Mapping[str, Sequence[str]]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package whose names are imported on first use.

    Parameters
    ----------
    package_name : str
        The package's ``__name__``.
    submodules : mapping of str to sequence of str
        Module → the names it provides.  A module starting with ``.`` is relative
        to the package (``".game"``); any other is absolute (``"model"``).  A
        relative submodule one level down (``".sigma"``) is also an attribute of
        the package, imported on first use, unless the package provides a name
        spelt like it (``model.simulate`` is the function).

    Returns
    -------
    (__getattr__, __dir__)
        To be assigned to the package's ``__getattr__`` and ``__dir__``.

    Raises
    ------
    ImportError
        Two modules provide the same name (raised when the package is imported).

    Examples
    --------
    >>> __getattr__, __dir__ = attach("model", {".game": ["Game", "load_game"]})  # doctest: +SKIP
    """
    names: dict[str, str] = {}
    children: dict[str, str] = {}
    for module, provided in submodules.items():
        target = importlib.util.resolve_name(module, package_name) if module.startswith(".") else module
        if module.startswith(".") and "." not in module[1:]:
            children[module[1:]] = target
        for name in provided:
            if names.setdefault(name, target) != target:
                raise ImportError(f"{package_name}: {name!r} is provided by both {names[name]} and {target}")
    package = sys.modules[package_name]
    package.__dict__["_lazy_names"] = frozenset(names)
    package.__class__ = LazyPackage

    def __getattr__(name: str) -> Any:
        if name in names:
            value = getattr(importlib.import_module(names[name]), name)
        elif name in children:
            value = importlib.import_module(children[name])
        else:
            raise AttributeError(f"module {package_name!r} has no attribute {name!r}")
        package.__dict__[name] = value  # later reads are plain attribute look-ups
        return value

    def __dir__() -> list[str]:
        return sorted(set(package.__dict__) | set(names) | set(children))

    return __getattr__, __dir__
