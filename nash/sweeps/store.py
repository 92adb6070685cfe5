"""The sweep's CSV file: rows written as points finish, read back to resume or to plot.

Layout
------
One row per equilibrium: a grid point with ``n`` certified equilibria has
``n`` rows, numbered ``k = 0 … n−1`` (sorted by ``(p, q)``); a point with
none, or one that failed, has one row with ``k = 0`` and empty ``p``, ``q``,
``J1``, ``J2``.  Columns::

    index, k, <parameter names…>, p, q, J1, J2, certified, n_equilibria,
    start, certificate, wall_time_s, rejected, note, error

``index`` is the point's row-major number on the grid; ``certificate`` says
whether the point's certificates searched the deviations in full or continued
them from the previous point's scans (:class:`~nash.sweeps.continuation.PointResult`).  Numbers are written
with ``repr`` so that they read back to the same double.

Beside the CSV, ``FILE.csv.sweep.json`` records what the sweep is: the game,
the grid and the options.  ``resume`` refuses a file whose record differs,
and says which part differs.

Crash safety
------------
All rows of one point are written with one ``write`` and flushed at once,
so a killed process leaves complete points and at most one torn last line
behind; reading for a resume drops that line and any point with fewer rows
than its ``n_equilibria``, and rewrites the file without them (through a
temporary file and an atomic rename).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from model import CcgameError, Game

from ..output import check_output_path
from .continuation import PointResult
from .grid import SweepGrid

__all__ = ["SweepFile", "SweepFileError", "columns", "metadata_path", "read_rows"]

#: Version of the metadata record's layout; ``resume`` refuses a record of another.
FORMAT_VERSION = 2


class SweepFileError(CcgameError):
    """A sweep file cannot be written, read, or resumed (different sweep, damaged record)."""


def columns(names: Sequence[str]) -> list[str]:
    """The CSV's columns for a sweep over ``names`` (see the module docstring).

    Parameters
    ----------
    names : sequence of str
        The swept parameters.

    Returns
    -------
    list of str
    """
    return [
        "index",
        "k",
        *names,
        "p",
        "q",
        "J1",
        "J2",
        "certified",
        "n_equilibria",
        "start",
        "certificate",
        "wall_time_s",
        "rejected",
        "note",
        "error",
    ]


def metadata_path(path: Path) -> Path:
    """Where the record of the sweep written to ``path`` lives: ``FILE.csv.sweep.json``.

    Parameters
    ----------
    path : pathlib.Path
        The sweep's CSV.

    Returns
    -------
    pathlib.Path
    """
    return path.with_name(path.name + ".sweep.json")


def _num(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else ""


def format_rows(point: PointResult) -> str:
    """The CSV text of one point's rows (one string, so that it is written at once)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    common = [
        point.certified,
        point.n_equilibria,
        point.start,
        point.certificate,
        f"{point.wall_time_s:.6g}",
        point.rejected,
        point.note,
        point.error,
    ]
    params = [_num(v) for v in point.values]
    if point.equilibria:
        for k, (p, q, J1, J2) in enumerate(point.equilibria):
            w.writerow([point.index, k, *params, _num(p), _num(q), _num(J1), _num(J2), *common])
    else:
        w.writerow([point.index, 0, *params, "", "", "", "", *common])
    return buf.getvalue()


@dataclass(frozen=True)
class SweepFile:
    """The CSV of one sweep and its metadata record.

    Build it with :meth:`open`.

    Attributes
    ----------
    path : pathlib.Path
        The CSV.
    names : tuple of str
        The swept parameters (columns after ``index, k``).
    record : dict
        The metadata: format, game, grid and options.
    """

    path: Path
    names: tuple[str, ...]
    record: dict[str, Any]

    @classmethod
    def open(
        cls,
        path: str | os.PathLike,
        game: Game,
        grid: SweepGrid,
        options: dict[str, Any],
        resume: bool,
        overwrite: bool,
    ) -> tuple[SweepFile, set[int]]:
        """Prepare ``path`` for writing; with ``resume``, also the indices already done.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV.
        game : Game
            The game swept (recorded).
        grid : SweepGrid
            The grid (recorded).
        options : dict
            How each point is solved (recorded).
        resume : bool
            Continue the sweep in ``path``.
        overwrite : bool
            Replace ``path`` if it exists.

        Returns
        -------
        store : SweepFile
        done : set of int
            Indices of the points complete in the file (empty unless resuming).

        Raises
        ------
        SweepFileError
            The file exists and neither ``resume`` nor ``overwrite`` is given;
            ``resume`` on a file from another sweep (the message names what
            differs) or without its record.
        OutputError
            The path cannot be written.
        """
        p = check_output_path(path, "sweep output")
        record = {
            "format": FORMAT_VERSION,
            "game": game.to_dict(),
            "grid": grid.describe(),
            "options": options,
        }
        record = json.loads(json.dumps(record))  # the form it has once read back
        meta = metadata_path(p)
        sf = cls(p, grid.names, record)
        if resume and p.exists():
            old = sf._read_record(meta)
            diff = _difference(old, record)
            if diff:
                raise SweepFileError(
                    f"{p} is from a different sweep: {diff}; use another --out, or --overwrite to start again"
                )
            return sf, sf._repair()
        if p.exists() and not overwrite and not resume:
            raise SweepFileError(
                f"{p} exists; pass --resume to continue that sweep or --overwrite to replace it"
            )
        try:
            meta.write_text(json.dumps(record, indent=1) + "\n")
            with open(p, "w", newline="") as f:
                f.write(",".join(columns(grid.names)) + "\n")
        except OSError as exc:
            raise SweepFileError(f"cannot write {p}: {exc.strerror or exc}") from None
        return sf, set()

    def _read_record(self, meta: Path) -> dict[str, Any]:
        try:
            return json.loads(meta.read_text())
        except FileNotFoundError:
            raise SweepFileError(
                f"cannot resume {self.path}: its record {meta.name} is missing (was it made by ccgame sweep?)"
            ) from None
        except (OSError, ValueError) as exc:
            raise SweepFileError(
                f"cannot resume {self.path}: its record {meta.name} is unreadable ({exc})"
            ) from None

    def _repair(self) -> set[int]:
        """Drop a torn last line and incomplete points; return the indices of complete points."""
        try:
            text = self.path.read_text()
        except OSError as exc:
            raise SweepFileError(f"cannot read {self.path}: {exc.strerror or exc}") from None
        lines = text.splitlines(keepends=True)
        header = ",".join(columns(self.names)) + "\n"
        if not lines or lines[0] != header:
            raise SweepFileError(f"cannot resume {self.path}: its header is not {header.strip()!r}")
        body = lines[1:]
        torn = bool(body) and not body[-1].endswith("\n")
        if torn:
            body = body[:-1]
        rows: dict[int, list[tuple[int, int, str]]] = {}
        for line in body:
            rec = next(csv.reader([line]))
            try:
                index, k, n = int(rec[0]), int(rec[1]), int(rec[len(self.names) + 7])
            except (ValueError, IndexError):
                raise SweepFileError(
                    f"cannot resume {self.path}: malformed row {line.strip()[:80]!r}"
                ) from None
            rows.setdefault(index, []).append((k, n, line))
        done = {i for i, rs in rows.items() if sorted(k for k, _, _ in rs) == list(range(max(1, rs[0][1])))}
        if torn or len(done) != len(rows):
            keep = [line for i, rs in sorted(rows.items()) if i in done for _, _, line in sorted(rs)]
            tmp = self.path.with_name(self.path.name + ".tmp")
            tmp.write_text(header + "".join(keep))
            os.replace(tmp, self.path)
        return done

    def append(self, points: Iterable[PointResult]) -> None:
        """Append finished points, each in one write, flushed at once.

        Parameters
        ----------
        points : iterable of PointResult
            Points in the order they finished.
        """
        with open(self.path, "a", newline="") as f:
            for point in points:
                f.write(format_rows(point))
                f.flush()


def _difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    """What differs between two sweep records, in words (empty if nothing)."""
    if old.get("format") != new["format"]:
        return f"format {old.get('format')!r} there, {new['format']!r} here"
    if old.get("game") != new["game"]:
        for table, fields in new["game"].items():
            for key, value in fields.items():
                there = old.get("game", {}).get(table, {}).get(key)
                if there != value:
                    return f"the game's {key} is {there!r} there, {value!r} here"
        return "the game differs"
    og, ng = old.get("grid", {}), new["grid"]
    if list(og) != list(ng):
        return f"it sweeps {', '.join(og) or 'nothing'} there, {', '.join(ng)} here"
    for name in ng:
        if og[name] != ng[name]:
            a, b = og[name], ng[name]
            return (
                f"{name} has {len(a)} values {a[0]:g}..{a[-1]:g} there, {len(b)} values {b[0]:g}..{b[-1]:g} here"
                if a and b
                else f"{name} values differ"
            )
    for key, value in new["options"].items():
        if old.get("options", {}).get(key) != value:
            return f"option {key} is {old.get('options', {}).get(key)!r} there, {value!r} here"
    return ""


def read_rows(path: str | os.PathLike) -> tuple[list[str], list[dict[str, Any]]]:
    """The swept parameter names and every row of a sweep CSV, numbers as floats (NaN where empty).

    Parameters
    ----------
    path : str or os.PathLike
        A CSV written by :func:`nash.sweep`.

    Returns
    -------
    names : list of str
        The swept parameters.
    rows : list of dict
        One per row, keyed by column (a torn last line is skipped).

    Raises
    ------
    SweepFileError
        The file is missing, unreadable or not a sweep CSV.
    """
    p = Path(path)
    try:
        with open(p, newline="") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            raw = list(reader)
    except OSError as exc:
        raise SweepFileError(f"cannot read {p}: {exc.strerror or exc}") from None
    except csv.Error as exc:
        raise SweepFileError(f"{p} is not a CSV file: {exc}") from None
    fixed_head, tail = ["index", "k"], columns([])[2:]
    # Files of format 1 have no certificate column.
    fixed_tail = next(
        (t for t in (tail, [c for c in tail if c != "certificate"]) if header[-len(t) :] == t), tail
    )
    if (
        header[:2] != fixed_head
        or header[-len(fixed_tail) :] != fixed_tail
        or len(header) < len(fixed_tail) + 3
    ):
        first = ",".join(header[:6])[:60] or "empty"
        raise SweepFileError(f"{p} is not a CSV written by ccgame sweep (its first line starts {first!r})")
    names = header[2 : -len(fixed_tail)]
    rows = []
    for line, r in enumerate(raw, start=2):
        if None in r.values():
            continue  # a torn last line
        try:
            row: dict[str, Any] = {"index": int(r["index"]), "k": int(r["k"])}
            for key in (*names, "p", "q", "J1", "J2", "wall_time_s"):
                row[key] = float(r[key]) if r[key] != "" else math.nan
            row.update(
                certified=r["certified"] == "True",
                n_equilibria=int(r["n_equilibria"]),
                start=r["start"],
                certificate=r.get("certificate", ""),
                rejected=int(r["rejected"]),
                note=r["note"],
                error=r["error"],
            )
        except (TypeError, ValueError) as exc:
            raise SweepFileError(f"{p}, line {line}: not a row of ccgame sweep ({exc})") from None
        rows.append(row)
    return names, rows
