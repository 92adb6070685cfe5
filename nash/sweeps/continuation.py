"""One chunk of a sweep: equilibria at consecutive grid points, by predictor–corrector continuation.

The first point of a chunk is solved cold (:func:`nash.solve`: screening,
every equilibrium, certified).  At each next point every equilibrium of the
previous one is carried over:

* **predictor** — for parameters in the cost graphs (the ``λ``'s) the
  derivative of the equilibrium (:func:`nash.sensitivity`) times the step;
  for the others (``h``, matrix entries, whose derivative would cost two
  rebuilt games) the secant through the two previous points when the step
  repeats, else the previous point itself;
* **corrector** — projected Newton steps on the first-order conditions
  (:meth:`nash.kkt.KKTSystem.predict`) and the polish on the active set;
* **check** — the corrected point is certified (:mod:`nash.certificate`,
  global deviations), keeps the active set of its branch and the sign of
  the determinant of its free Jacobian, and no two branches meet.

A change in the number of equilibria happens where a branch folds (the
determinant changes sign or two branches meet) or changes its active set;
any of these, a failed corrector or an uncertified point sends the point
to a cold solve instead, and so does a point after one with no equilibrium.
An equilibrium born away from every known branch is found by the cold solve
that starts the next chunk (every ``chunk_size`` points), not before.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from model import CcgameError, Game, cost_model, with_parameters
from model.parameters import GRAPH_PARAMETERS
from model.sigma import resolve_truncation

from ..certificate import DEFAULT_GAIN_RTOL, certificate, continued_certificate
from ..equilibrium import solve
from ..kkt import KKTPoint, KKTSystem, kkt_system
from ..sensitivities import SensitivityError, graph_slope

__all__ = ["BRANCH_TOL", "PointResult", "SweepOptions", "iter_chunk", "run_chunk"]

#: Two continued equilibria closer than this (max-norm) have met: a fold.
BRANCH_TOL = 1e-6
#: The secant predictor is used when this step equals the last one to this relative tolerance.
STEP_REPEAT_RTOL = 1e-9


@dataclass(frozen=True)
class SweepOptions:
    """How each point is solved (the same at every point and on every worker).

    Attributes
    ----------
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend (made canonical on construction).
    screen : int or None
        Points per axis of the cold solves' screening grid; ``None`` for the default of the
        game's size (:func:`~nash.equilibrium.screening.screen_grid`).
    rtol : float
        Deviation-gain tolerance of the certificates.
    continuation : bool
        Continue equilibria from the previous point; ``False`` solves every point cold.
    continued_certificates : bool
        Continue the certificates' deviation searches from the previous point's scans where
        the bound allows (:func:`nash.certificate.continued_certificate`); ``False`` scans
        every deviation in full.
    """

    sigma: str = "exact"
    truncation: int | None = None
    screen: int | None = None
    rtol: float = DEFAULT_GAIN_RTOL
    continuation: bool = True
    continued_certificates: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "truncation", resolve_truncation(self.sigma, self.truncation))

    def describe(self) -> dict[str, Any]:
        """The options as a dict (as the sweep's metadata records them).

        Returns
        -------
        dict
        """
        return asdict(self)


@dataclass(frozen=True)
class PointResult:
    """The certified equilibria at one grid point.

    Attributes
    ----------
    index : int
        Row-major number of the point on the grid.
    values : tuple of float
        Its parameter values, in the grid's order.
    equilibria : tuple of (p, q, J1, J2)
        Every certified equilibrium found, sorted by ``(p, q)``.
    start : {"cold", "warm", "failed"}
        Solved from scratch, continued from the previous point, or not solved.
    wall_time_s : float
        Wall time of the point.
    rejected : int
        Candidates a cold solve found but could not certify.
    note : str
        Why a cold solve found no certified equilibrium, or why continuation fell back.
    error : str
        Why the point could not be solved (an invalid game at these values, ...); empty otherwise.
    certificate : {"full", "continued", "mixed", ""}
        How the certificates' deviation searches ran: every one a full scan (every cold
        point), every one continued from the previous point's scans, some of each; empty
        for a failed point.
    """

    index: int
    values: tuple[float, ...]
    equilibria: tuple[tuple[float, float, float, float], ...]
    start: str
    wall_time_s: float
    rejected: int = 0
    note: str = ""
    error: str = ""
    certificate: str = ""

    @property
    def n_equilibria(self) -> int:
        """How many certified equilibria the point has."""
        return len(self.equilibria)

    @property
    def certified(self) -> bool:
        """Whether the point has a certified equilibrium and no error."""
        return bool(self.equilibria) and not self.error


@dataclass
class _Branch:
    p: float
    q: float
    held: tuple[bool, bool]
    det_sign: float
    slope: np.ndarray | None = None  # dx/dθ (2×k), graph parameters only
    previous: tuple[float, float] | None = None
    refs: tuple | None = None  # the certificate's deviation scans, continued at the next point


@dataclass
class _State:
    branches: list[_Branch] = field(default_factory=list)
    values: tuple[float, ...] = ()
    step: tuple[float, ...] | None = None


def run_chunk(
    game: Game, names: Sequence[str], points: Sequence[tuple[int, tuple[float, ...]]], options: SweepOptions
) -> list[PointResult]:
    """Solve the points of one chunk in order (each a grid neighbour of the one before).

    Module-level and pickle-friendly: this is the task a process pool or a
    Dask worker runs.  An error at one point (an invalid game at those
    values, an overflow, anything else) is recorded in that point's result
    and the chunk goes on.

    Parameters
    ----------
    game : Game
        The game the sweep starts from.
    names : sequence of str
        The swept parameters, in the grid's order.
    points : sequence of (int, tuple of float)
        The chunk's points: grid index and parameter values, consecutive
        ones grid neighbours.
    options : SweepOptions
        How each point is solved.

    Returns
    -------
    list of PointResult
        One per point, in order.
    """
    return list(iter_chunk(game, names, points, options))


def iter_chunk(
    game: Game, names: Sequence[str], points: Sequence[tuple[int, tuple[float, ...]]], options: SweepOptions
) -> Iterator[PointResult]:
    """:func:`run_chunk`, each point's result as soon as it is solved.

    Parameters
    ----------
    game : Game
        The game the sweep starts from.
    names : sequence of str
        The swept parameters, in the grid's order.
    points : sequence of (int, tuple of float)
        The chunk's points: grid index and parameter values, consecutive
        ones grid neighbours.
    options : SweepOptions
        How each point is solved.

    Yields
    ------
    PointResult
        One per point, in order.
    """
    graph_only = all(n in GRAPH_PARAMETERS for n in names)
    state: _State | None = None
    for index, values in points:
        t0 = time.perf_counter()
        try:
            g = with_parameters(game, dict(zip(names, values)))
            eqs, pts, start, rejected, note, refs, how = None, None, "cold", 0, "", None, "full"
            system = None
            if state is not None and state.branches and options.continuation:
                system = kkt_system(cost_model(g, options.sigma, options.truncation))
                eqs, pts, refs, how, note = _continue(g, system, state, values, options, graph_only)
                start = "warm"
            if eqs is None:
                eqs, rejected, cold_note = _cold(g, options)
                start, note, refs, how = "cold", "; ".join(t for t in (note, cold_note) if t), None, "full"
            state = _next_state(g, system, eqs, pts, refs, state, values, names, graph_only, options)
            yield PointResult(
                index,
                tuple(values),
                tuple(eqs),
                start,
                time.perf_counter() - t0,
                rejected,
                note,
                certificate=how,
            )
        except CcgameError as exc:
            state = None
            yield PointResult(
                index, tuple(values), (), "failed", time.perf_counter() - t0, error=" ".join(str(exc).split())
            )
        except Exception as exc:  # noqa: BLE001 - recorded in the row; the sweep goes on
            where = traceback.extract_tb(exc.__traceback__)[-1]
            state = None
            yield PointResult(
                index,
                tuple(values),
                (),
                "failed",
                time.perf_counter() - t0,
                error=f"internal error {type(exc).__name__}: {' '.join(str(exc).split())} "
                f"({where.filename.rsplit('/', 1)[-1]}:{where.lineno})",
            )


def _cold(g: Game, options: SweepOptions) -> tuple[list[tuple[float, float, float, float]], int, str]:
    res = solve(
        g, sigma=options.sigma, truncation=options.truncation, screen=options.screen, rtol=options.rtol
    )
    eqs = [(e.p, e.q, e.J1, e.J2) for e in res.equilibria if e.certified]
    note = "" if eqs else " ".join(res.message.split())
    return eqs, len(res.rejected), note


def _continue(
    g: Game,
    system: KKTSystem,
    state: _State,
    values: tuple[float, ...],
    options: SweepOptions,
    graph_only: bool = True,
) -> tuple:
    """The previous point's equilibria carried to ``g``, or ``None`` and why not.

    The certificates' searches are continued only in sweeps of graph parameters (the
    prices): any other parameter builds new graphs at every point, where no scan continues.

    Returns the equilibria, their first-order maps, the certificates' scans to continue
    at the next point, how the certificates searched (``PointResult.certificate``) and a note.
    """
    delta = np.array(values, dtype=float) - np.array(state.values, dtype=float)
    found: list[tuple[tuple[float, float, float, float], KKTPoint, Any]] = []
    searches: list[str] = []
    for b in state.branches:
        x0 = _predict(b, delta, state.step)
        pt = system.predict(*x0)
        if pt is None:
            return _not_continued("the corrector did not converge")
        p, q, pt = system.polish(pt.p, pt.q)
        held, det = _signature(pt)
        if held != b.held:
            return _not_continued("a bound became active or free")
        if det * b.det_sign <= 0:
            return _not_continued("the Jacobian changed sign (a fold)")
        if any(max(abs(p - f[0]), abs(q - f[1])) <= BRANCH_TOL for f, _, _ in found):
            return _not_continued("two branches met (a fold)")
        if options.continued_certificates and graph_only:
            cert, refs, _ = continued_certificate(system, g, p, q, b.refs, rtol=options.rtol, point=pt)
        else:
            cert, refs = certificate(system, g, p, q, rtol=options.rtol), None
        if not cert.certified:
            return _not_continued("the continued point is not certified")
        searches.extend(cert.deviation_search)
        found.append(((p, q, cert.J1, cert.J2), pt, refs))
    found.sort(key=lambda e: (e[0][0], e[0][1]))
    how = searches[0] if len(set(searches)) == 1 else "mixed"
    return [f for f, _, _ in found], [pt for _, pt, _ in found], [r for _, _, r in found], how, ""


def _not_continued(why: str) -> tuple:
    """What :func:`_continue` returns when the point goes to a cold solve, and why."""
    return None, None, None, "", f"continuation: {why}"


def _predict(b: _Branch, delta: np.ndarray, last_step: tuple[float, ...] | None) -> tuple[float, float]:
    if b.slope is not None:
        d = b.slope @ delta
    elif (
        b.previous is not None
        and last_step is not None
        and np.allclose(delta, last_step, rtol=STEP_REPEAT_RTOL, atol=0)
    ):
        d = np.array([b.p - b.previous[0], b.q - b.previous[1]])
    else:
        d = np.zeros(2)
    return float(np.clip(b.p + d[0], 0.0, 1.0)), float(np.clip(b.q + d[1], 0.0, 1.0))


def _signature(pt: KKTPoint) -> tuple[tuple[bool, bool], float]:
    """Which coordinates sit on a bound, and the sign of the free Jacobian's determinant (1 if none is free)."""
    held = (pt.p in (0.0, 1.0), pt.q in (0.0, 1.0))
    a, b, c, e = pt.JF
    det = {(False, False): a * e - b * c, (False, True): a, (True, False): e}.get(held, 1.0)
    return held, math.copysign(1.0, det) if det != 0.0 else 0.0


def _next_state(
    g: Game,
    system: KKTSystem | None,
    eqs: list[tuple[float, float, float, float]],
    pts: list[KKTPoint] | None,
    refs: list | None,
    state: _State | None,
    values: tuple[float, ...],
    names: Sequence[str],
    graph_only: bool,
    options: SweepOptions,
) -> _State:
    if system is None:
        system = kkt_system(cost_model(g, options.sigma, options.truncation))
    step = None if state is None else tuple(np.array(values) - np.array(state.values))
    old = state.branches if state is not None and len(state.branches) == len(eqs) else None
    branches = []
    for k, (p, q, _, _) in enumerate(eqs):
        pt = pts[k] if pts is not None else system.at(p, q)
        held, det = _signature(pt)
        slope = None
        if graph_only:
            try:
                slope = graph_slope(system.cm, pt, names)
            except SensitivityError:
                slope = None
        previous = (old[k].p, old[k].q) if old is not None else None
        branches.append(_Branch(p, q, held, det, slope, previous, None if refs is None else refs[k]))
    return _State(branches, tuple(values), step)
