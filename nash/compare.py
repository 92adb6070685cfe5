"""Solver comparison: every equilibrium method on every Σ∞ backend, side by side.

Each row is one method on one backend.  The methods:

``"mcp"``, ``"mcp-newton"``, ``"iterative"``, ``"exhaustive"``, ``"pgd"``
    The package's own, through :func:`nash.solve` (exhaustive on its default
    grid, pgd with the paper's settings and seeded random starts).
``"scipy-br"``
    An outside reference that shares only the cost graphs: best-response
    iteration in which every best response is scipy's bounded scalar
    minimiser ``minimize_scalar(method="bounded")`` on the player's
    admissible interval(s) for the fixed opponent,

        p ← argmin_p J1(p, q),    q ← argmax_q J2(p, q),

    until both move less than ``1e-10``.  The costs are the CasADi Functions
    of :func:`model.cost_model` evaluated as plain numbers.  It starts from
    the first of the reference's screened start points.
``"nashopt"``
    NashOpt (PyPI ``nashopt``, optional extra ``peers``): its general Nash
    solver ``GNEP.solve`` (Fischer–Burmeister KKT system, scipy ``root``) on
    the same game, with the objectives written in ``jax.numpy`` and the exact
    Σ∞ as a dense solve of the vech system ``(I − diag(vech M) T) vech Σ =
    vech(M ∘ W)`` (see :func:`model.covariance.stein_reduced`).  It runs on the
    exact backend only (one row), from the reference's screened start points
    in turn until one converges.  When it cannot be imported its row is
    present with ``success = False`` and a note saying how to install it.

Backends: ``exact`` and ``truncated`` with ``t_p ∈ {25, 100, 400}``.

Reference
    The certified equilibria of ``solve(game, "mcp", "exact")``.  A row's
    ``error`` is the max-norm distance of its point to the nearest reference
    equilibrium; when a method returns several points, the one nearest the
    reference is shown (and counted in ``n_found``).

Accuracy
    ``deviation_gain`` is ``max(g1, g2)`` from :func:`nash.certify` on the
    row's own backend (how good an equilibrium the point is of the game the
    method was given); ``deviation_gain_exact`` is the same on the exact
    backend (how good it is for the true game — the fair measure across
    backends).  They coincide on exact rows.

Timing
    Every method is run once untimed (it builds and caches graphs, solvers and,
    for NashOpt, the JAX compilation, and its answer is the one certified),
    then ``repeat`` times timed.  ``wall_time_s`` is the median of the timed
    runs of the method itself: building graphs/solvers/JIT is excluded (it is
    ``setup_time_s`` of the untimed run; graphs are shared, so only the first
    method on a backend pays it) and certification is excluded.  For the
    :func:`nash.solve` methods this is ``SolveResult.solve_time_s``; for
    NashOpt it is its own ``elapsed_time − jax_jit_time`` (it re-compiles on
    every call).
"""

from __future__ import annotations

import csv
import importlib
import importlib.metadata
import math
import os
import platform
import statistics
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from model import (
    DEFAULT_TRUNCATION,
    CcgameError,
    Game,
    InadmissibleError,
    OptionError,
    admissible_intervals,
    cost_model,
    make_sigma_backend,
    spectral_radius,
)
from model.covariance import stein_reduced

from .certificate import Certificate, certify
from .equilibrium import METHODS, SolveResult, solve

__all__ = [
    "COMPARE_METHODS",
    "DEFAULT_BACKENDS",
    "DEFAULT_REPEAT",
    "CompareResult",
    "CompareRow",
    "OutputError",
    "Reference",
    "check_output_path",
    "compare",
    "parse_backend",
    "save_figure",
]

#: Every method a comparison knows, in table order.
COMPARE_METHODS: tuple[str, ...] = (*METHODS, "scipy-br", "nashopt")
#: (sigma, truncation) of every backend compared by default.
DEFAULT_BACKENDS: tuple[tuple[str, int | None], ...] = (
    ("exact", None), ("truncated", 25), ("truncated", 100), ("truncated", 400),
)
#: Timed repeats per row.  With 3, the full default table of the scalar example
#: takes about 20 s on a 2-core machine (NashOpt's JAX compilation included).
DEFAULT_REPEAT = 3

#: scipy-br stops when both best responses move less than this.
SCIPY_BR_TOL = 1e-10
#: scipy-br's cap on rounds of best responses.
SCIPY_BR_MAX_ITER = 200
#: ``xatol`` of the bounded minimiser, below SCIPY_BR_TOL so that the stopping
#: rule, not the minimiser, limits the iteration.
SCIPY_XATOL = 1e-12
#: NashOpt's answer counts as converged when its KKT residual norm is below this
#: (NashOpt itself warns only above 1e-4).
NASHOPT_RESIDUAL_TOL = 1e-8
#: Errors below this (zero for the reference's own row) are drawn at it on log axes.
ERROR_FLOOR = 1e-16
NASHOPT_SKIP_NOTE = "skipped: nashopt not installed (pip install -e '.[peers]')"


class OutputError(CcgameError):
    """A results file (CSV table, plot) cannot be written."""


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

    @property
    def backend(self) -> str:
        """``"exact"`` or ``"truncated:t_p"``."""
        return _backend_label(self.sigma, self.truncation)

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method, "sigma": self.sigma, "truncation": self.truncation,
            "p": self.p, "q": self.q, "error": self.error, "deviation_gain": self.deviation_gain,
            "deviation_gain_exact": self.deviation_gain_exact, "wall_time_s": self.wall_time_s,
            "times_s": list(self.times_s), "setup_time_s": self.setup_time_s, "nit": self.nit,
            "nfev": self.nfev, "ngev": self.ngev, "success": self.success, "certified": self.certified,
            "n_found": self.n_found, "truncation_bound": self.truncation_bound, "notes": list(self.notes),
        }


@dataclass(frozen=True)
class Reference:
    """The equilibria every row is measured against."""

    method: str
    sigma: str
    truncation: int | None
    equilibria: tuple[tuple[float, float], ...]
    certified: bool
    message: str
    starts: tuple[tuple[float, float], ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method, "sigma": self.sigma, "truncation": self.truncation,
            "equilibria": [list(e) for e in self.equilibria], "certified": self.certified,
            "message": self.message, "starts": [list(s) for s in self.starts],
        }


_TIMING = ("median of the timed repeats after one untimed warm-up run; the method's own run time, "
           "excluding graph/solver/JIT build (setup_time_s) and certification")
_GAINS = ("deviation_gain: max(g1, g2) of nash.certify on the row's own backend; "
          "deviation_gain_exact: the same on the exact backend")

_CSV_COLUMNS = ("method", "sigma", "truncation", "p", "q", "error", "deviation_gain", "deviation_gain_exact",
                "wall_time_s", "setup_time_s", "nit", "nfev", "ngev", "success", "certified", "n_found",
                "truncation_bound", "notes")


@dataclass(frozen=True)
class CompareResult:
    """A whole comparison.

    Attributes
    ----------
    rows : tuple of CompareRow
        Method-major, in the order of ``methods`` and ``backends``.
    reference : Reference
    repeat : int
        Timed repeats per row.
    machine : dict
        Platform, CPU count and package versions.
    total_time_s : float
        Wall time of the whole comparison.
    timing, gains : str
        What ``wall_time_s`` and the two deviation gains mean.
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
        """The row of ``method`` on a backend; :class:`KeyError` if absent."""
        for r in self.rows:
            if r.method == method and r.sigma == sigma and r.truncation == truncation:
                return r
        raise KeyError(f"no row for {method} on {_backend_label(sigma, truncation)}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form.

        ``{"game", "reference": {method, sigma, truncation, equilibria: [[p, q], ...],
        certified, message, starts}, "repeat", "timing", "gains", "machine",
        "total_time_s", "options", "rows": [row, ...]}`` where every row has
        ``method, sigma, truncation, p, q, error, deviation_gain,
        deviation_gain_exact, wall_time_s, times_s, setup_time_s, nit, nfev,
        ngev, success, certified, n_found, truncation_bound, notes``.
        Non-finite numbers are left as floats here; :func:`nash._cliutil.jsonable`
        turns them into ``null``.
        """
        return {
            "game": self.game, "reference": self.reference.to_dict(), "repeat": self.repeat,
            "timing": self.timing, "gains": self.gains, "machine": dict(self.machine),
            "total_time_s": self.total_time_s, "options": dict(self.options),
            "rows": [r.to_dict() for r in self.rows],
        }

    def table(self) -> str:
        """The rows as a fixed-width text table, with the reference and the notes."""
        ref = self.reference
        lines = []
        if self.game:
            lines.append(f"game: {self.game}")
        eqs = ", ".join(f"(p, q) = ({p:.10f}, {q:.10f})" for p, q in ref.equilibria) or "none"
        lines.append(f"reference: {ref.method} on {_backend_label(ref.sigma, ref.truncation)} Sigma, "
                     f"{'certified' if ref.certified else 'NOT certified'}: {eqs}")
        lines.append(f"time: {self.timing}; {self.repeat} timed repeat(s)")
        lines.append(f"gains: {self.gains}")
        head = (f"{'method':<11} {'Sigma':<13} {'p':>12} {'q':>12} {'error':>8} {'gain':>8} {'gain(ex)':>8} "
                f"{'time[s]':>8} {'setup[s]':>8} {'nit':>6} {'nfev':>6} {'ngev':>6} {'ok':>3} {'cert':>4}  note")
        lines.append(head)
        lines.append("-" * len(head))
        notes: dict[str, int] = {}   # identical notes (pgd on every backend) share a number
        for r in self.rows:
            mark = ""
            if r.notes:
                text = "; ".join(r.notes)
                mark = f"[{notes.setdefault(text, len(notes) + 1)}]"
            lines.append(
                f"{r.method:<11} {r.backend:<13} {_fx(r.p):>12} {_fx(r.q):>12} {_fe(r.error):>8} "
                f"{_fe(r.deviation_gain):>8} {_fe(r.deviation_gain_exact):>8} {_fe(r.wall_time_s):>8} "
                f"{_fe(r.setup_time_s):>8} {_fi(r.nit):>6} {_fi(r.nfev):>6} {_fi(r.ngev):>6} "
                f"{'yes' if r.success else 'no':>3} {'yes' if r.certified else 'no':>4}  {mark}".rstrip()
            )
        if notes:
            lines.append("notes:")
            lines.extend(f"  [{k}] {text}" for text, k in notes.items())
        cpu = self.machine.get("cpu_count")
        lines.append(f"total wall time {self.total_time_s:.1f} s on {self.machine.get('platform')} "
                     f"({cpu} CPU{'s' if cpu != 1 else ''}), Python {self.machine.get('python')}")
        return "\n".join(lines)

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows as CSV (one line per row; notes joined by ``"; "``).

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

    def draw(self, ax: Any, floor: float = ERROR_FLOOR) -> list[str]:
        """Draw accuracy against time on the matplotlib Axes ``ax``.

        ``error`` (log) over median ``wall_time_s`` (log), one labelled marker
        per row: colour by method, marker by backend, hollow when the point is
        not certified.  An error below ``floor`` (zero for the reference's own
        row) is drawn at ``floor``.

        Returns
        -------
        list of str
            The rows left out (no point, no error or no time), as labels.
        """
        markers: dict[str, str] = {}
        colours = {m: f"C{k}" for k, m in enumerate(COMPARE_METHODS)}
        used: dict[str, str] = {}
        left_out = []
        for r in self.rows:
            if not (math.isfinite(r.error) and math.isfinite(r.wall_time_s) and r.wall_time_s > 0):
                left_out.append(f"{r.method} ({r.backend})")
                continue
            mk = markers.setdefault(r.backend, "osD^vP*X"[len(markers) % 8])
            colour = used.setdefault(r.method, colours.get(r.method, "k"))
            y = max(r.error, floor)
            ax.scatter(r.wall_time_s, y, marker=mk, s=45, edgecolors=colour,
                       facecolors=colour if r.certified else "none")
            short = "ex" if r.truncation is None else str(r.truncation)
            ax.annotate(f"{r.method}/{short}", (r.wall_time_s, y), textcoords="offset points",
                        xytext=(4, 3), fontsize=6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"median wall time over {self.repeat} repeat(s) [s] (build excluded)")
        ax.set_ylabel(f"error: max-norm distance to the reference (floor {floor:g})")
        title = "accuracy against time"
        if self.game:
            title += f": {Path(self.game).name}"
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], ls="", marker="o", color=c, label=m) for m, c in used.items()]
        handles += [Line2D([], [], ls="", marker=mk, color="k", label=f"{b} ({'ex' if b == 'exact' else b[10:]})")
                    for b, mk in markers.items()]
        if handles:
            ax.legend(handles=handles, title="method / Sigma (label)\nhollow: not certified", fontsize=6,
                      title_fontsize=6, loc="best", ncols=2)
        return left_out

    def plot(self, path: str | os.PathLike) -> Path:
        """Write :meth:`draw`'s figure to ``path`` (format from the suffix, default PNG).

        Drawn on an Agg canvas without pyplot, so no window ever opens.

        Raises
        ------
        OutputError
            Unsupported file type or the file cannot be written (the message
            names the path).
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        path = check_output_path(path, "plot file", plot=True)
        fig = Figure(figsize=(9.0, 6.0), layout="constrained")
        FigureCanvasAgg(fig)
        left_out = self.draw(fig.add_subplot())
        if left_out:
            fig.text(0.01, 0.005, "not shown (no point or no time): " + ", ".join(left_out), fontsize=7)
        save_figure(fig, path)
        return path


def save_figure(fig: Any, path: str | os.PathLike) -> None:
    """``fig.savefig(path)``, with failures as :class:`OutputError` naming the path."""
    try:
        fig.savefig(path)
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise OutputError(f"cannot write the plot file {str(path)!r}: {reason}") from None


def _fx(x: float) -> str:
    return f"{x:.10f}" if math.isfinite(x) else "-"


def _fe(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if x == 0:
        return "0"
    return f"{x:.1e}" if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def _fi(x: int | None) -> str:
    return "-" if x is None else str(x)


# --------------------------------------------------------------------------- inputs


def _backend_label(sigma: str, truncation: int | None) -> str:
    return sigma if truncation is None else f"{sigma}:{truncation}"


def parse_backend(spec: Any) -> tuple[str, int | None]:
    """A backend as ``(sigma, truncation)`` from ``"exact"``, ``"truncated"``,
    ``"truncated:25"`` or a pair ``("truncated", 25)``.

    Raises
    ------
    OptionError
        Unknown backend or a bad ``t_p`` (the message lists the valid forms).
    """
    if isinstance(spec, str):
        name, sep, tail = spec.strip().partition(":")
        if sep:
            try:
                truncation: Any = int(tail)
            except ValueError:
                raise OptionError(
                    f"backend must be 'exact', 'truncated' or 'truncated:T' with an integer T >= 1, got {spec!r}"
                ) from None
        else:
            truncation = None
        sigma = name
    else:
        try:
            sigma, truncation = spec
        except (TypeError, ValueError):
            raise OptionError(f"backend must be a name or a (sigma, truncation) pair, got {spec!r}") from None
    if not isinstance(sigma, str):
        raise OptionError(f"backend must be 'exact' or 'truncated', got {sigma!r}")
    backend = make_sigma_backend(sigma, truncation)
    if backend.name == "truncated":
        return "truncated", int(backend.truncation if backend.truncation is not None else DEFAULT_TRUNCATION)
    return backend.name, None


def _check_methods(methods: Any) -> tuple[str, ...]:
    if methods is None:
        return COMPARE_METHODS
    if isinstance(methods, str):
        methods = [m for m in methods.split(",") if m.strip()]
    try:
        names = [m.strip() if isinstance(m, str) else m for m in methods]
    except TypeError:
        raise OptionError(f"methods must be a list of names from {list(COMPARE_METHODS)}, got {methods!r}") from None
    bad = [m for m in names if m not in COMPARE_METHODS]
    if bad:
        raise OptionError(f"unknown method(s) {bad}: methods must be among {list(COMPARE_METHODS)}")
    if not names:
        raise OptionError(f"methods must name at least one of {list(COMPARE_METHODS)}")
    return tuple(dict.fromkeys(names))


def check_output_path(path: str | os.PathLike, what: str, plot: bool = False) -> Path:
    """Return ``path`` if a file can be written there, else raise :class:`OutputError`.

    Checked before a comparison runs, so that a typo in an output path does
    not cost the whole run.  A plot's suffix must be a format matplotlib's Agg
    canvas writes.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"cannot write the {what} {str(p)!r}: it is a directory")
    if not parent.is_dir():
        why = "is not a directory" if parent.exists() or any(a.is_file() for a in parent.parents) else "does not exist"
        raise OutputError(f"cannot write the {what} {str(p)!r}: {str(parent)!r} {why}")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"cannot write the {what} {str(p)!r}: directory {str(parent)!r} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"cannot write the {what} {str(p)!r}: the file is not writable")
    if plot and p.suffix:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        formats = FigureCanvasAgg(Figure()).get_supported_filetypes()
        if p.suffix[1:].lower() not in formats:
            raise OutputError(f"cannot write the {what} {str(p)!r}: unsupported format {p.suffix!r} "
                              f"(one of {sorted(formats)})")
    return p


def _machine() -> dict[str, Any]:
    def version(dist: str) -> str | None:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    return {
        "platform": platform.platform(), "machine": platform.machine(), "processor": platform.processor(),
        "cpu_count": os.cpu_count(), "python": platform.python_version(),
        **{name: version(name) for name in ("casadi", "numpy", "scipy", "nashopt", "jax")},
    }


# --------------------------------------------------------------------------- rows


@dataclass(frozen=True)
class _Outcome:
    """What one untimed run produced, before it is measured against the reference."""

    points: tuple[tuple[float, float], ...]
    certificates: tuple[Certificate | None, ...]
    success: bool
    setup_time_s: float
    nit: int | None
    nfev: int | None
    ngev: int | None
    notes: tuple[str, ...]


def _nearest(points, reference) -> tuple[int | None, float]:
    """Index of the point nearest any reference equilibrium, and that distance."""
    best, dist = None, math.nan
    for k, (p, q) in enumerate(points):
        for rp, rq in reference:
            d = max(abs(p - rp), abs(q - rq))
            if best is None or d < dist:
                best, dist = k, d
    if best is None and points:
        best = 0
    return best, dist


def _max_gain(cert: Certificate | None) -> float:
    if cert is None:
        return math.nan
    g = cert.deviation_gain
    if any(math.isnan(x) for x in g):
        return math.nan
    return float(max(g))


def _row(game: Game, method: str, sigma: str, truncation: int | None, outcome: _Outcome,
         times: list[float], reference: Reference) -> CompareRow:
    ref_pts = reference.equilibria if reference.certified else ()
    k, error = _nearest(outcome.points, ref_pts)
    notes = list(outcome.notes)
    if k is None:
        p = q = math.nan
        cert = None
    else:
        p, q = outcome.points[k]
        cert = outcome.certificates[k]
        if cert is None:
            cert = certify(game, p, q, sigma, truncation)
    if sigma == "exact" or cert is None:
        gain_exact = _max_gain(cert)
    else:
        gain_exact = _max_gain(certify(game, p, q, "exact"))
    if len(outcome.points) > 1:
        dists = [max(abs(a - rp), abs(b - rq)) for a, b in outcome.points for rp, rq in ref_pts]
        far = f"; the farthest is {max(dists):.1e} from the reference" if dists else ""
        notes.append(f"{len(outcome.points)} distinct points, the nearest to the reference shown{far}")
    return CompareRow(
        method=method, sigma=sigma, truncation=truncation, p=float(p), q=float(q), error=float(error),
        deviation_gain=_max_gain(cert), deviation_gain_exact=gain_exact,
        wall_time_s=float(statistics.median(times)) if times else math.nan, times_s=tuple(times),
        setup_time_s=outcome.setup_time_s, nit=outcome.nit, nfev=outcome.nfev, ngev=outcome.ngev,
        success=outcome.success, certified=bool(cert is not None and cert.certified),
        n_found=len(outcome.points), truncation_bound=None if cert is None else cert.truncation_bound,
        notes=tuple(notes),
    )


def _solve_outcome(res: SolveResult) -> _Outcome:
    notes = []
    if res.method == "pgd":
        notes.append("approximate by construction (Alg. 1 stops once eta*|gradient| <= kappa)")
    if not res.success:
        notes.append(res.message)
    return _Outcome(
        points=tuple((e.p, e.q) for e in res.equilibria), certificates=tuple(e.certificate for e in res.equilibria),
        success=res.success, setup_time_s=res.setup_time_s, nit=res.nit, nfev=res.nfev, ngev=res.ngev,
        notes=tuple(notes),
    )


def _solve_row(game, method, sigma, truncation, repeat, seed, reference, warm: SolveResult | None):
    if warm is None:
        warm = solve(game, method, sigma, truncation, seed=seed)
    times = [solve(game, method, sigma, truncation, seed=seed, certify_results=False).solve_time_s
             for _ in range(repeat)]
    return _row(game, method, sigma, truncation, _solve_outcome(warm), times, reference)


# ----------------------------------------------------------------- scipy-br


@dataclass(frozen=True)
class _ScipyRun:
    p: float
    q: float
    success: bool
    message: str
    nit: int
    nfev: int
    rounds: int
    time_s: float


def _scipy_best_response(cm, player: int, y: float, centre: float) -> tuple[float, int, int, str | None]:
    """Global minimiser of the player's objective over its admissible interval(s).

    Returns ``(x, nit, nfev, failure)``.  Brent's tolerance has a relative
    part ``sqrt(eps)·|x|`` (about 1e-8 here); minimising over the offset
    ``u = x − centre`` from the previous iterate removes it, so successive
    answers settle to the 1e-10 stopping rule.  The bounded method never
    evaluates the ends, so an end of ``[0, 1]`` is taken when it is no worse.
    """
    em = cm.error_model
    other = "q" if player == 1 else "p"
    intervals = admissible_intervals(em, player, y)
    if not intervals:
        raise InadmissibleError(f"no admissible probability of player {player} against {other} = {y:g}")

    def f(x: float) -> float:
        return float(cm.J1(x, y)) if player == 1 else -float(cm.J2(y, x))

    nit = nfev = 0
    best: tuple[float, float, tuple[float, float]] | None = None
    for lo, hi in intervals:
        if not hi > lo:
            cand = (lo, f(lo), (lo, hi))
            nfev += 1
        else:
            c = min(hi, max(lo, centre))
            r = minimize_scalar(lambda u, c=c: f(c + u), bounds=(lo - c, hi - c), method="bounded",
                                options={"xatol": SCIPY_XATOL, "maxiter": 500})
            nit, nfev = nit + int(r.nit), nfev + int(r.nfev)
            if not r.success:
                continue
            x, fx = c + float(r.x), float(r.fun)
            for end in (lo, hi):
                if end in (0.0, 1.0) and abs(x - end) <= 1e-8:
                    fe = f(end)
                    nfev += 1
                    if fe <= fx:
                        x, fx = end, fe
            cand = (x, fx, (lo, hi))
        if best is None or cand[1] < best[1]:
            best = cand
    if best is None:
        return math.nan, nit, nfev, "the bounded minimiser failed on every admissible interval"
    x, _, (lo, hi) = best
    edge_tol = 1e-6 * max(hi - lo, 1e-12)
    for end in (lo, hi):
        if end not in (0.0, 1.0) and abs(x - end) <= edge_tol:
            return x, nit, nfev, (f"no best response of player {player} against {other} = {y:.10g}: the "
                                  f"objective improves up to the edge {end:.10g} of the admissible set")
    return x, nit, nfev, None


def _scipy_br(cm, start: tuple[float, float], tol: float = SCIPY_BR_TOL,
              max_iter: int = SCIPY_BR_MAX_ITER) -> _ScipyRun:
    t0 = time.perf_counter()
    p, q = start
    nit = nfev = 0
    message, success, k = f"best responses still moving after {max_iter} rounds", False, 0
    try:
        for k in range(1, max_iter + 1):
            p_new, a, b, fail = _scipy_best_response(cm, 1, q, p)
            nit, nfev = nit + a, nfev + b
            if fail:
                message = f"round {k}: {fail}"
                p = p_new if math.isfinite(p_new) else p
                break
            q_new, a, b, fail = _scipy_best_response(cm, 2, p_new, q)
            nit, nfev = nit + a, nfev + b
            if fail:
                message = f"round {k}: {fail}"
                p = p_new
                q = q_new if math.isfinite(q_new) else q
                break
            moved = max(abs(p_new - p), abs(q_new - q))
            p, q = p_new, q_new
            if moved < tol:
                success = True
                message = f"both best responses moved < {tol:g} in round {k}"
                break
    except InadmissibleError as exc:
        message = f"round {k}: {exc}"
    return _ScipyRun(float(p), float(q), success, message, nit, nfev, k, time.perf_counter() - t0)


def _scipy_row(game, sigma, truncation, repeat, reference, start):
    t0 = time.perf_counter()
    cm = cost_model(game, sigma, truncation)
    setup = time.perf_counter() - t0
    warm = _scipy_br(cm, start)
    times = [_scipy_br(cm, start).time_s for _ in range(repeat)]
    admissible = math.isfinite(warm.p) and math.isfinite(warm.q) and spectral_radius(
        cm.error_model, warm.p, warm.q) < 1.0
    notes = [f"{warm.message} (from the reference's first screened start ({start[0]:.4g}, {start[1]:.4g}))"]
    outcome = _Outcome(
        points=((warm.p, warm.q),) if admissible else (), certificates=(None,) if admissible else (),
        success=warm.success and admissible, setup_time_s=setup, nit=warm.nit, nfev=warm.nfev, ngev=0,
        notes=tuple(notes),
    )
    return _row(game, "scipy-br", sigma, truncation, outcome, times, reference)


# ----------------------------------------------------------------- NashOpt


def _import_nashopt() -> tuple[Any | None, str | None]:
    """NashOpt's module, or ``None`` and the reason it cannot be used."""
    try:
        return importlib.import_module("nashopt"), None
    except ModuleNotFoundError as exc:
        if exc.name == "nashopt":
            return None, NASHOPT_SKIP_NOTE
        return None, (f"skipped: nashopt is installed but cannot be imported ({exc}); "
                      "pip install -e '.[peers]'")
    except ImportError as exc:
        return None, f"skipped: nashopt cannot be imported ({exc}); pip install -e '.[peers]'"


def _jax_objectives(game: Game):
    """Both players' objectives to minimise, ``(J1, −J2)`` of ``x = [p, q]``, in jax.numpy.

    Σ∞ is the exact steady state: the vech system
    ``(I − diag(vech M(p, q)) T) vech Σ = vech M ∘ vech W`` solved densely,
    and ``tr(Λ̃ Σ)`` is a weighted sum of the vech entries (off-diagonal ones
    count twice).
    """
    import jax
    import jax.numpy as jnp

    # The costs need float64; NashOpt switches it on at import, this makes it explicit.
    jax.config.update("jax_enable_x64", True)
    em = cost_model(game).error_model
    n, N = em.n, 2 * em.n
    rows, cols = np.tril_indices(N)
    T = jnp.asarray(stein_reduced(em.Phi))
    w = jnp.asarray(em.W[rows, cols])
    L = em.Lambda_tilde
    weights = jnp.asarray(np.where(rows == cols, L[rows, cols], L[rows, cols] + L[cols, rows]))
    in_p = jnp.asarray(((rows < n) & (cols < n)).astype(float))
    in_q = jnp.asarray(((rows >= n) & (cols >= n)).astype(float))
    in_pq = 1.0 - in_p - in_q
    eye = jnp.eye(len(rows))
    base, c = float(em.J_tilde_star), float(game.cost_scale)
    l11, l12, l21, l22 = (float(v) for v in (game.lambda11, game.lambda12, game.lambda21, game.lambda22))

    def common(x):
        m = in_p * x[0] + in_q * x[1] + in_pq * x[0] * x[1]
        v = jnp.linalg.solve(eye - m[:, None] * T, m * w)
        return base + weights @ v

    def f1(x):
        return common(x) + c * (l11 * (1 - x[0]) + l12 * (1 - x[1]))

    def f2(x):
        return -(common(x) - c * (l21 * (1 - x[0]) + l22 * (1 - x[1])))

    return f1, f2


@dataclass(frozen=True)
class _NashOptRun:
    p: float
    q: float
    success: bool
    message: str
    nfev: int
    tried: int
    time_s: float
    jit_s: float


def _nashopt_run(gnep, em, starts) -> _NashOptRun:
    """NashOpt from each start in turn until one converges to an admissible point."""
    solve_s = jit_s = 0.0
    nfev = tried = 0
    p = q = math.nan
    message = "no start given"
    for s in starts:
        tried += 1
        try:
            sol = gnep.solve(x0=np.array(s, dtype=float), verbose=0)
        except (RuntimeError, ValueError, ArithmeticError) as exc:
            message = f"NashOpt raised {type(exc).__name__}: {exc}"
            continue
        st = sol.stats
        jit_s += float(st.jax_jit_time)
        solve_s += float(st.elapsed_time) - float(st.jax_jit_time)
        nfev += int(st.kkt_evals)
        x = np.asarray(sol.x, dtype=float)
        res = float(sol.norm_residual)
        p, q = float(x[0]), float(x[1])
        if not (np.all(np.isfinite(x)) and res <= NASHOPT_RESIDUAL_TOL):
            message = f"KKT residual {res:.2e} > {NASHOPT_RESIDUAL_TOL:g} at ({p:.6g}, {q:.6g})"
            continue
        if np.any(x < -1e-9) or np.any(x > 1 + 1e-9):
            message = f"converged outside [0, 1]^2 at ({p:.6g}, {q:.6g})"
            continue
        p, q = (float(v) for v in np.clip(x, 0.0, 1.0))
        rho = spectral_radius(em, p, q)
        if not rho < 1.0:
            message = f"converged outside the admissible set (rho = {rho:.6g}) at ({p:.6g}, {q:.6g})"
            continue
        return _NashOptRun(p, q, True, f"KKT residual {res:.1e} ({st.solver})", nfev, tried, solve_s, jit_s)
    return _NashOptRun(p, q, False, message, nfev, tried, solve_s, jit_s)


def _skipped_row(method: str, note: str) -> CompareRow:
    nan = math.nan
    return CompareRow(method=method, sigma="exact", truncation=None, p=nan, q=nan, error=nan, deviation_gain=nan,
                      deviation_gain_exact=nan, wall_time_s=nan, times_s=(), setup_time_s=nan, nit=None,
                      nfev=None, ngev=None, success=False, certified=False, n_found=0, truncation_bound=None,
                      notes=(note,))


def _nashopt_row(game, repeat, reference) -> CompareRow:
    module, why = _import_nashopt()
    if module is None:
        return _skipped_row("nashopt", why)
    t0 = time.perf_counter()
    try:
        f1, f2 = _jax_objectives(game)
        gnep = module.GNEP([1, 1], f=[f1, f2], lb=np.zeros(2), ub=np.ones(2))
    except (ImportError, AttributeError, TypeError, ValueError) as exc:
        # A NashOpt release with another interface (or no JAX) must not sink the whole table.
        return _skipped_row("nashopt", f"skipped: NashOpt did not accept the game ({type(exc).__name__}: {exc})")
    build = time.perf_counter() - t0
    em = cost_model(game).error_model
    starts = reference.starts or ((0.5, 0.5),)
    warm = _nashopt_run(gnep, em, starts)
    runs = [_nashopt_run(gnep, em, starts) for _ in range(repeat)]
    version = getattr(module, "__version__", None) or _machine().get("nashopt")
    notes = [(f"NashOpt {version} GNEP.solve from the reference's screened starts, {warm.tried} of "
              f"{len(starts)} tried: {warm.message}"),
             f"JAX tracing and compilation on every call ({warm.jit_s:.2f} s here) counted as setup"]
    outcome = _Outcome(
        points=((warm.p, warm.q),) if warm.success else (), certificates=(None,) if warm.success else (),
        success=warm.success, setup_time_s=build + warm.jit_s, nit=None, nfev=warm.nfev, ngev=None,
        notes=tuple(notes),
    )
    return _row(game, "nashopt", "exact", None, outcome, [r.time_s for r in runs], reference)


# --------------------------------------------------------------------------- driver


def compare(
    game: Game,
    repeat: int = DEFAULT_REPEAT,
    methods: Sequence[str] | None = None,
    backends: Sequence[Any] | None = None,
    *,
    seed: int | None = 0,
    game_name: str | None = None,
) -> CompareResult:
    """Run every method on every Σ∞ backend and measure each against the reference.

    Parameters
    ----------
    game : Game
    repeat : int
        Timed repeats per row (default 3), after one untimed warm-up run.
    methods : sequence of str, optional
        Subset of :data:`COMPARE_METHODS` (default all, in that order); a
        comma-separated string is accepted too.
    backends : sequence, optional
        ``"exact"``, ``"truncated:T"`` or ``(sigma, truncation)`` pairs (see
        :func:`parse_backend`); default :data:`DEFAULT_BACKENDS`.  NashOpt
        always runs on the exact backend only.
    seed : int, optional
        Seed of the random starts of ``pgd``.
    game_name : str, optional
        Shown in the table and stored in the result (e.g. the TOML path).

    Returns
    -------
    CompareResult
        ``rows`` method-major; see :meth:`CompareResult.to_dict` for the JSON
        layout.

    Raises
    ------
    OptionError
        Unknown method (the message lists the valid ones), bad backend, or
        ``repeat`` not an integer >= 1.

    Notes
    -----
    The reference is ``solve(game, "mcp", "exact")``.  A row's ``error`` is
    ``min_k max(|p − p*_k|, |q − q*_k|)`` over the reference's certified
    equilibria; when the reference has none the errors are NaN and a warning
    is issued.  Deviation gains are those of :func:`nash.certify`,
    ``g1 = J1(p, q) − min_p' J1(p', q)`` and ``g2 = max_q' J2(p, q') − J2(p, q)``.

    Examples
    --------
    >>> from model import load_game
    >>> res = compare(load_game("examples/scalar.toml"), repeat=1)   # doctest: +SKIP
    >>> print(res.table())                                           # doctest: +SKIP
    """
    t_start = time.perf_counter()
    if isinstance(repeat, bool) or not isinstance(repeat, (int, np.integer)) or repeat < 1:
        raise OptionError(f"repeat must be an integer >= 1, got {repeat!r}")
    repeat = int(repeat)
    names = _check_methods(methods)
    if backends is None:
        chosen = list(DEFAULT_BACKENDS)
    else:
        if isinstance(backends, str):
            backends = [b for b in backends.split(",") if b.strip()]
        chosen = list(dict.fromkeys(parse_backend(b) for b in backends))
        if not chosen:
            raise OptionError("backends must name at least one of 'exact', 'truncated:T'")

    ref_res = solve(game, "mcp", "exact", seed=seed)
    ref = Reference(
        method="mcp", sigma="exact", truncation=None,
        equilibria=tuple((e.p, e.q) for e in ref_res.equilibria if e.certified),
        certified=bool(ref_res.success and ref_res.equilibria and all(e.certified for e in ref_res.equilibria)),
        message=ref_res.message,
        starts=tuple((float(s[0]), float(s[1])) for s in ref_res.options.get("starts", ())),
    )
    if not ref.certified:
        warnings.warn(f"the reference solve(game, 'mcp', 'exact') has no certified equilibrium "
                      f"({ref_res.message}); errors are NaN", RuntimeWarning, stacklevel=2)
    start = ref.starts[0] if ref.starts else (0.5, 0.5)

    rows: list[CompareRow] = []
    for method in names:
        if method == "nashopt":
            rows.append(_nashopt_row(game, repeat, ref))
            continue
        for sigma, truncation in chosen:
            if method == "scipy-br":
                rows.append(_scipy_row(game, sigma, truncation, repeat, ref, start))
            else:
                warm = ref_res if (method, sigma) == ("mcp", "exact") else None
                rows.append(_solve_row(game, method, sigma, truncation, repeat, seed, ref, warm))
    return CompareResult(
        rows=tuple(rows), reference=ref, repeat=repeat, machine=_machine(),
        total_time_s=time.perf_counter() - t_start, game=game_name,
        options={"methods": list(names), "backends": [_backend_label(s, t) for s, t in chosen], "seed": seed},
    )
