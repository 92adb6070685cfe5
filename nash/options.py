"""Options of a method, declared once and checked in one place.

Every method of :func:`nash.solve` and :func:`nash.best_response` declares
its own options as :class:`MethodOption` values; callers pass them as
``options={...}`` (the form of ``scipy.optimize.minimize``), and
:func:`check_options` fills in the defaults and rejects an unknown name or a
bad value with one line naming the method, the option, the expected and the
found.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from model import OptionError
from model.validation import check_int, check_positive, check_probability

from .names import MAX_GRID, MIN_GRID

__all__ = [
    "GRID_LIMIT_REASON",
    "MethodOption",
    "check_grid",
    "check_options",
    "integer_option",
    "positive_option",
    "probability_option",
]


@dataclass(frozen=True)
class MethodOption:
    """One option of a method.

    Attributes
    ----------
    name : str
        The key in ``options=``.
    default : object
        The value when the option is not given.
    check : callable
        ``check(name, value)`` returns the value to use or raises a
        :class:`~model.CcgameError` naming the option, the expected and the found.
    doc : str
        One line for the documentation.
    """

    name: str
    default: Any
    check: Callable[[str, Any], Any]
    doc: str


def positive_option(name: str, default: float, doc: str) -> MethodOption:
    """A :class:`MethodOption` holding a positive finite number.

    Parameters
    ----------
    name : str
        The option's name.
    default : float
        Its default.
    doc : str
        One line for the documentation.

    Returns
    -------
    MethodOption
    """
    return MethodOption(name, default, check_positive, doc)


def integer_option(name: str, default: int, minimum: int, doc: str) -> MethodOption:
    """A :class:`MethodOption` holding an integer ``>= minimum``.

    Parameters
    ----------
    name : str
        The option's name.
    default : int
        Its default.
    minimum : int
        The smallest value accepted.
    doc : str
        One line for the documentation.

    Returns
    -------
    MethodOption
    """
    return MethodOption(name, default, lambda n, v: check_int(n, v, minimum), doc)


def probability_option(name: str, default: float, doc: str) -> MethodOption:
    """A :class:`MethodOption` holding a number in ``[0, 1]``.

    Parameters
    ----------
    name : str
        The option's name.
    default : float
        Its default.
    doc : str
        One line for the documentation.

    Returns
    -------
    MethodOption
    """
    return MethodOption(name, default, check_probability, doc)


def check_options(
    method: str, declared: Sequence[MethodOption], given: Mapping[str, Any] | None
) -> dict[str, Any]:
    """Every declared option, from ``given`` or its default, checked.

    Parameters
    ----------
    method : str
        The method's name, for messages.
    declared : sequence of MethodOption
        The method's options.
    given : mapping or None
        The caller's ``options=`` (``None``: all defaults).

    Returns
    -------
    dict
        Name to value, one entry per declared option, in their order.

    Raises
    ------
    OptionError
        ``given`` is not a mapping or names an option the method does not have
        (the message lists the ones it has).
    CcgameError
        A value the option's check refuses.
    """
    if given is None:
        given = {}
    if not isinstance(given, Mapping):
        raise OptionError(f"options must be a dict of option names to values, got {given!r}")
    known = {o.name: o for o in declared}
    unknown = sorted(str(k) for k in given if k not in known)
    if unknown:
        have = ", ".join(known) if known else "none"
        raise OptionError(
            f"method {method!r} has no option {', '.join(map(repr, unknown))}; its options: {have}"
        )
    return {name: (o.check(name, given[name]) if name in given else o.default) for name, o in known.items()}


#: Why a grid is capped at :data:`~nash.names.MAX_GRID`, said when a finer one is refused.
GRID_LIMIT_REASON = (
    "the fixed limit of a cost grid: at the limit its 251,001 points already take seconds to "
    "evaluate, and every answer is checked against all of them"
)


def check_grid(
    name: str,
    value: object,
    maximum: int = MAX_GRID,
    minimum: int = MIN_GRID,
    reason: str = GRID_LIMIT_REASON,
) -> int:
    """``value`` as a number of grid points per axis in ``[minimum, maximum]``, else :class:`OptionError`.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The number of points as given.
    maximum, minimum : int
        The range accepted.
    reason : str
        Why ``maximum`` is the limit (a fixed cap of the computation that uses the grid).

    Returns
    -------
    int

    Raises
    ------
    OptionError
        Not an integer, or outside ``[minimum, maximum]``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise OptionError(
            f"{name} must be an integer number of grid points per axis in [{minimum}, {maximum}], "
            f"got {value!r}"
        )
    k = int(value)
    if k < minimum:
        raise OptionError(f"{name} must be at least {minimum} points per axis, got {k}")
    if k > maximum:
        raise OptionError(f"{name} must be at most {maximum} points per axis ({reason}), got {k}")
    return k
