"""Validation of a game's fields: real matrices and scalars, shapes, symmetry, definiteness, prices.

Each check raises :class:`~model.errors.GameError` naming the field, what was expected and
what was found; :class:`model.Game` runs them on construction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .blas import single_threaded
from .errors import GameError
from .names import OWN_PRICES, PRICES

__all__ = [
    "SYM_RTOL",
    "as_matrix",
    "as_real",
    "check_prices",
    "check_shape",
    "check_symmetric",
    "describe",
    "min_eig",
]

# Relative tolerance for symmetry and definiteness checks of the weights.
SYM_RTOL = 1e-10
# From this order on, the definiteness checks run on one BLAS thread (model.blas): on a
# machine whose cores are busy, a threaded eigvalsh of a few hundred rows can take seconds.
_ONE_THREAD_MIN_ORDER = 128


def describe(value: Any) -> str:
    """A value as ``"<type> <repr>"`` for messages, the repr cut at 60 characters.

    Parameters
    ----------
    value : object
        Anything.

    Returns
    -------
    str
    """
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def as_matrix(name: str, value: Any) -> np.ndarray:
    """Convert a scalar, nested list or array to a finite, read-only 2-D float array.

    Parameters
    ----------
    name : str
        The field, for messages.
    value : object
        A scalar, nested list or array of real numbers.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    GameError
        Not real numbers, not two-dimensional, empty, or not finite.
    """
    if isinstance(value, (bool, np.bool_)):
        raise GameError(f"{name} must be a real matrix or scalar, got {describe(value)}")
    if isinstance(value, str):
        raise GameError(f"{name} must be a real matrix or scalar, got {describe(value)}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise GameError(
            f"{name} must be a real matrix (nested list of numbers) or scalar, got {describe(value)}"
        ) from None
    if _contains_bool_or_str(value):
        raise GameError(f"{name} must contain only real numbers, got {describe(value)}")
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim != 2:
        raise GameError(
            f"{name} must be a 2-D matrix (list of rows) or a scalar, "
            f"got an array with {arr.ndim} dimension(s) and shape {arr.shape}"
        )
    if arr.size == 0:
        raise GameError(f"{name} must be a non-empty matrix, got shape {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = bad[0]
        raise GameError(f"{name} must have finite entries, found {arr[i, j]} at [{i}, {j}]")
    arr.setflags(write=False)
    return arr


_NOT_NUMBERS = (bool, np.bool_, str)


def _contains_bool_or_str(value: Any) -> bool:
    """Whether a bool or a str is anywhere in ``value`` (nested lists and tuples looked into).

    One pass over the types of each list's items (``set(map(type, ...))``) instead of a
    call per item: a matrix read from a large file has millions of entries.
    """
    if isinstance(value, _NOT_NUMBERS):
        return True
    stack = [value] if isinstance(value, (list, tuple)) else []
    while stack:
        items = stack.pop()
        kinds = set(map(type, items))
        if any(issubclass(kind, _NOT_NUMBERS) for kind in kinds):
            return True
        if any(issubclass(kind, (list, tuple)) for kind in kinds):
            stack += [v for v in items if isinstance(v, (list, tuple))]
    return False


def as_real(name: str, value: Any) -> float:
    """A finite real number as a float.

    Parameters
    ----------
    name : str
        The field, for messages.
    value : object
        A real number (or a one-element real array).

    Returns
    -------
    float

    Raises
    ------
    GameError
        Not a real number, or not finite.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        if isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "if":
            value = value.item()
        else:
            raise GameError(f"{name} must be a real number, got {describe(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise GameError(f"{name} must be finite, got {x}")
    return x


def check_prices(values: Mapping[str, Any]) -> dict[str, float]:
    """The four communication prices as floats, checked as every game checks them.

    Parameters
    ----------
    values : mapping
        ``lambda11``, ``lambda12``, ``lambda21``, ``lambda22`` (:data:`model.names.PRICES`).

    Returns
    -------
    dict
        The prices by name, as floats.

    Raises
    ------
    GameError
        A price that is not a finite real number, or an own-transmission price
        (``lambda11``, ``lambda22``) that is not ``> 0``.

    Examples
    --------
    >>> check_prices({"lambda11": 25, "lambda12": 17, "lambda21": 25, "lambda22": 15})["lambda22"]
    15.0
    """
    prices = {name: as_real(name, values[name]) for name in PRICES}
    for name in OWN_PRICES:
        if prices[name] <= 0:
            raise GameError(f"{name} must be > 0 (cost of an own transmission), got {prices[name]}")
    return prices


def check_shape(name: str, arr: np.ndarray, rows: int, cols: int | None, what: str) -> None:
    """Refuse ``arr`` unless it has ``rows`` rows (and ``cols`` columns, if given).

    Parameters
    ----------
    name : str
        The field, for messages.
    arr : numpy.ndarray
        A 2-D array.
    rows : int
        Rows expected.
    cols : int or None
        Columns expected, or any.
    what : str
        Why that shape, for messages.

    Raises
    ------
    GameError
        The shape differs.
    """
    if arr.shape[0] != rows or (cols is not None and arr.shape[1] != cols):
        want = f"{rows}x{cols}" if cols is not None else f"{rows}x(any)"
        raise GameError(f"{name} must be {want} ({what}), got {arr.shape[0]}x{arr.shape[1]}")


def _unit(arr: np.ndarray) -> tuple[np.ndarray, float]:
    """``(arr / m, m)`` with ``m`` the largest ``|entry|`` (1 for a zero matrix).

    Checks work on the unit-scaled matrix so that entries near the largest
    double (``Q = 1.5e308``) do not overflow in ``Q + Q'``.
    """
    m = float(np.max(np.abs(arr))) or 1.0
    return arr / m, m


def check_symmetric(name: str, arr: np.ndarray) -> None:
    """Refuse ``arr`` unless it is symmetric to :data:`SYM_RTOL` of its largest entry.

    Parameters
    ----------
    name : str
        The field, for messages.
    arr : numpy.ndarray
        A square array.

    Raises
    ------
    GameError
        It is not symmetric.
    """
    unit, m = _unit(arr)
    asym = float(np.max(np.abs(unit - unit.T)))
    if asym * m > SYM_RTOL * max(1.0, m):
        found = f"{asym * m:.3g}" if math.isfinite(asym * m) else f"{asym:.3g} * {m:.3g}"
        raise GameError(f"{name} must be symmetric, got max |{name} - {name}'| = {found}")


def min_eig(arr: np.ndarray) -> float:
    """The smallest eigenvalue of the symmetric part of ``arr``, computed on the unit-scaled matrix.

    Parameters
    ----------
    arr : numpy.ndarray
        A square array.

    Returns
    -------
    float
    """
    unit, m = _unit(arr)
    sym = 0.5 * unit + 0.5 * unit.T
    eigvalsh = np.linalg.eigvalsh if len(sym) < _ONE_THREAD_MIN_ORDER else _eigvalsh_one_thread
    return float(np.min(eigvalsh(sym))) * m


_eigvalsh_one_thread = single_threaded(np.linalg.eigvalsh)
