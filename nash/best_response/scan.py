"""The global best response: exact admissible intervals, a vectorised scan, a local polish.

See :mod:`nash.best_response` for the three steps and why the answer is global; the polish
of a bracket is :mod:`nash.best_response.polish`.  The continued search of a sweep's
certificates (:mod:`nash.best_response.continued`) builds on :func:`scan_and_polish` and
:func:`verdict`.
"""

from __future__ import annotations

import math
import time
from abc import abstractmethod
from typing import ClassVar

import numpy as np

from model.cache import memoized
from model.parallel import FORK_MIN_N, workers

from ..options import MethodOption, integer_option
from .base import BestResponseMethod
from .polish import Segment, polish_ipopt, polish_newton
from .problem import PlayerProblem, ipopt_options_key
from .results import BestResponseResult, Tally

__all__ = [
    "DEFAULT_SCAN",
    "EDGE_OFFSETS",
    "POLISHED_CANDIDATES",
    "SCAN_RTOL",
    "GlobalScan",
    "IpoptPolish",
    "NewtonPolish",
    "global_best_response",
    "scan_and_polish",
    "verdict",
]

#: Points of the coarse scan on each admissible interval.
DEFAULT_SCAN = 41
#: Scanned local minima polished, best first.
POLISHED_CANDIDATES = 3
#: An answer is beaten by the scan when a scanned value is lower by more than this, relative.
SCAN_RTOL = 1e-9
#: Scanned points nearest an edge of D that must descend steadily for "no minimiser".
EDGE_APPROACH_POINTS = 5
#: A polished point within this fraction of its interval's width of an end is on that end.
END_RTOL = 1e-9


#: Relative offsets ``10^-2 .. 10^-8`` (one a decade) of the geometric approach to an edge of D.
EDGE_OFFSETS = 10.0 ** -np.arange(2, 9)


def _scan_points(lo: float, hi: float, n: int, d_edge_lo: bool, d_edge_hi: bool) -> np.ndarray:
    # Near an edge of D the objective can turn sharply (Σ∞ grows like 1/(1 − ρ));
    # a geometric approach to the edge sees what a uniform grid would miss.
    xs = lo + (hi - lo) * _unit_scan(n, d_edge_lo, d_edge_hi)
    xs[0], xs[-1] = lo, hi
    return np.minimum(np.maximum(xs, lo), hi)


@memoized(64)
def _unit_scan(n: int, d_edge_lo: bool, d_edge_hi: bool) -> np.ndarray:
    """The scan's points on ``[0, 1]``: ``n`` uniform ones and the geometric approaches to the edges of D."""
    parts = [np.linspace(0.0, 1.0, n)]
    if d_edge_hi:
        parts.append(1.0 - EDGE_OFFSETS)
    if d_edge_lo:
        parts.append(EDGE_OFFSETS)
    unit = np.unique(np.concatenate(parts))
    unit.setflags(write=False)
    return unit


def _scan(
    problem: PlayerProblem,
    y: float,
    intervals: list[tuple[float, float]],
    n: int,
    tally: Tally,
    keep: bool = False,
) -> list[Segment]:
    """Scan every admissible interval, its points in one call (with the node data when ``keep``).

    On a backend whose solves are iterative (:attr:`model.sigma.SigmaBackend.iterative`) the
    points closer to an edge of ``D`` than the first geometric offset are held back, and then
    evaluated towards the edge, as many at a time as solves run side by side, stopping after the
    first that cannot be evaluated: past it the solves only grow harder, each costing the full
    iteration cap for nothing.  The points not tried count as unevaluated, as the failed one does.
    """
    pts = [(lo, hi, lo > 0.0, hi < 1.0) for lo, hi in intervals]
    xs = [_scan_points(lo, hi, n, le, he) for lo, hi, le, he in pts]
    stepwise = problem.cm.backend.iterative
    held = [_approach(x, lo, hi, le, he) if stepwise else [] for (lo, hi, le, he), x in zip(pts, xs)]
    batch = []
    for x, approaches in zip(xs, held):
        mask = np.ones(len(x), dtype=bool)
        for _, towards in approaches:
            mask[towards] = False
        batch.append(np.flatnonzero(mask))
    evaluate = _Evaluator(problem, y, keep)
    values = evaluate(np.concatenate([x[b] for x, b in zip(xs, batch)]))
    rows, k = [], 0
    for x, b in zip(xs, batch):
        r = np.full((len(x), values.shape[1]), np.nan)
        r[b] = values[k : k + len(b)]
        k += len(b)
        rows.append(r)
    # As many points at a time as the solves run side by side (model.parallel), so that the
    # approach costs no more than in the batch where every point evaluates.
    step = workers() if problem.cm.game.n >= FORK_MIN_N else 1
    for x, r, approaches in zip(xs, rows, held):
        for anchor, towards in approaches:
            # From the held points farthest from the edge to the edge itself, while they evaluate.
            if not np.isfinite(r[anchor]).all():
                continue
            for k in range(0, len(towards), step):
                some = towards[k : k + step]
                r[some] = evaluate(x[some])
                if not np.isfinite(r[some]).all():
                    break
    tally.nfev += evaluate.count
    out = []
    for (lo, hi, le, he), x, r in zip(pts, xs, rows):
        ok = np.isfinite(r).all(axis=1)
        tally.unevaluated += int(len(ok) - np.count_nonzero(ok))
        if ok.any():
            out.append(Segment(lo, hi, le, he, x[ok], r[ok, 0], r[ok] if evaluate.nodes else None))
    return out


def _approach(
    x: np.ndarray, lo: float, hi: float, lo_edge: bool, hi_edge: bool
) -> list[tuple[int, np.ndarray]]:
    """The points of ``x`` closer to an edge of D than ``EDGE_OFFSETS[0]`` of the width, per edge:
    ``(anchor, towards)``, the indices ordered towards the edge and the point just before them."""
    width = hi - lo
    out = []
    if hi_edge:
        towards = np.flatnonzero(x > hi - EDGE_OFFSETS[0] * width)
        if 0 < len(towards) and towards[0] > 0:
            out.append((int(towards[0]) - 1, towards))
    if lo_edge:
        towards = np.flatnonzero(x < lo + EDGE_OFFSETS[0] * width)[::-1]
        if 0 < len(towards) and towards[0] < len(x) - 1:
            out.append((int(towards[0]) + 1, towards))
    return out


class _Evaluator:
    """The scan's objective (or node data, when kept) at a batch of points, with a count."""

    def __init__(self, problem: PlayerProblem, y: float, keep: bool) -> None:
        self.problem, self.y, self.nodes, self.count, self.calls = problem, y, keep, 0, 0

    def __call__(self, xs: np.ndarray) -> np.ndarray:
        """One row per point: the node data when kept, else ``f`` alone (one column)."""
        if not len(xs):
            return np.empty((0, 1))
        self.count += len(xs)
        self.calls += 1
        if self.nodes:
            try:
                return self.problem.nodes(xs, self.y)
            except (RuntimeError, NotImplementedError):
                if self.calls > 1:
                    raise  # rows of node data were kept already: the scan's rows must keep one width
                self.nodes = False  # a backend whose graph CasADi cannot differentiate in y, θ: nothing kept
        return np.asarray(self.problem.scan(xs, self.y), dtype=float).reshape(-1, 1)


def _improves_towards_edge(seg: Segment, x_best: float) -> str | None:
    """``"upper"``/``"lower"`` when the scan's best point is an edge of D approached by steady descent."""
    side = (
        "upper"
        if (seg.hi_edge and x_best == seg.hi)
        else "lower"
        if (seg.lo_edge and x_best == seg.lo)
        else None
    )
    if side is None:
        return None
    # Trust it only if the objective improves steadily along the geometric approach
    # (not a single value spoilt by rounding near ρ = 1).
    order = np.argsort(np.abs(seg.xs - x_best))[:EDGE_APPROACH_POINTS]
    approach = seg.fs[order][::-1]  # farthest first, the edge last
    return side if bool(np.all(np.diff(approach) < 0)) else None


def _candidates(segments: list[Segment]) -> list[tuple[float, int, Segment]]:
    """Scanned local minima ``(f, index, segment)``, best first."""
    out = []
    for seg in segments:
        fs = seg.fs
        lower = np.ones(len(fs), dtype=bool)  # no higher than the left neighbour
        lower[1:] = fs[1:] <= fs[:-1]
        upper = np.ones(len(fs), dtype=bool)  # ... and than the right one
        upper[:-1] = fs[:-1] <= fs[1:]
        out.extend((float(fs[i]), int(i), seg) for i in np.flatnonzero(lower & upper))
    out.sort(key=lambda c: c[0])
    return out[:POLISHED_CANDIDATES]


def global_best_response(
    problem: PlayerProblem,
    y: float,
    method: GlobalScan | None = None,
    t0: float | None = None,
) -> BestResponseResult:
    """:func:`best_response` by scan and polish, for callers that validated the arguments.

    Steps 1–3 of :mod:`nash.best_response`, then the verdict on the polished point.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability, in ``[0, 1]``.
    method : GlobalScan, optional
        How the best scanned brackets are refined, and how finely the scan samples:
        :class:`NewtonPolish` (the default, what certificates use) or :class:`IpoptPolish`.
    t0 : float, optional
        ``time.perf_counter()`` when the request began (default: now).

    Returns
    -------
    BestResponseResult
        Verified global best response, or why there is none.
    """
    return (method or NewtonPolish()).run(problem, y, time.perf_counter() if t0 is None else t0)


def scan_and_polish(
    method: GlobalScan, problem: PlayerProblem, y: float, t0: float, kept: list | None = None
) -> BestResponseResult:
    """Steps 2–3 of :mod:`nash.best_response` and the verdict: scan every interval, polish, verify.

    Parameters
    ----------
    method : GlobalScan
        The scan's size and the polish of its best brackets.
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    t0 : float
        ``time.perf_counter()`` when the request began.
    kept : list, optional
        Where the scanned intervals (:class:`Segment`, with their node data) are appended
        for a continued search (default: the scan is not kept).

    Returns
    -------
    BestResponseResult
        Verified global best response, or why there is none.
    """
    tally = Tally()
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    intervals = problem.intervals(y)
    keep = kept is not None
    segments = _scan(problem, y, intervals, method.settings["scan"], tally, keep) if intervals else []
    if keep:
        kept.extend(segments)
    if not segments:
        why = "rho >= 1 for every" if not intervals else "the cost is not finite at any scanned"
        return problem.result(
            y,
            method.name,
            t0,
            tally,
            x=math.nan,
            f=math.nan,
            success=False,
            status="no_admissible_point",
            message=(
                f"no admissible {name} against {other} = {y:g}: {why} {name} in [0, 1], so the error "
                f"covariance has no steady state whatever player {problem.player} does"
            ),
            multiplier=0.0,
            active_bound=None,
            interval=None,
            edge=None,
        )
    f_min, x_min, seg_min = min(
        ((float(s.fs.min()), float(s.xs[np.argmin(s.fs)]), s) for s in segments), key=lambda t: t[0]
    )
    side = _improves_towards_edge(seg_min, x_min)
    if side is not None:
        return _no_minimiser(problem, y, method.name, t0, tally, x_min, f_min, seg_min, side)
    scale = max(1.0, abs(f_min))
    best, statuses = None, []
    for _, i, seg in _candidates(segments):
        out = method.refine(problem, y, seg, i, scale, tally)
        if isinstance(out, str):
            statuses.append(out)
        elif best is None or out[1] < best[1]:
            best = (*out, seg)
    if best is None:
        return problem.result(
            y,
            method.name,
            t0,
            tally,
            x=x_min,
            f=f_min,
            success=False,
            status=statuses[0],
            message=(
                f"the {method.name} polish failed from every scanned minimum ({', '.join(statuses)}); the best "
                "scanned point is not a verified best response"
            ),
            multiplier=0.0,
            active_bound=None,
            interval=(seg_min.lo, seg_min.hi),
            edge=None,
        )
    return verdict(problem, y, method, t0, tally, best, f_min, x_min)


def _no_minimiser(problem, y, method, t0, tally, x, f, seg, side) -> BestResponseResult:
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    return problem.result(
        y,
        method,
        t0,
        tally,
        x=x,
        f=f,
        success=False,
        status="no_minimiser",
        message=(
            f"no best response: player {problem.player}'s objective keeps improving as rho -> 1 at the "
            f"{side} edge {name} = {x:.10g} of the admissible set (against {other} = {y:g}); "
            "there is no optimum"
        ),
        multiplier=0.0,
        active_bound=None,
        interval=(seg.lo, seg.hi),
        edge=float(x),
    )


def verdict(
    problem, y, method: GlobalScan, t0, tally, best, f_min, x_min, known_rho=None
) -> BestResponseResult:
    """Accept the polished point unless the scan beats it or it sits on an edge of D.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    method : GlobalScan
        The method the result names.
    t0 : float
        ``time.perf_counter()`` when the request began.
    tally : Tally
        Counts of iterations and evaluations so far.
    best : tuple
        ``(x, f, multiplier, status, segment)`` of the polished point.
    f_min, x_min : float
        The best scanned value and where it is.
    known_rho : (float, float), optional
        ``(x, ρ)`` when the caller computed ``ρ`` at the polished point.

    Returns
    -------
    BestResponseResult
        Verified global best response, or why the polished point is not one.
    """
    how, method = method.how, method.name
    x, f, lam, status, seg = best
    if f > f_min + SCAN_RTOL * max(1.0, abs(f)):
        return problem.result(
            y,
            method,
            t0,
            tally,
            x=x,
            f=f,
            success=False,
            status="beaten_by_scan",
            message=(
                f"the polished answer f = {f:.12g} is worse than the scanned point x = {x_min:.10g} "
                f"(f = {f_min:.12g}); not a global best response"
            ),
            multiplier=lam,
            active_bound=None,
            interval=(seg.lo, seg.hi),
            edge=None,
        )
    tol_x = END_RTOL * (seg.hi - seg.lo)  # relative: D can be 1e-260 wide at a huge h
    on_hi, on_lo = x >= seg.hi - tol_x, x <= seg.lo + tol_x
    if (on_hi and seg.hi_edge) or (on_lo and seg.lo_edge):
        return _no_minimiser(
            problem, y, method, t0, tally, seg.hi if on_hi else seg.lo, f, seg, "upper" if on_hi else "lower"
        )
    active = "upper" if (on_hi and seg.hi == 1.0) else "lower" if (on_lo and seg.lo == 0.0) else None
    if active:
        # Interior-point iterates stop a hair inside an active bound; the minimiser is the bound.
        x = seg.hi if active == "upper" else seg.lo
        f0, g0, _ = problem.derivatives(x, y)
        f = float(f0)
        if lam == 0.0:
            lam = -float(g0)
    return problem.result(
        y,
        method,
        t0,
        tally,
        x=x,
        f=f,
        success=True,
        status=status,
        known_rho=known_rho,
        message=f"global best response on the admissible interval ({how})",
        multiplier=lam if active else 0.0,
        active_bound=active,
        interval=(seg.lo, seg.hi),
        edge=None,
    )


_SCAN_OPTION = integer_option("scan", DEFAULT_SCAN, 3, "points of the coarse scan per admissible interval")


class GlobalScan(BestResponseMethod):
    """The global best response: exact admissible intervals, a scan, and a polish of its best brackets.

    What makes the answer global is the scan; a subclass says only how a bracket is refined
    (:meth:`refine`) and how the result names it (:attr:`how`).

    Parameters
    ----------
    options : mapping, optional
        ``scan``: points of the coarse scan per admissible interval (and the subclass's own).
    """

    #: How a result names the method, e.g. ``"scan + IPOPT"``.
    how: ClassVar[str]
    options = (_SCAN_OPTION,)

    def run(self, problem: PlayerProblem, y: float, t0: float) -> BestResponseResult:
        return scan_and_polish(self, problem, y, t0)

    @abstractmethod
    def refine(
        self, problem: PlayerProblem, y: float, seg: Segment, i: int, scale: float, tally: Tally
    ) -> tuple[float, float, float, str] | str:
        """Refine the bracket of scanned point ``i`` of ``seg``.

        Parameters
        ----------
        problem : PlayerProblem
        y : float
            The opponent's probability.
        seg : Segment
            One admissible interval and the scan on it.
        i : int
            The scanned local minimum to refine.
        scale : float
            ``max(1, |f|)`` at the best scanned point: tolerances are relative to it.
        tally : Tally
            Counts of iterations and evaluations, updated.

        Returns
        -------
        (x, f, multiplier, status) or str
            The refined point, or the status of a refinement that failed.
        """


class NewtonPolish(GlobalScan):
    """``"newton"``: the global scan, its best brackets refined by a safeguarded Newton iteration.

    Much cheaper than the IPOPT polish for the same bracket (closed-form
    steps, no solver call); the certificates use it.  The scan is what makes
    the answer global.

    Parameters
    ----------
    options : mapping, optional
        ``scan``: points of the coarse scan per admissible interval.
    """

    name = "newton"
    summary = "global: exact admissible intervals, a vectorised scan, a safeguarded Newton polish"
    how = "scan + safeguarded Newton"

    def refine(self, problem, y, seg, i, scale, tally):
        return polish_newton(problem, y, seg, i, scale, tally)


class IpoptPolish(GlobalScan):
    """``"ipopt"`` (default): the global scan, its best brackets polished by IPOPT as a box-constrained NLP.

    Where IPOPT stalls (steep, narrow valleys next to the edge of D, or ending
    on a bound) the Newton refinement of the same bracket takes over, and the
    status says so.

    Parameters
    ----------
    options : mapping, optional
        ``scan`` and ``ipopt_options`` (merged over :data:`nash.kkt.IPOPT_DEFAULTS`).
    """

    name = "ipopt"
    summary = "global: exact admissible intervals, a vectorised scan, an IPOPT polish (default)"
    how = "scan + IPOPT"
    options = (
        _SCAN_OPTION,
        MethodOption(
            "ipopt_options",
            (),
            lambda n, v: ipopt_options_key(v),
            "IPOPT options merged over the package's defaults (a solver is built once per distinct set)",
        ),
    )

    def ipopt_options(self) -> tuple:
        return self.settings["ipopt_options"]

    def refine(self, problem, y, seg, i, scale, tally):
        out = polish_ipopt(problem, y, seg, i, scale, tally)
        if not isinstance(out, str):
            return out
        alt = polish_newton(problem, y, seg, i, scale, tally)
        return alt if isinstance(alt, str) else (*alt[:3], f"{out} -> newton {alt[3]}")
