"""Checks of scalar arguments shared by every public function.

Each check returns the value in canonical form or raises the specific
:mod:`model.errors` exception whose message names the argument, what was
expected and what was found.  They run once per public call, never inside a
solver's loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import OptionError, ProbabilityError

__all__ = ["check_choice", "check_int", "check_positive", "check_probability"]


def check_probability(name: str, value: Any) -> float:
    """Return ``value`` as a float in ``[0, 1]`` or raise :class:`ProbabilityError`.

    Parameters
    ----------
    name : str
        The argument's name, as the message shows it.
    value : object
        The value given.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ProbabilityError
        ``value`` is a bool, not a number, not finite, or outside ``[0, 1]``.
    """
    if isinstance(value, (bool, np.bool_)):
        raise ProbabilityError(f"{name} must be a number in [0, 1], got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ProbabilityError(f"{name} must be a number in [0, 1], got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or x > 1.0:
        raise ProbabilityError(f"{name} must be a number in [0, 1], got {x}")
    return x


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float ``> 0`` or raise :class:`OptionError`.

    Parameters
    ----------
    name : str
        The argument's name, as the message shows it.
    value : object
        The value given.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    OptionError
        ``value`` is a bool, not a real number, not finite, or not positive.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise OptionError(f"{name} must be a positive number, got {value!r}")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise OptionError(f"{name} must be a positive number, got {value!r}")
    return x


def check_int(name: str, value: Any, minimum: int = 1) -> int:
    """Return ``value`` as an int ``>= minimum`` or raise :class:`OptionError`.

    Parameters
    ----------
    name : str
        The argument's name, as the message shows it.
    value : object
        The value given.
    minimum : int
        The smallest value allowed.

    Returns
    -------
    int
        ``value`` as an int.

    Raises
    ------
    OptionError
        ``value`` is a bool, not an integer, or below ``minimum``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise OptionError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_choice(name: str, value: Any, valid: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``valid`` or raise :class:`OptionError` listing them.

    Parameters
    ----------
    name : str
        The argument's name, as the message shows it.
    value : object
        The value given.
    valid : sequence of str
        The allowed values.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    OptionError
        ``value`` is not one of ``valid``.
    """
    if not isinstance(value, str) or value not in valid:
        raise OptionError(f"{name} must be one of {list(valid)}, got {value!r}")
    return value
