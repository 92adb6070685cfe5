"""The game description: validated, immutable input of every computation.

A :class:`Game` holds the two-player linear-quadratic stochastic game together
with the discretisation step ``h`` and two conventions (``cost_per`` and
``discretization``).  It can be built from Python values or read from a TOML
file with :func:`load_game`, and written back with :meth:`Game.to_toml`.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import GameError
from .game_fields import (
    SYM_RTOL,
    as_matrix,
    as_real,
    check_prices,
    check_shape,
    check_symmetric,
    describe,
    min_eig,
)
from .names import MATRIX_FIELDS, PRICES
from .toml_arrays import loads as toml_loads

__all__ = ["COST_PER", "DISCRETIZATIONS", "Game", "check_prices", "load_game"]

COST_PER = ("step", "time")
DISCRETIZATIONS = ("exact", "euler")


@dataclass(frozen=True, eq=False)
class Game:
    """A two-player communication-control co-design game.

    Parameters
    ----------
    A, B1, B2, G : array_like
        System ``dx = (A x + B1 u1 + B2 u2) dt + G dW``; ``A`` is n×n,
        ``B1`` n×m1, ``B2`` n×m2, ``G`` n×n_w.  A scalar stands for a 1×1 matrix.
    Q, R1, R2 : array_like
        Weights of ``c = |x|²_Q + |u1|²_R1 − |u2|²_R2``: ``Q`` symmetric PSD,
        ``R1`` and ``R2`` symmetric positive definite.
    lambda11, lambda12, lambda21, lambda22 : float
        Communication costs: ``lambda_ii > 0`` is player i's cost per own
        transmission, ``lambda_ij`` its cost (or payoff) per opponent transmission.
    h : float
        Scheduling step, ``h > 0``.
    cost_per : {"step", "time"}
        Transmission costs counted per step (``c = 1``, the paper's discrete
        formula) or per unit time (``c = 1/h``).
    discretization : {"exact", "euler"}
        How the error model is discretised: ``"exact"`` (Van Loan) or
        ``"euler"`` (``Φ ≈ I + hĀ``, ``W ≈ hḠḠ'``, ``Λ̃ ≈ Λ``).

    Raises
    ------
    GameError
        When any input rule is broken; the message names the field, what was
        expected and what was found.

    Examples
    --------
    >>> g = Game(A=1.5, B1=1, B2=0.5, G=4, Q=4, R1=1, R2=0.5,
    ...          lambda11=25, lambda12=17, lambda21=25, lambda22=15, h=0.01)
    >>> g.n
    1
    """

    A: ArrayLike
    B1: ArrayLike
    B2: ArrayLike
    G: ArrayLike
    Q: ArrayLike
    R1: ArrayLike
    R2: ArrayLike
    lambda11: float
    lambda12: float
    lambda21: float
    lambda22: float
    h: float
    cost_per: str = "step"
    discretization: str = "exact"
    _key: bytes = field(init=False, repr=False, compare=False)
    _structure_key: bytes = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        mats = {name: as_matrix(name, getattr(self, name)) for name in MATRIX_FIELDS}
        A = mats["A"]
        n = A.shape[0]
        if A.shape[1] != n:
            raise GameError(f"A must be square (n x n), got {A.shape[0]}x{A.shape[1]}")
        check_shape("B1", mats["B1"], n, None, "n x m1, n = rows of A")
        check_shape("B2", mats["B2"], n, None, "n x m2, n = rows of A")
        check_shape("G", mats["G"], n, None, "n x n_w, n = rows of A")
        check_shape("Q", mats["Q"], n, n, "n x n, n = rows of A")
        m1, m2 = mats["B1"].shape[1], mats["B2"].shape[1]
        check_shape("R1", mats["R1"], m1, m1, "m1 x m1, m1 = columns of B1")
        check_shape("R2", mats["R2"], m2, m2, "m2 x m2, m2 = columns of B2")
        for name in ("Q", "R1", "R2"):
            check_symmetric(name, mats[name])
        q_min = min_eig(mats["Q"])
        q_scale = max(1.0, float(np.max(np.abs(mats["Q"]))))
        if q_min < -SYM_RTOL * q_scale:
            raise GameError(f"Q must be positive semidefinite, got smallest eigenvalue {q_min:.6g}")
        for name in ("R1", "R2"):
            r_min = min_eig(mats[name])
            r_scale = float(np.max(np.abs(mats[name])))
            if r_min <= SYM_RTOL * r_scale:
                raise GameError(f"{name} must be positive definite, got smallest eigenvalue {r_min:.6g}")
        for name, arr in mats.items():
            set_(self, name, arr)

        for name, val in check_prices({name: getattr(self, name) for name in PRICES}).items():
            set_(self, name, val)

        h = as_real("h", self.h)
        if h <= 0:
            raise GameError(f"h must be > 0, got {h}")
        set_(self, "h", h)
        if self.cost_per not in COST_PER:
            raise GameError(f"cost_per must be one of {list(COST_PER)}, got {self.cost_per!r}")
        if self.discretization not in DISCRETIZATIONS:
            raise GameError(
                f"discretization must be one of {list(DISCRETIZATIONS)}, got {self.discretization!r}"
            )
        self._set_keys()

    def _set_keys(self) -> None:
        parts = [getattr(self, k).tobytes() + repr(getattr(self, k).shape).encode() for k in MATRIX_FIELDS]
        parts += [repr(self.h).encode(), self.discretization.encode()]
        object.__setattr__(self, "_structure_key", b"|".join(parts))
        costs = [repr(getattr(self, k)).encode() for k in PRICES] + [self.cost_per.encode()]
        object.__setattr__(self, "_key", b"|".join([*parts, *costs]))

    # Arrays make the generated __eq__/__hash__ unusable; compare by content.
    def __eq__(self, other: object) -> bool:
        return isinstance(other, Game) and self._key == other._key

    def __hash__(self) -> int:
        return hash(self._key)

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m1(self) -> int:
        """Dimension of player 1's control."""
        return self.B1.shape[1]

    @property
    def m2(self) -> int:
        """Dimension of player 2's control."""
        return self.B2.shape[1]

    @property
    def cost_scale(self) -> float:
        """Factor ``c`` multiplying the transmission costs: 1 per step, ``1/h`` per unit time."""
        return 1.0 if self.cost_per == "step" else 1.0 / self.h

    def replace(self, **changes: Any) -> Game:
        """Return a copy with some fields changed (validated again).

        A change of the communication costs or ``cost_per`` alone checks only
        those and shares the matrices (a sweep over the prices makes one game
        per point); any other change validates the whole game again.

        Parameters
        ----------
        **changes
            New values by field name: a matrix (``A``, ``B1``, ``B2``, ``G``,
            ``Q``, ``R1``, ``R2``), a price (``lambda11`` ... ``lambda22``),
            ``h``, ``cost_per`` or ``discretization``.

        Returns
        -------
        Game
            The new game; ``self`` is unchanged.

        Raises
        ------
        GameError
            An unknown field name, or a new value that is not valid (the
            message names the field, the expected and the found).

        Examples
        --------
        >>> from model import load_game
        >>> load_game("examples/scalar.toml").replace(lambda11=30.0).lambda11
        30.0
        """
        values = {name: getattr(self, name) for name in MATRIX_FIELDS + PRICES}
        values.update(h=self.h, cost_per=self.cost_per, discretization=self.discretization)
        unknown = set(changes) - set(values)
        if unknown:
            raise GameError(f"unknown Game field(s) {sorted(unknown)}; expected some of {sorted(values)}")
        if set(changes) <= {*PRICES, "cost_per"}:
            return self._with_costs(changes)
        return Game(**{**values, **changes})

    def _with_costs(self, changes: dict[str, Any]) -> Game:
        """A copy with new communication costs or ``cost_per``: only those are validated again.

        A sweep over the ``λ``'s makes one game per point; the matrices are
        already valid and shared (they are read-only).
        """
        new = object.__new__(Game)
        for name in (*MATRIX_FIELDS, "h", "discretization"):
            object.__setattr__(new, name, getattr(self, name))
        for name, val in check_prices(
            {name: changes.get(name, getattr(self, name)) for name in PRICES}
        ).items():
            object.__setattr__(new, name, val)
        cost_per = changes.get("cost_per", self.cost_per)
        if cost_per not in COST_PER:
            raise GameError(f"cost_per must be one of {list(COST_PER)}, got {cost_per!r}")
        object.__setattr__(new, "cost_per", cost_per)
        new._set_keys()
        return new

    @property
    def structure_key(self) -> bytes:
        """Content of everything but the communication costs and ``cost_per``: games with equal keys share cost graphs."""
        return self._structure_key

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The game as nested tables, in the layout of the TOML format.

        Returns
        -------
        dict
            ``{"system": {A, B1, B2, G}, "weights": {Q, R1, R2},
            "communication": {lambda11 ... lambda22, cost_per},
            "discretization": {h, method}}``, matrices as nested lists;
            :meth:`from_dict` reads it back.
        """
        return {
            "system": {k: getattr(self, k).tolist() for k in ("A", "B1", "B2", "G")},
            "weights": {k: getattr(self, k).tolist() for k in ("Q", "R1", "R2")},
            "communication": {
                **{k: getattr(self, k) for k in PRICES},
                "cost_per": self.cost_per,
            },
            "discretization": {"h": self.h, "method": self.discretization},
        }

    def to_toml(self) -> str:
        """Serialise to the TOML format read by :func:`load_game` (exact round trip).

        Returns
        -------
        str
            The tables of :meth:`to_dict` as TOML text, numbers written so
            that they read back to the same floats.
        """
        lines: list[str] = []
        for table, entries in self.to_dict().items():
            if lines:
                lines.append("")
            lines.append(f"[{table}]")
            for key, value in entries.items():
                lines.append(f"{key} = {_toml_value(value)}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "game") -> Game:
        """Build a game from nested tables (the parsed TOML format).

        Parameters
        ----------
        data : mapping
            The tables, in the layout of :meth:`to_dict` (see the TOML format
            in the documentation's "Games as TOML").
        source : str, optional
            Where the tables come from, for messages (a file name).

        Returns
        -------
        Game
            The validated game.

        Raises
        ------
        GameError
            An unknown or missing table or key, or an invalid field, with
            ``source`` and the field's table in the message
            (``"examples/bad.toml: [system] B1 must be 1x(any) ..."``).
        """
        fields = _fields_from_tables(data, source)
        try:
            return cls(**fields)
        except GameError as exc:
            message = str(exc)
            first = message.split(" ", 1)[0]
            table = next(
                (
                    f"[{t}] "
                    for t, keys in _SCHEMA.items()
                    if first in keys or (t, first) == ("discretization", "discretization")
                ),
                "",
            )
            if first == "discretization":  # the field's TOML key is [discretization] method
                message = "method" + message[len(first) :]
            raise type(exc)(f"{source}: {table}{message}") from None


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    # repr() of a float is the shortest string that reads back to the same float.
    return repr(float(value))


_SCHEMA: dict[str, dict[str, bool]] = {
    # table -> key -> required
    "system": {"A": True, "B1": True, "B2": True, "G": True},
    "weights": {"Q": True, "R1": True, "R2": True},
    "communication": {k: True for k in PRICES} | {"cost_per": False},
    "discretization": {"h": True, "method": False},
}


def _fields_from_tables(data: Mapping[str, Any], source: str) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise GameError(f"{source}: expected a table of tables, got {describe(data)}")
    unknown = sorted(set(data) - set(_SCHEMA))
    if unknown:
        name = unknown[0]
        home = next((t for t, keys in _SCHEMA.items() if name in keys), None)
        if home is not None and not isinstance(data[name], Mapping):
            raise GameError(f"{source}: key {name} belongs in the table [{home}], found at the top level")
        raise GameError(
            f"{source}: unknown table [{name}]; expected only {', '.join(f'[{t}]' for t in _SCHEMA)}"
        )
    fields: dict[str, Any] = {}
    for table, keys in _SCHEMA.items():
        if table not in data:
            raise GameError(f"{source}: missing table [{table}] (keys {', '.join(keys)})")
        entries = data[table]
        if not isinstance(entries, Mapping):
            raise GameError(f"{source}: [{table}] must be a table, got {describe(entries)}")
        extra = sorted(set(entries) - set(keys))
        if extra:
            raise GameError(
                f"{source}: unknown key '{extra[0]}' in [{table}]; expected one of {', '.join(keys)}"
            )
        for key, required in keys.items():
            if key not in entries:
                if required:
                    raise GameError(f"{source}: missing key '{key}' in [{table}]")
                continue
            name = "discretization" if (table, key) == ("discretization", "method") else key
            fields[name] = entries[key]
    for key in ("cost_per", "discretization"):
        if key in fields and not isinstance(fields[key], str):
            raise GameError(f"{source}: {key} must be a string, got {describe(fields[key])}")
    return fields


def load_game(path: str | Path) -> Game:
    """Read a game from a TOML file.

    Parameters
    ----------
    path : str or Path
        File in the format of ``examples/scalar.toml`` (every key: the documentation's
        "Games as TOML" page).

    Returns
    -------
    Game

    Raises
    ------
    GameError
        If the file does not exist, is not TOML, or describes an invalid game.

    Notes
    -----
    The text is parsed by :func:`model.toml_arrays.loads`: the result and the
    errors of ``tomllib.loads``, with a large file's numeric arrays read in bulk.

    Examples
    --------
    >>> game = load_game("examples/scalar.toml")
    >>> game.n, game.lambda11, game.h
    (1, 25.0, 0.01)
    """
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise GameError(f"game file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise GameError(f"game file {str(path)!r} is a directory, expected a TOML file") from None
    except OSError as exc:
        raise GameError(f"game file {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        data = toml_loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise GameError(f"game file {str(path)!r} is not text (UTF-8 TOML expected)") from None
    except tomllib.TOMLDecodeError as exc:
        raise GameError(f"game file {str(path)!r} is not valid TOML: {exc}") from None
    return Game.from_dict(data, source=str(path))
