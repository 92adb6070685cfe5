"""The grid of a sweep: named parameters, their values, and the order the points are visited in.

A grid is the Cartesian product of one list of values per parameter
(:mod:`model.parameters` names them).  Points are numbered in row-major order
of that product (the last parameter varies fastest), which is the ``index``
column of the sweep's CSV.  They are *visited* in snake order — every other
line reversed — so that consecutive points differ in one parameter by one
step, and cut into chunks of consecutive points: continuation runs along a
chunk, chunks run in parallel.  The chunks depend only on the grid and the
chunk size, never on the number of workers, so every way of running a sweep
computes the same rows.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, ParameterError
from model.parameters import game_parameter

__all__ = ["DEFAULT_CHUNK", "MAX_POINTS", "SweepGrid", "parse_values"]

#: Points per chunk by default: each chunk starts with one cold solve, so longer chunks
#: continue more (64: under 2 % of the points are cold), shorter ones spread over more workers.
DEFAULT_CHUNK = 64
#: Largest number of grid points accepted (the CSV and the bookkeeping stay in memory-sized bounds).
MAX_POINTS = 10_000_000
_RANGE = re.compile(r"^\s*([^:]+):([^:]+):([^:]+)\s*$")


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def parse_values(text: str, name: str = "values", others: int = 1) -> tuple[float, ...]:
    """Values from ``"start:stop:count"`` (``count`` evenly spaced, both ends included) or ``"a,b,c"``.

    Parameters
    ----------
    text : str
        The values as the command line writes them.
    name : str
        The parameter's name, for messages.
    others : int
        Points of the grid's other parameters (for the size check).

    Returns
    -------
    tuple of float

    Raises
    ------
    ParameterError
        Malformed text (the message shows the two accepted forms), or so
        many values that, times ``others`` (the points of the other
        parameters), the grid would pass :data:`MAX_POINTS` (checked before
        any value is made).
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f"{name}: expected start:stop:count or a comma-separated list, got {text!r}")
    m = _RANGE.match(text)
    if m:
        start = _number(m.group(1), f"{name} start")
        stop = _number(m.group(2), f"{name} stop")
        count_text = m.group(3).strip()
        if not count_text.isdigit() or int(count_text) < 1:
            raise ParameterError(
                f"{name}: count in start:stop:count must be an integer >= 1, got {count_text!r}"
            )
        count = int(count_text)
        _check_size(name, count, others)
        if count == 1 and start != stop:
            raise ParameterError(f"{name}: count 1 needs start == stop, got {start:g}:{stop:g}:1")
        return tuple(float(v) for v in np.linspace(start, stop, count))
    if ":" in text:
        raise ParameterError(f"{name}: expected start:stop:count (three fields), got {text!r}")
    parts = text.split(",")
    _check_size(name, len(parts), others)
    return tuple(_number(part, name) for part in parts)


def _check_size(name: str, count: int, others: int) -> None:
    if count * others > MAX_POINTS:
        grid = f"{count} values" + (f" make a grid of {count * others} points" if others > 1 else "")
        raise ParameterError(f"{name}: {grid}; at most {MAX_POINTS} grid points are accepted")


@dataclass(frozen=True)
class SweepGrid:
    """Named parameters and the values of each; the grid is their Cartesian product.

    Build it with :meth:`from_spec`.

    Attributes
    ----------
    names : tuple of str
        Canonical parameter names (:func:`model.parameters.game_parameter`).
    values : tuple of tuple of float
        Each parameter's values, distinct, in the order given.

    Examples
    --------
    >>> from model import load_game
    >>> from nash.sweeps.grid import SweepGrid
    >>> g = SweepGrid.from_spec(load_game("examples/scalar.toml"), ["lambda11=5:45:3", "lambda22=1,2"])
    >>> g.shape, g.point(3)
    ((3, 2), {'lambda11': 25.0, 'lambda22': 2.0})
    >>> list(g.snake())
    [0, 1, 3, 2, 4, 5]
    """

    names: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]

    @classmethod
    def from_spec(cls, game: Game, spec: Mapping[str, Any] | Sequence[str]) -> SweepGrid:
        """A grid from ``{"lambda11": values, ...}`` or ``["lambda11=5:45:41", ...]``.

        ``values`` may be a sequence of numbers or a string as in :func:`parse_values`.

        Parameters
        ----------
        game : Game
            The game whose parameters are named.
        spec : mapping or sequence of str
            The parameters and their values.

        Returns
        -------
        SweepGrid

        Raises
        ------
        ParameterError
            Unknown or repeated parameter, malformed values, an empty grid, or
            more than :data:`MAX_POINTS` points.
        """
        items: list[tuple[str, Any]] = []
        if isinstance(spec, Mapping):
            items = list(spec.items())
        elif isinstance(spec, (list, tuple)):
            for entry in spec:
                if not isinstance(entry, str) or "=" not in entry:
                    raise ParameterError(
                        f"parameter spec must look like name=start:stop:count or name=a,b,c, got {entry!r}"
                    )
                name, _, vals = entry.partition("=")
                items.append((name.strip(), vals))
        else:
            raise ParameterError(
                f"grid must be a mapping of parameter names to values or a list of name=values "
                f"strings, got {type(spec).__name__}"
            )
        if not items:
            raise ParameterError("grid must name at least one parameter")
        names, values = [], []
        size = 1
        for name, vals in items:
            par = game_parameter(name, game)
            if par.name in names:
                raise ParameterError(f"parameter {par.name} is given twice")
            if isinstance(vals, str):
                vs = parse_values(vals, par.name, others=size)
            else:
                try:
                    vs = tuple(float(v) for v in np.atleast_1d(np.asarray(vals, dtype=float)))
                except (TypeError, ValueError):
                    raise ParameterError(f"{par.name}: values must be numbers, got {vals!r}") from None
                if not vs or not all(math.isfinite(v) for v in vs):
                    raise ParameterError(
                        f"{par.name}: values must be a non-empty list of finite numbers, got {vals!r}"
                    )
            if len(set(vs)) != len(vs):
                raise ParameterError(f"{par.name}: values repeat ({', '.join(f'{v:g}' for v in vs)})")
            names.append(par.name)
            values.append(vs)
            size *= len(vs)
            if size > MAX_POINTS:
                raise ParameterError(f"the grid has {size} points or more; at most {MAX_POINTS} are accepted")
        return cls(tuple(names), tuple(values))

    @property
    def shape(self) -> tuple[int, ...]:
        """Values per parameter."""
        return tuple(len(v) for v in self.values)

    @property
    def size(self) -> int:
        """Number of grid points."""
        return math.prod(self.shape)

    def multi_index(self, index: int) -> tuple[int, ...]:
        """The position of point ``index`` in each parameter's values.

        Parameters
        ----------
        index : int
            Row-major number of the point.

        Returns
        -------
        tuple of int
        """
        return tuple(int(i) for i in np.unravel_index(index, self.shape))

    def point(self, index: int) -> dict[str, float]:
        """Parameter values of point ``index`` (row-major numbering).

        Parameters
        ----------
        index : int
            Row-major number of the point.

        Returns
        -------
        dict
            Parameter name → value.
        """
        return {n: v[i] for n, v, i in zip(self.names, self.values, self.multi_index(index))}

    def snake(self) -> Iterator[int]:
        """Every index once, consecutive ones neighbours on the grid (one step in one parameter).

        Yields
        ------
        int
            Row-major indices in snake order.
        """
        for mi in _snake(self.shape):
            yield int(np.ravel_multi_index(mi, self.shape))

    def chunks(self, size: int | None = None) -> Iterator[list[int]]:
        """The snake order cut into runs of ``size`` points (default :data:`DEFAULT_CHUNK`), generated as needed.

        Parameters
        ----------
        size : int, optional
            Points per chunk (the last may be shorter).

        Yields
        ------
        list of int
            One chunk's indices, in snake order.
        """
        size = DEFAULT_CHUNK if size is None else size
        order = self.snake()
        while chunk := list(itertools.islice(order, size)):
            yield chunk

    def describe(self) -> dict[str, list[float]]:
        """The grid as a dict (as the sweep's metadata records it).

        Returns
        -------
        dict
            Parameter name → list of values.
        """
        return {n: list(v) for n, v in zip(self.names, self.values)}


def _snake(shape: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
    if len(shape) == 1:
        yield from ((i,) for i in range(shape[0]))
        return
    inner = list(_snake(shape[1:]))
    for i in range(shape[0]):
        for rest in inner if i % 2 == 0 else reversed(inner):
            yield (i, *rest)
