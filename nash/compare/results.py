"""What a solver comparison returns: its rows, its reference, and their text and CSV forms."""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..certificate import Certificate
from ..names import COMPARE_METHODS, DEFAULT_BACKENDS, DEFAULT_REPEAT
from ..output import OutputError, check_output_path

__all__ = [
    "COMPARE_METHODS",
    "DEFAULT_BACKENDS",
    "DEFAULT_REPEAT",
    "CompareResult",
    "CompareRow",
    "Outcome",
    "Reference",
    "backend_spec",
]


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class CompareRow:
    """One method on one Σ∞ backend.

    Attributes
    ----------
    method : str
        One of :data:`COMPARE_METHODS`.
    sigma : str
        ``"exact"`` or ``"truncated"``.
    truncation : int or None
        ``t_p`` of the truncated backend.
    p, q : float
        The point reported (NaN when the method returned none); with several,
        the one nearest the reference.
    error : float
        Max-norm distance of ``(p, q)`` to the nearest certified reference
        equilibrium (NaN when either is missing).
    deviation_gain : float
        ``max(g1, g2)`` of :func:`nash.certify` on the row's own backend.
    deviation_gain_exact : float
        The same on the exact backend.
    wall_time_s : float
        Median over the timed repeats of the method's own run time (build and
        certification excluded).
    times_s : tuple of float
        Every timed repeat.
    setup_time_s : float
        Building graphs, solvers or JIT code in the untimed first run.
    nit, nfev, ngev : int or None
        Iterations, cost and derivative evaluations of the untimed run
        (``None`` where the solver does not report them).
    success : bool
        The method's own verdict (``SolveResult.success``; scipy-br: the
        stopping rule was met; NashOpt: KKT residual below 1e-8 at an
        admissible point).
    certified : bool
        The point's certificate on the row's own backend.
    n_found : int
        Distinct points the method returned.
    truncation_bound : float or None
        Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` at ``(p, q)`` for truncated rows.
    notes : tuple of str
        What the table's note column refers to (why a row failed, what it timed).
    row_time_s : float
        Wall time of the whole row: the untimed run with its build and certificate, and every
        timed repeat (NaN for a row not run).  The reference's own row reuses the reference
        solve as its untimed run, which is not counted here.  The command line's time limit
        predicts a comparison from these (:mod:`model.budget`).
    """

    method: str
    sigma: str
    truncation: int | None
    p: float
    q: float
    error: float
    deviation_gain: float
    deviation_gain_exact: float
    wall_time_s: float
    times_s: tuple[float, ...]
    setup_time_s: float
    nit: int | None
    nfev: int | None
    ngev: int | None
    success: bool
    certified: bool
    n_found: int
    truncation_bound: float | None
    notes: tuple[str, ...] = ()
    row_time_s: float = math.nan

    @property
    def backend(self) -> str:
        """``"exact"`` or ``"truncated:t_p"``."""
        return backend_spec(self.sigma, self.truncation)

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values (tuples as lists).

        Returns
        -------
        dict
        """
        return {
            "method": self.method,
            "sigma": self.sigma,
            "truncation": self.truncation,
            "p": self.p,
            "q": self.q,
            "error": self.error,
            "deviation_gain": self.deviation_gain,
            "deviation_gain_exact": self.deviation_gain_exact,
            "wall_time_s": self.wall_time_s,
            "times_s": list(self.times_s),
            "setup_time_s": self.setup_time_s,
            "nit": self.nit,
            "nfev": self.nfev,
            "ngev": self.ngev,
            "success": self.success,
            "certified": self.certified,
            "n_found": self.n_found,
            "truncation_bound": self.truncation_bound,
            "notes": list(self.notes),
            "row_time_s": self.row_time_s,
        }


@dataclass(frozen=True)
class Reference:
    """The equilibria every row is measured against.

    Attributes
    ----------
    method, sigma : str
        The method and backend that found them.
    truncation : int or None
        ``t_p`` of the truncated backend.
    equilibria : tuple of (float, float)
        Every certified equilibrium found.
    certified : bool
        Whether there is at least one.
    message : str
        The reference solve's message.
    starts : tuple of (float, float)
        The start points of the reference solve.
    """

    method: str
    sigma: str
    truncation: int | None
    equilibria: tuple[tuple[float, float], ...]
    certified: bool
    message: str
    starts: tuple[tuple[float, float], ...]

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values (points as lists).

        Returns
        -------
        dict
        """
        return {
            "method": self.method,
            "sigma": self.sigma,
            "truncation": self.truncation,
            "equilibria": [list(e) for e in self.equilibria],
            "certified": self.certified,
            "message": self.message,
            "starts": [list(s) for s in self.starts],
        }


_TIMING = (
    "median of the timed repeats after one untimed warm-up run; the method's own run time, "
    "excluding graph/solver/JIT build (setup_time_s) and certification"
)
_GAINS = (
    "deviation_gain: max(g1, g2) of nash.certify on the row's own backend; "
    "deviation_gain_exact: the same on the exact backend; unbnd: a player has no best response "
    "(its objective improves without bound towards the edge of D)"
)

_CSV_COLUMNS = (
    "method",
    "sigma",
    "truncation",
    "p",
    "q",
    "error",
    "deviation_gain",
    "deviation_gain_exact",
    "wall_time_s",
    "setup_time_s",
    "nit",
    "nfev",
    "ngev",
    "success",
    "certified",
    "n_found",
    "truncation_bound",
    "notes",
    "row_time_s",
)


@dataclass(frozen=True)
class CompareResult:
    """A whole comparison.

    Attributes
    ----------
    rows : tuple of CompareRow
        Method-major, in the order of ``methods`` and ``backends``.
    reference : Reference
        The equilibria the rows are measured against.
    repeat : int
        Timed repeats per row.
    machine : dict
        Platform, CPU count and package versions.
    total_time_s : float
        Wall time of the whole comparison.
    timing, gains : str
        What ``wall_time_s`` and the two deviation gains mean.
    game : str or None
        The game's name, for the header.
    options : dict
        The comparison's settings (methods, backends, starts, seed).
    """

    rows: tuple[CompareRow, ...]
    reference: Reference
    repeat: int
    machine: dict[str, Any]
    total_time_s: float
    timing: str = _TIMING
    gains: str = _GAINS
    game: str | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def row(self, method: str, sigma: str = "exact", truncation: int | None = None) -> CompareRow:
        """The row of ``method`` on a backend.

        Parameters
        ----------
        method : str
            One of :data:`COMPARE_METHODS`.
        sigma : str
            The row's backend.
        truncation : int, optional
            Its ``t_p``.

        Returns
        -------
        CompareRow

        Raises
        ------
        KeyError
            The comparison has no such row.
        """
        for r in self.rows:
            if r.method == method and r.sigma == sigma and r.truncation == truncation:
                return r
        raise KeyError(f"no row for {method} on {backend_spec(sigma, truncation)}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form.

        ``{"game", "reference": {method, sigma, truncation, equilibria: [[p, q], ...],
        certified, message, starts}, "repeat", "timing", "gains", "machine",
        "total_time_s", "options", "rows": [row, ...]}`` where every row has
        ``method, sigma, truncation, p, q, error, deviation_gain,
        deviation_gain_exact, wall_time_s, times_s, setup_time_s, nit, nfev,
        ngev, success, certified, n_found, truncation_bound, notes``.
        Non-finite numbers are left as floats here; the command line's JSON
        output turns them into ``null``.

        Returns
        -------
        dict
        """
        return {
            "game": self.game,
            "reference": self.reference.to_dict(),
            "repeat": self.repeat,
            "timing": self.timing,
            "gains": self.gains,
            "machine": dict(self.machine),
            "total_time_s": self.total_time_s,
            "options": dict(self.options),
            "rows": [r.to_dict() for r in self.rows],
        }

    def note_marks(self) -> tuple[list[str], list[str]]:
        """The note column of the table and the notes it refers to.

        A row's notes (joined by ``"; "``) get a number; rows with the same
        notes (``pgd`` on every backend) share it.

        Returns
        -------
        marks : list of str
            One per row, in the order of :attr:`rows`: ``"[k]"``, or ``""``
            for a row without notes.
        notes : list of str
            ``"[k] text"`` for each number, in order.
        """
        numbers: dict[str, int] = {}
        marks = []
        for r in self.rows:
            text = "; ".join(r.notes)
            marks.append(f"[{numbers.setdefault(text, len(numbers) + 1)}]" if text else "")
        return marks, [f"[{k}] {text}" for text, k in numbers.items()]

    def format(self) -> str:
        """The rows as a fixed-width text table, with the reference and the notes.

        Returns
        -------
        str
        """
        ref = self.reference
        lines = []
        if self.game:
            lines.append(f"game: {self.game}")
        eqs = ", ".join(f"(p, q) = ({p:.10f}, {q:.10f})" for p, q in ref.equilibria) or "none"
        lines.append(
            f"reference: {ref.method} on {backend_spec(ref.sigma, ref.truncation)} Sigma, "
            f"{'certified' if ref.certified else 'NOT certified'}: {eqs}"
        )
        lines.append(f"time: {self.timing}; {self.repeat} timed repeat(s)")
        lines.append(f"gains: {self.gains}")
        head = (
            f"{'method':<11} {'Sigma':<13} {'p':>12} {'q':>12} {'error':>8} {'gain':>8} {'gain(ex)':>8} "
            f"{'time[s]':>8} {'setup[s]':>8} {'nit':>6} {'nfev':>6} {'ngev':>6} {'ok':>3} {'cert':>4}  note"
        )
        lines.append(head)
        lines.append("-" * len(head))
        marks, notes = self.note_marks()
        for r, mark in zip(self.rows, marks):
            lines.append(
                f"{r.method:<11} {r.backend:<13} {_fx(r.p):>12} {_fx(r.q):>12} {_fe(r.error):>8} "
                f"{_fe(r.deviation_gain):>8} {_fe(r.deviation_gain_exact):>8} {_fe(r.wall_time_s):>8} "
                f"{_fe(r.setup_time_s):>8} {_fi(r.nit):>6} {_fi(r.nfev):>6} {_fi(r.ngev):>6} "
                f"{'yes' if r.success else 'no':>3} {'yes' if r.certified else 'no':>4}  {mark}".rstrip()
            )
        if notes:
            lines.append("notes:")
            lines.extend(f"  {note}" for note in notes)
        cpu = self.machine.get("cpu_count")
        lines.append(
            f"total wall time {self.total_time_s:.1f} s on {self.machine.get('platform')} "
            f"({cpu} CPU{'s' if cpu != 1 else ''}), Python {self.machine.get('python')}"
        )
        return "\n".join(lines)

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows as CSV (one line per row; notes joined by ``"; "``).

        Parameters
        ----------
        path : str or os.PathLike
            The file (its directory must exist).

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        OutputError
            The file cannot be written (the message names the path).
        """
        path = check_output_path(path, "CSV file")
        try:
            with open(path, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(_CSV_COLUMNS)
                for r in self.rows:
                    d = r.to_dict()
                    d["notes"] = "; ".join(r.notes)
                    w.writerow(["" if d[k] is None else d[k] for k in _CSV_COLUMNS])
        except OSError as exc:
            raise OutputError(f"cannot write the CSV file {str(path)!r}: {exc.strerror or exc}") from None
        return path


def _fx(x: float) -> str:
    return f"{x:.10f}" if math.isfinite(x) else "-"


def _fe(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if x == 0:
        return "0"
    # An infinite gain is a player without best response (its objective improves
    # without bound towards the edge of D): said in words, not as a number.
    return f"{x:.1e}" if math.isfinite(x) else ("unbnd" if x > 0 else "-unbnd")


def _fi(x: int | None) -> str:
    return "-" if x is None else str(x)


def backend_spec(sigma: str, truncation: int | None) -> str:
    """``"exact"`` or ``"truncated:25"``: a backend as ``--backends`` names it (:func:`~nash.compare.parse_backend` reads it).

    Parameters
    ----------
    sigma : str
        The backend's name.
    truncation : int or None
        Its ``t_p``.

    Returns
    -------
    str
    """
    return sigma if truncation is None else f"{sigma}:{truncation}"


@dataclass(frozen=True)
class Outcome:
    """What one untimed run produced, before it is measured against the reference.

    Attributes
    ----------
    points : tuple of (float, float)
        Every distinct point the method returned.
    certificates : tuple of Certificate or None
        Their certificates on the row's backend (``None`` where not computed).
    success : bool
        The method's own verdict.
    setup_time_s : float
        Build time in the untimed run.
    nit, nfev, ngev : int or None
        Iterations and evaluations (``None`` where the solver does not report them).
    notes : tuple of str
        Notes for the table.
    """

    points: tuple[tuple[float, float], ...]
    certificates: tuple[Certificate | None, ...]
    success: bool
    setup_time_s: float
    nit: int | None
    nfev: int | None
    ngev: int | None
    notes: tuple[str, ...]
