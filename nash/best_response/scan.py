"""The global best response: exact admissible intervals, a vectorised scan (:mod:`.sampling`), a local polish.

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

from ..options import MethodOption, integer_option
from .base import BestResponseMethod
from .polish import Segment, polish_ipopt, polish_newton
from .problem import PlayerProblem, ipopt_options_key
from .results import BestResponseResult, Tally
from .sampling import scan_intervals

__all__ = [
    "DEFAULT_SCAN",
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
    segments = (
        scan_intervals(problem, y, intervals, method.settings["scan"], tally, keep) if intervals else []
    )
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
    side = _short_of_edge(seg_min, x_min)
    if side is not None:
        return _edge_unresolved(problem, y, method.name, t0, tally, x_min, f_min, seg_min, side)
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


def _short_of_edge(seg: Segment, x_best: float) -> str | None:
    """``"upper"``/``"lower"`` when the scan's best point is the last it evaluated before an edge of D
    whose nearest points, the edge included, it could not evaluate: the objective falls towards them."""
    if seg.hi_edge and x_best == seg.xs[-1] and seg.xs[-1] < seg.hi:
        return "upper"
    if seg.lo_edge and x_best == seg.xs[0] and seg.xs[0] > seg.lo:
        return "lower"
    return None


def _edge_unresolved(problem, y, method, t0, tally, x, f, seg, side) -> BestResponseResult:
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    message = (
        f"not verified: the scan's best point {name} = {x:.10g} (against {other} = {y:g}) is the last it "
        f"could evaluate before the {side} edge of the admissible set, and the objective falls towards the "
        "points it could not evaluate there (the Sigma_inf solve did not converge); the best response may "
        "lie among them, or there may be none as rho -> 1"
    )
    return _no_answer_at_edge(problem, y, method, t0, tally, x, f, seg, "edge_unresolved", message, None)


def _no_minimiser(problem, y, method, t0, tally, x, f, seg, side) -> BestResponseResult:
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    message = (
        f"no best response: player {problem.player}'s objective keeps improving as rho -> 1 at the "
        f"{side} edge {name} = {x:.10g} of the admissible set (against {other} = {y:g}); "
        "there is no optimum"
    )
    return _no_answer_at_edge(problem, y, method, t0, tally, x, f, seg, "no_minimiser", message, float(x))


def _no_answer_at_edge(problem, y, method, t0, tally, x, f, seg, status, message, edge) -> BestResponseResult:
    """The unsuccessful result of a search that ended next to an edge of D."""
    return problem.result(
        y,
        method,
        t0,
        tally,
        x=x,
        f=f,
        success=False,
        status=status,
        message=message,
        multiplier=0.0,
        active_bound=None,
        interval=(seg.lo, seg.hi),
        edge=edge,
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
