"""The comparison runner: every method on every Σ∞ backend, measured against one reference.

Each row is one method on one backend.  The methods:

``"mcp"``, ``"mcp-newton"``, ``"iterative"``, ``"exhaustive"``, ``"pgd"``
    The package's own, through :func:`nash.solve` (exhaustive on its default
    grid, pgd with the paper's settings and seeded random starts).
``"scipy-br"``, ``"nashopt"``
    Outside references (:mod:`nash.compare.peers`).

Backends: ``exact`` and ``truncated`` with ``t_p ∈ {25, 100, 400}``; above
``n = 6`` (where ``sigma="auto"`` takes it) ``structured`` in place of ``exact``.
A backend whose size estimate exceeds its limits is not run: its rows say why.

Reference
    The certified equilibria of ``solve(game, "mcp", "exact")`` (``"structured"``
    above ``n = 6``).  A row's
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

import dataclasses
import importlib
import importlib.metadata
import math
import os
import platform
import statistics
import time
import warnings
from collections.abc import Sequence
from typing import Any

from model import Game, OptionError
from model.sigma import AUTO_EXACT_MAX_N, make_sigma_backend, size_refusal
from model.validation import check_int

from ..certificate import Certificate, certify
from ..equilibrium import SolveResult, solve
from ..equilibrium.registry import DEFAULT_METHOD, method_class
from .peers import nashopt_outcome, scipy_outcome
from .results import (
    COMPARE_METHODS,
    DEFAULT_BACKENDS,
    DEFAULT_REPEAT,
    CompareResult,
    CompareRow,
    Outcome,
    Reference,
    backend_spec,
)

__all__ = ["REFERENCE_METHOD", "compare_backends", "compare_plan", "compare_solvers", "parse_backend"]

#: The method whose certified equilibria every row is measured against: the default one.
REFERENCE_METHOD = DEFAULT_METHOD


def parse_backend(spec: Any) -> tuple[str, int | None]:
    """A backend as ``(sigma, truncation)`` from ``"exact"``, ``"truncated"``,
    ``"truncated:25"`` or a pair ``("truncated", 25)``.

    Parameters
    ----------
    spec : str or (str, int or None)
        The backend as the command line or a caller writes it.

    Returns
    -------
    sigma : str
        The backend's name.
    truncation : int or None
        Its canonical ``t_p`` (400 for a bare ``"truncated"``).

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
    return backend.name, backend.truncation


def _check_methods(methods: Any) -> tuple[str, ...]:
    if methods is None:
        return COMPARE_METHODS
    if isinstance(methods, str):
        methods = [m for m in methods.split(",") if m.strip()]
    try:
        names = [m.strip() if isinstance(m, str) else m for m in methods]
    except TypeError:
        raise OptionError(
            f"methods must be a list of names from {list(COMPARE_METHODS)}, got {methods!r}"
        ) from None
    bad = [m for m in names if m not in COMPARE_METHODS]
    if bad:
        raise OptionError(f"unknown method(s) {bad}: methods must be among {list(COMPARE_METHODS)}")
    if not names:
        raise OptionError(f"methods must name at least one of {list(COMPARE_METHODS)}")
    return tuple(dict.fromkeys(names))


def _machine() -> dict[str, Any]:
    def version(dist: str) -> str | None:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        **{name: version(name) for name in ("casadi", "numpy", "scipy", "nashopt", "jax")},
    }


def _skipped_row(method: str, note: str, sigma: str = "exact", truncation: int | None = None) -> CompareRow:
    nan = math.nan
    return CompareRow(
        method=method,
        sigma=sigma,
        truncation=truncation,
        p=nan,
        q=nan,
        error=nan,
        deviation_gain=nan,
        deviation_gain_exact=nan,
        wall_time_s=nan,
        times_s=(),
        setup_time_s=nan,
        nit=None,
        nfev=None,
        ngev=None,
        success=False,
        certified=False,
        n_found=0,
        truncation_bound=None,
        notes=(note,),
    )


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


def compare_backends(
    n: int, backends: Sequence[Any] | None = None
) -> tuple[str, list[tuple[str, int | None]]]:
    """The reference's backend and the backends compared, for a game of size ``n``.

    The reference runs on ``"exact"`` where ``sigma="auto"`` would not take
    the structured backend (``n ≤ 6``) and exact fits, else on
    ``"structured"`` (exact to its residual too, and the faster one there).
    The default backends (:data:`DEFAULT_BACKENDS`) then have ``"structured"``
    in ``"exact"``'s place; given ``backends`` are kept as given.

    Parameters
    ----------
    n : int
        Dimension of the plant state.
    backends : sequence, optional
        As :func:`compare_solvers` takes them (default :data:`DEFAULT_BACKENDS`).

    Returns
    -------
    reference : str
        ``"exact"`` or ``"structured"``.
    backends : list of (str, int or None)
        The backends compared, without duplicates, in order.

    Raises
    ------
    OptionError
        A bad backend, or none.
    """
    if backends is None:
        chosen = list(DEFAULT_BACKENDS)
    else:
        if isinstance(backends, str):
            backends = [b for b in backends.split(",") if b.strip()]
        chosen = list(dict.fromkeys(parse_backend(b) for b in backends))
        if not chosen:
            raise OptionError("backends must name at least one of 'exact', 'structured', 'truncated:T'")
    exact_serves = n <= AUTO_EXACT_MAX_N and size_refusal("exact", n) is None
    true_sigma = "exact" if exact_serves else "structured"
    if true_sigma != "exact" and backends is None:
        chosen[chosen.index(("exact", None))] = ("structured", None)
    return true_sigma, chosen


def compare_plan(
    n: int, methods: Sequence[str] | str | None = None, backends: Sequence[Any] | str | None = None
) -> list[tuple[str, str | None, int | None, str | None]]:
    """The rows :func:`compare_solvers` runs on a game of size ``n``, in the table's order.

    Parameters
    ----------
    n : int
        Dimension of the plant state.
    methods, backends : optional
        As :func:`compare_solvers` takes them.

    Returns
    -------
    list of (str, str or None, int or None, str or None)
        ``(method, sigma, truncation, refusal)``: ``sigma`` is ``None`` for NashOpt (one row, its
        own dense solve); ``refusal`` says why a backend too large for the game is not run
        (``None`` for a row that runs).

    Raises
    ------
    OptionError
        An unknown method or a bad backend.
    """
    names = _check_methods(methods)
    _, chosen = compare_backends(n, backends)
    too_large = {b: size_refusal(b[0], n, b[1]) for b in chosen}
    rows: list[tuple[str, str | None, int | None, str | None]] = []
    for method in names:
        if method == "nashopt":
            rows.append(("nashopt", None, None, None))
        else:
            rows.extend(
                (method, sigma, truncation, too_large[(sigma, truncation)]) for sigma, truncation in chosen
            )
    return rows


def _row(
    game: Game,
    method: str,
    sigma: str,
    truncation: int | None,
    outcome: Outcome,
    times: list[float],
    reference: Reference,
) -> CompareRow:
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
    if sigma == reference.sigma or cert is None:
        gain_exact = _max_gain(cert)
    else:
        gain_exact = _max_gain(certify(game, p, q, reference.sigma))
    if len(outcome.points) > 1:
        dists = [max(abs(a - rp), abs(b - rq)) for a, b in outcome.points for rp, rq in ref_pts]
        far = f"; the farthest is {max(dists):.1e} from the reference" if dists else ""
        notes.append(f"{len(outcome.points)} distinct points, the nearest to the reference shown{far}")
    return CompareRow(
        method=method,
        sigma=sigma,
        truncation=truncation,
        p=float(p),
        q=float(q),
        error=float(error),
        deviation_gain=_max_gain(cert),
        deviation_gain_exact=gain_exact,
        wall_time_s=float(statistics.median(times)) if times else math.nan,
        times_s=tuple(times),
        setup_time_s=outcome.setup_time_s,
        nit=outcome.nit,
        nfev=outcome.nfev,
        ngev=outcome.ngev,
        success=outcome.success,
        certified=bool(cert is not None and cert.certified),
        n_found=len(outcome.points),
        truncation_bound=None if cert is None else cert.truncation_bound,
        notes=tuple(notes),
    )


def _solve_outcome(res: SolveResult) -> Outcome:
    notes = []
    caveat = method_class(res.method).caveat
    if caveat:
        notes.append(caveat)
    if not res.success:
        notes.append(res.message)
    return Outcome(
        points=tuple((e.p, e.q) for e in res.equilibria),
        certificates=tuple(e.certificate for e in res.equilibria),
        success=res.success,
        setup_time_s=res.setup_time_s,
        nit=res.nit,
        nfev=res.nfev,
        ngev=res.ngev,
        notes=tuple(notes),
    )


def _timed(row: CompareRow, started: float) -> CompareRow:
    """``row`` with :attr:`CompareRow.row_time_s`, the wall time since ``started``."""
    return dataclasses.replace(row, row_time_s=time.perf_counter() - started)


def _solve_row(game, method, sigma, truncation, repeat, seed, reference, warm: SolveResult | None):
    if warm is None:
        warm = solve(game, method, sigma, truncation, seed=seed)
    times = [
        solve(game, method, sigma, truncation, seed=seed, certify_results=False).solve_time_s
        for _ in range(repeat)
    ]
    return _row(game, method, sigma, truncation, _solve_outcome(warm), times, reference)


def compare_solvers(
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
        The game.
    repeat : int
        Timed repeats per row (default 3), after one untimed warm-up run.
    methods : sequence of str, optional
        Subset of :data:`COMPARE_METHODS` (default all, in that order); a
        comma-separated string is accepted too.
    backends : sequence, optional
        ``"exact"``, ``"truncated:T"`` or ``(sigma, truncation)`` pairs (see
        :func:`parse_backend`); default :data:`DEFAULT_BACKENDS` (see
        :func:`compare_backends` above n = 6).  A backend too large for the
        game is not run; its rows say why.  NashOpt runs once, on its own
        dense solve; its points are certified on the reference's backend.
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
    The reference is ``solve(game, "mcp", "exact")`` (``"structured"`` above
    ``n = 6``, see :func:`compare_backends`).  A row's ``error`` is
    ``min_k max(|p − p*_k|, |q − q*_k|)`` over the reference's certified
    equilibria; when the reference has none the errors are NaN and a warning
    is issued.  Deviation gains are those of :func:`nash.certify`,
    ``g1 = J1(p, q) − min_p' J1(p', q)`` and ``g2 = max_q' J2(p, q') − J2(p, q)``.

    Examples
    --------
    >>> from model import load_game
    >>> res = compare_solvers(load_game("examples/scalar.toml"), repeat=1)   # doctest: +SKIP
    >>> print(res.format())                                          # doctest: +SKIP
    """
    t_start = time.perf_counter()
    repeat = check_int("repeat", repeat)
    names = _check_methods(methods)
    true_sigma, chosen = compare_backends(game.n, backends)
    backends = chosen
    ref_res = solve(game, REFERENCE_METHOD, true_sigma, seed=seed)
    ref = Reference(
        method=REFERENCE_METHOD,
        sigma=true_sigma,
        truncation=None,
        equilibria=tuple((e.p, e.q) for e in ref_res.equilibria if e.certified),
        certified=bool(
            ref_res.success and ref_res.equilibria and all(e.certified for e in ref_res.equilibria)
        ),
        message=ref_res.message,
        starts=tuple((float(s[0]), float(s[1])) for s in ref_res.options.get("starts", ())),
    )
    if not ref.certified:
        warnings.warn(
            f"the reference solve(game, 'mcp', {true_sigma!r}) has no certified equilibrium "
            f"({ref_res.message}); errors are NaN",
            RuntimeWarning,
            stacklevel=2,
        )
    start = ref.starts[0] if ref.starts else (0.5, 0.5)

    rows: list[CompareRow] = []
    for method, sigma, truncation, refusal in compare_plan(game.n, names, backends):
        t_row = time.perf_counter()
        if method == "nashopt":
            outcome, times, why = nashopt_outcome(game, repeat, ref)
            # NashOpt solves the dense vech system itself; its points are certified on the reference's backend.
            rows.append(
                _skipped_row("nashopt", why)
                if outcome is None
                else _timed(_row(game, "nashopt", true_sigma, None, outcome, times, ref), t_row)
            )
        elif refusal is not None:
            rows.append(_skipped_row(method, f"not run: {refusal}", sigma, truncation))
        elif method == "scipy-br":
            outcome, times = scipy_outcome(game, sigma, truncation, repeat, start)
            rows.append(_timed(_row(game, "scipy-br", sigma, truncation, outcome, times, ref), t_row))
        else:
            warm = ref_res if (method, sigma) == (REFERENCE_METHOD, true_sigma) else None
            rows.append(_timed(_solve_row(game, method, sigma, truncation, repeat, seed, ref, warm), t_row))
    return CompareResult(
        rows=tuple(rows),
        reference=ref,
        repeat=repeat,
        machine=_machine(),
        total_time_s=time.perf_counter() - t_start,
        game=game_name,
        options={"methods": list(names), "backends": [backend_spec(s, t) for s, t in chosen], "seed": seed},
    )
