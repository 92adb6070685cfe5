"""Scalar parameters of a game, addressed by name.

A sweep, a sensitivity or a design names the parameters it moves:

* ``lambda11``, ``lambda12``, ``lambda21``, ``lambda22`` — the communication
  costs.  They are inputs of the cost graphs (``theta`` of
  :mod:`model.cost_graphs`): changing them rebuilds nothing.
* ``h`` — the scheduling step.
* ``A[i,j]``, ``B1[i,j]``, ``B2[i,j]``, ``G[i,j]``, ``Q[i,j]``, ``R1[i,j]``,
  ``R2[i,j]`` — one entry of a matrix (indices from 0).  The weights ``Q``,
  ``R1``, ``R2`` are symmetric, so ``Q[0,1]`` moves ``Q[1,0]`` with it.
  These change ``Φ`` (or the saddle point), so a game with a new value has
  graphs of its own.

:func:`with_parameters` returns the game with new values, validated as any
game is (:class:`~model.errors.GameError` names the broken rule).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ParameterError
from .game import Game
from .names import MATRIX_FIELDS, PRICES, SCALAR_PARAMETERS

__all__ = [
    "GRAPH_PARAMETERS",
    "MATRIX_FIELDS",
    "SCALAR_PARAMETERS",
    "GameParameter",
    "game_parameter",
    "parameter_names",
    "with_parameters",
]

#: Parameters that are inputs of the cost graphs (no rebuild when they change): the prices.
GRAPH_PARAMETERS = PRICES
_SYMMETRIC = ("Q", "R1", "R2")
_ENTRY = re.compile(r"^\s*([A-Z][A-Z0-9]?)\s*\[\s*(\d+)\s*,\s*(\d+)\s*\]\s*$")


@dataclass(frozen=True)
class GameParameter:
    """One scalar parameter of a game: a field, or one entry ``(i, j)`` of a matrix field."""

    name: str
    field: str
    index: tuple[int, int] | None = None

    def value(self, game: Game) -> float:
        """The parameter's value in ``game``."""
        v = getattr(game, self.field)
        return float(v if self.index is None else v[self.index])


def parameter_names(game: Game | None = None) -> list[str]:
    """The names :func:`game_parameter` accepts.

    Parameters
    ----------
    game : Game, optional
        With a game, every matrix entry is listed for its shapes (``"A[0,0]"``);
        without, each matrix appears as a pattern (``"A[i,j]"``).

    Returns
    -------
    list of str

    Examples
    --------
    >>> parameter_names()[:5]
    ['lambda11', 'lambda12', 'lambda21', 'lambda22', 'h']
    """
    names = list(SCALAR_PARAMETERS)
    for f in MATRIX_FIELDS:
        if game is None:
            names.append(f"{f}[i,j]")
        else:
            rows, cols = getattr(game, f).shape
            names += [f"{f}[{i},{j}]" for i in range(rows) for j in range(cols)]
    return names


def game_parameter(name: Any, game: Game | None = None) -> GameParameter:
    """The parameter called ``name``, checked against ``game``'s shapes when given.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the valid ones) or an entry outside the matrix.
    """
    if not isinstance(name, str):
        raise ParameterError(f"parameter name must be a string, got {type(name).__name__} {name!r}")
    text = name.strip()
    if text in SCALAR_PARAMETERS:
        return GameParameter(text, text)
    m = _ENTRY.match(text)
    if m is None or m.group(1) not in MATRIX_FIELDS:
        valid = ", ".join(parameter_names(None))
        raise ParameterError(f"unknown parameter {name!r}; valid parameters are {valid}")
    field, i, j = m.group(1), int(m.group(2)), int(m.group(3))
    if game is not None:
        rows, cols = getattr(game, field).shape
        if i >= rows or j >= cols:
            raise ParameterError(
                f"parameter {name!r}: {field} is {rows}x{cols}, so the entry [{i},{j}] does "
                f"not exist (indices from 0, up to [{rows - 1},{cols - 1}])"
            )
    return GameParameter(f"{field}[{i},{j}]", field, (i, j))


def with_parameters(game: Game, values: Mapping[str, Any]) -> Game:
    """``game`` with the named parameters set to ``values`` (validated as a new game).

    Parameters
    ----------
    game : Game
    values : mapping of str to float
        Parameter names (:func:`parameter_names`) to their new values;
        ``"Q[0,1]"`` moves ``Q[1,0]`` with it.

    Returns
    -------
    Game

    Raises
    ------
    ParameterError
        Unknown name, an entry outside its matrix, or a value that is not a finite real number.
    GameError
        The new values break a rule of the game (e.g. ``lambda11 <= 0``, ``R1`` not definite).
    """
    changes: dict[str, Any] = {}
    for name, raw in values.items():
        par = game_parameter(name, game)
        if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.integer, np.floating)):
            raise ParameterError(
                f"value of {par.name} must be a real number, got {type(raw).__name__} {raw!r}"
            )
        v = float(raw)
        if not math.isfinite(v):
            raise ParameterError(f"value of {par.name} must be finite, got {v}")
        if par.index is None:
            changes[par.field] = v
            continue
        arr = np.array(changes.get(par.field, getattr(game, par.field)), dtype=float)
        i, j = par.index
        arr[i, j] = v
        if par.field in _SYMMETRIC:
            arr[j, i] = v
        changes[par.field] = arr
    return game.replace(**changes) if changes else game
