"""The global best response: exact admissible intervals, a vectorised scan, a local polish.

See :mod:`nash.best_response` for the three steps and why the answer is global.
"""

from __future__ import annotations

import bisect
import itertools
import math
import time
from abc import abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from model.cache import memoized

from ..options import MethodOption, integer_option
from .base import BestResponseMethod
from .problem import PlayerProblem, ipopt_options_key
from .results import BestResponseResult, Tally

__all__ = [
    "CONTINUE_ALLOWANCE",
    "CONTINUE_MAX_POINTS",
    "CONTINUE_WINDOW",
    "DEFAULT_SCAN",
    "EDGE_OFFSETS",
    "NEWTON_MAX_ITER",
    "POLISHED_CANDIDATES",
    "RESCAN_MAX_FRACTION",
    "SCAN_RTOL",
    "GlobalScan",
    "IpoptPolish",
    "NewtonPolish",
    "ScanReference",
    "continued_best_response",
    "global_best_response",
    "referenced_best_response",
]

#: Points of the coarse scan on each admissible interval.
DEFAULT_SCAN = 41
#: Scanned local minima polished, best first.
POLISHED_CANDIDATES = 3
#: An answer is beaten by the scan when a scanned value is lower by more than this, relative.
SCAN_RTOL = 1e-9
#: Iteration cap of the Newton polish (it halves the bracket at worst, so 60 steps reach rounding).
NEWTON_MAX_ITER = 60
#: The Newton polish stops when ``|f'|`` is below this, relative to the scale of ``f``.
NEWTON_GRADIENT_RTOL = 1e-14
#: A point where IPOPT stalled is accepted when ``|f'|`` is below this, relative: rounding level.
STALLED_GRADIENT_RTOL = 1e-9
#: Iterations of the golden-section search at most (each shrinks the bracket by 0.618).
GOLDEN_MAX_ITER = 200
#: Scanned points nearest an edge of D that must descend steadily for "no minimiser".
EDGE_APPROACH_POINTS = 5
#: A polished point within this fraction of its interval's width of an end is on that end.
END_RTOL = 1e-9


@dataclass
class _Segment:
    """One admissible interval and the scan on it."""

    lo: float
    hi: float
    lo_edge: bool  # the end is an edge of D (not of the box)
    hi_edge: bool
    xs: np.ndarray
    fs: np.ndarray
    data: np.ndarray | None = None  # node data (PlayerProblem.nodes) when the scan is kept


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
) -> list[_Segment]:
    """Scan every admissible interval, all points in one call (with the node data when ``keep``)."""
    pts = [(lo, hi, lo > 0.0, hi < 1.0) for lo, hi in intervals]
    xs = [_scan_points(lo, hi, n, le, he) for lo, hi, le, he in pts]
    data = None
    if keep:
        try:
            data = problem.nodes(np.concatenate(xs), y)
        except (RuntimeError, NotImplementedError):
            data = None  # a backend whose graph CasADi cannot differentiate in y, θ: nothing kept
    if data is not None:
        fs = data[:, 0]
    else:
        data, fs = None, problem.scan(np.concatenate(xs), y)
    tally.nfev += len(fs)
    out, k = [], 0
    for (lo, hi, le, he), x in zip(pts, xs):
        f = fs[k : k + len(x)]
        d = None if data is None else data[k : k + len(x)]
        k += len(x)
        ok = np.isfinite(f) if d is None else np.isfinite(d).all(axis=1)
        if ok.any():
            out.append(_Segment(lo, hi, le, he, x[ok], f[ok], None if d is None else d[ok]))
    return out


def _improves_towards_edge(seg: _Segment, x_best: float) -> str | None:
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


def _candidates(segments: list[_Segment]) -> list[tuple[float, int, _Segment]]:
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


def _polish_ipopt(
    problem: PlayerProblem, y: float, seg: _Segment, i: int, scale: float, tally: Tally
) -> tuple[float, float, float, str] | str:
    """IPOPT from the scanned point: ``(x, f, multiplier, status)``, or IPOPT's status if it failed."""
    sol, st = problem.ipopt(seg.xs[i], y, scale, seg.lo, seg.hi)
    tally.nit += int(st.get("iter_count", 0))
    tally.nfev += int(st.get("n_call_nlp_f", 0))
    tally.ngev += int(st.get("n_call_nlp_grad_f", 0))
    x, f, lam = float(sol["x"]), float(sol["f"]) * scale, float(sol["lam_x"]) * scale
    status = st["return_status"]
    if st["success"]:
        return x, f, lam, status
    # IPOPT sometimes stalls at rounding level (e.g. Search_Direction_Becomes_Too_Small);
    # accept the point only if it is stationary to rounding and inside the interval.
    g = problem.gradient(x, y)
    tally.ngev += 1
    if seg.lo < x < seg.hi and math.isfinite(f) and abs(g) <= STALLED_GRADIENT_RTOL * scale:
        return x, f, 0.0, f"{status} (accepted: |f'| = {abs(g):.1e} at rounding level)"
    return status


def _polish_newton(
    problem: PlayerProblem,
    y: float,
    seg: _Segment,
    i: int,
    scale: float,
    tally: Tally,
    x0: float | None = None,
) -> tuple[float, float, float, str] | str:
    """Safeguarded Newton on ``f'`` inside the scan's bracket around point ``i``.

    The scanned point ``x_i`` is no higher than its neighbours, so the bracket
    ``[x_{i−1}, x_{i+1}]`` holds a local minimiser.  At an end of the interval
    where ``f'`` points outwards the minimiser is that end.  Otherwise each
    step shrinks the bracket to the side ``f'`` points to, takes the Newton
    step ``−f'/f''`` when it lands inside the bracket and bisects when it does
    not, so it converges in every case (quadratically once close).  ``x0``, inside the
    bracket, is a better start than ``x_i`` (not used at an end of the interval).
    """
    xs = seg.xs
    a, b = float(xs[max(i - 1, 0)]), float(xs[min(i + 1, len(xs) - 1)])
    interior = 0 < i < len(xs) - 1
    x = float(x0) if x0 is not None and interior and a < x0 < b else float(xs[i])
    tol_g = NEWTON_GRADIENT_RTOL * scale
    eps = np.finfo(float).eps
    for k in range(NEWTON_MAX_ITER):
        f, g, h = problem.derivatives(x, y).tolist()  # floats: numpy scalars are slower here
        tally.nit, tally.nfev, tally.ngev = tally.nit + 1, tally.nfev + 1, tally.ngev + 1
        if not math.isfinite(f):
            return "non_finite"
        if math.isnan(g):
            # The derivative graph overflows where f does not (a huge h): refine the
            # bracket with f alone.
            return _golden_section(problem, y, a, b, tally)
        if k == 0 and ((i == 0 and g >= 0.0) or (i == len(xs) - 1 and g <= 0.0)):
            return x, float(f), -float(g), "bound"
        if abs(g) <= tol_g or b - a <= 4 * eps * max(1.0, abs(x)):
            return x, float(f), 0.0, "converged"
        if g < 0.0:
            a = x
        else:
            b = x
        step = -g / h if h > 0.0 and math.isfinite(h) else math.nan
        x_new = x + step if a < x + step < b else 0.5 * (a + b)
        if abs(x_new - x) <= 2 * eps * max(1.0, abs(x)):
            return x, float(f), 0.0, "converged"
        x = x_new
    return "max_iter"


def _golden_section(
    problem: PlayerProblem, y: float, a: float, b: float, tally: Tally
) -> tuple[float, float, float, str] | str:
    """Golden-section search of ``f`` on ``[a, b]`` down to rounding (no derivative needed)."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = problem.value(c, y), problem.value(d, y)
    eps = np.finfo(float).eps
    for _ in range(GOLDEN_MAX_ITER):
        if b - a <= 4 * eps * max(abs(a), abs(b), np.finfo(float).tiny):
            break
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = problem.value(c, y)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = problem.value(d, y)
        tally.nit, tally.nfev = tally.nit + 1, tally.nfev + 1
    candidates = [(problem.value(x, y), x) for x in (a, b)] + [(fc, c), (fd, d)]
    f, x = min(candidates)
    return (x, f, 0.0, "golden_section") if math.isfinite(f) else "non_finite"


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


def _scan_and_polish(
    method: GlobalScan, problem: PlayerProblem, y: float, t0: float, kept: list | None = None
) -> BestResponseResult:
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
    return _verdict(problem, y, method, t0, tally, best, f_min, x_min)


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


def _verdict(
    problem, y, method: GlobalScan, t0, tally, best, f_min, x_min, known_rho=None
) -> BestResponseResult:
    """Accept the polished point unless the scan beats it or it sits on an edge of D."""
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
        return _scan_and_polish(self, problem, y, t0)

    @abstractmethod
    def refine(
        self, problem: PlayerProblem, y: float, seg: _Segment, i: int, scale: float, tally: Tally
    ) -> tuple[float, float, float, str] | str:
        """Refine the bracket of scanned point ``i`` of ``seg``.

        Parameters
        ----------
        problem : PlayerProblem
        y : float
            The opponent's probability.
        seg : _Segment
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
        return _polish_newton(problem, y, seg, i, scale, tally)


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
        out = _polish_ipopt(problem, y, seg, i, scale, tally)
        if not isinstance(out, str):
            return out
        alt = _polish_newton(problem, y, seg, i, scale, tally)
        return alt if isinstance(alt, str) else (*alt[:3], f"{out} -> newton {alt[3]}")


# --- Continued deviation searches -------------------------------------------------------------

#: A deviation search is continued from one full scan for at most this many points, then scanned again.
CONTINUE_MAX_POINTS = 64
#: Allowance of the continued bound: the difference of the ``y``-slopes of ``f`` between two nodes
#: is taken to change by at most this fraction along a step (see :class:`ScanReference`).
CONTINUE_ALLOWANCE = 0.5
#: Nodes on each side of the reference's best node that a continued search evaluates again.
CONTINUE_WINDOW = 2
#: A continued search re-scans at most this fraction of the reference's nodes; more is a full scan.
RESCAN_MAX_FRACTION = 0.5


@dataclass
class ScanReference:
    """A full scan of one player's deviation objective, kept so that nearby points continue it.

    Made by :func:`referenced_best_response`: the scan of :func:`global_best_response` at
    the opponent's probability ``y_r`` and cost parameters ``θ_r``, with, at every node
    ``x_j``, ``F_j = f(x_j)``, the slope ``F'_j`` and the sensitivities ``G_j = ∂f/∂y`` and
    ``Θ_j = ∂f/∂θ``.

    **The bound.**  At a point ``(y, θ)``, ``Δy = y − y_r``, ``Δθ = θ − θ_r``, write the
    objective at a node as its first-order prediction plus a remainder,
    ``f(x_j; y, θ) = F_j + G_j Δy + Θ_j·Δθ + R_j``.  A continued search evaluates ``f``
    exactly at the window's centre ``c`` (the node nearest the candidate) and bounds every
    other node by ::

        f(x_j; y, θ) ≥ L_j = F_j + G_j Δy + Θ_j·Δθ + R_c − a |G_j − G_c| |Δy| − ε,

    ``a`` = :data:`CONTINUE_ALLOWANCE`, ``ε`` = :data:`SCAN_RTOL` ``· max(1, |f(x_c)|)``
    (rounding).  That is: the remainder differs between two nodes by at most ``a`` times
    the first-order change of their difference — the difference of the ``y``-slopes of
    ``f`` at ``x_j`` and ``x_c`` changes by at most the fraction ``a`` along the step.
    The ``θ`` part is exact: a search is continued only where ``f`` is structurally affine
    in the entries of ``θ`` that changed (the communication prices are: they enter as
    ``c λ (1 − x)`` or ``c λ (1 − y)``, so what of ``∂f/∂θ`` depends on ``y`` is the same at
    every node and falls into ``R_c``).  The bound is checked at every point on the
    window's :data:`CONTINUE_WINDOW` nodes either side of ``c``, where ``f`` is known
    exactly; where it fails, the search is not continued.

    Between neighbouring nodes ``a < b`` (width ``h``) the objective is bounded below by
    ``min(L_a, L_b)``, less ``(F'_b − F'_a) h / 4`` where the reference's slopes say a
    minimum may lie inside (``F'_a ≤ 0 ≤ F'_b``): the interpolation bound ``M h²/8`` with
    the curvature ``M`` taken as twice the slopes' difference quotient.  Near an edge of
    ``D`` the nodes of the last gap before the edge and of the geometric approach form a
    *barrier run* when ``f`` rises strictly along them towards the edge at the reference;
    the run, and whatever of ``D`` lies beyond the reference's edge at the new point, is
    bounded below by ``L`` at the run's inner node.

    **The continued search** (:func:`continued_best_response`) accepts the polished
    minimum ``v`` of the window's bracket as the global best response when the window
    holds one scanned minimum and every gap outside it has a lower bound of at least ``v``.
    Gaps whose bound is below ``v`` are re-scanned (their nodes evaluated exactly); if one
    still could beat ``v`` — the objective's ordering may have changed, the best response
    may jump — **a full scan is needed**.  It is needed as well when more than
    :data:`RESCAN_MAX_FRACTION` of the nodes would be re-scanned, when the bound fails in
    the window, when the best node leaves the window or its bracket touches a barrier run,
    when the game's graphs (and so ``D`` as a function of ``y``) changed or ``f`` is not
    affine in the parameters that changed, when the reference was not a verified best
    response, and after :data:`CONTINUE_MAX_POINTS` points continued from one scan.  The
    full scan becomes the next reference.

    The continued search assumes what the full scan assumes — that the scan resolves
    ``f`` (no valley narrower than a gap) — with the allowance above, and that the
    admissible set changes only at the edges of the reference's intervals (no new
    component of ``D`` appears away from them).

    Attributes
    ----------
    player : int
        Whose deviation.
    y : float
        The opponent's probability at the reference.
    theta : numpy.ndarray
        The cost parameters at the reference.
    graphs : object
        The player's graphs (a continued search needs the same ones).
    segment : tuple
        ``(lo, hi, lo_edge, hi_edge, first, last, shift)`` of the interval holding the best
        node (``first``, ``last``: its node range; the gap after node ``a`` of it is gap
        ``a − shift``).
    best : int
        The reference's best node.
    xs, F, G, Theta : numpy.ndarray
        Every node of every interval, their values and sensitivities.
    gaps : numpy.ndarray
        ``(m, 2)`` node pairs of the gaps between neighbours of one interval.
    dip : numpy.ndarray
        The interpolation term of each gap.
    anchor : numpy.ndarray
        For a gap in a barrier run, its inner node; ``-1`` elsewhere.
    in_run : numpy.ndarray
        Whether a node is the inner node of a barrier run.
    barrier : numpy.ndarray
        Whether a gap is in a barrier run.
    safe : tuple of int
        The nodes of the best interval a window may use (no barrier gap between them).
    segment_xs : list
        The best interval's nodes.
    valleys : list
        ``(gap, a, b, dip)`` of the gaps with an interpolation term (outside barrier runs).
    curved : frozenset
        Pairs ``(i, j)`` of entries of ``θ`` whose second derivative of ``f`` is not
        structurally zero (a search is continued only where no changed pair is).
    uses : int
        Points continued from this reference so far.
    """

    player: int
    y: float
    theta: np.ndarray
    graphs: object
    segment: tuple
    best: int
    xs: np.ndarray
    F: np.ndarray
    G: np.ndarray
    Theta: np.ndarray
    gaps: np.ndarray
    dip: np.ndarray
    anchor: np.ndarray
    in_run: np.ndarray
    curved: frozenset
    uses: int = 0

    barrier: np.ndarray = None
    safe: tuple[int, int] = (0, 0)
    segment_xs: list = None
    valleys: list = None

    def __post_init__(self) -> None:
        self.barrier = self.anchor >= 0
        self.valleys = [
            (g, int(self.gaps[g, 0]), int(self.gaps[g, 1]), float(self.dip[g]))
            for g in np.flatnonzero((self.dip > 0.0) & ~self.barrier).tolist()
        ]
        first, last = self.segment[4], self.segment[5]
        self.segment_xs = self.xs[first : last + 1].tolist()
        # The nodes of the best interval that no gap of a barrier run touches.
        runs = self.barrier[first - self.segment[6] : last - self.segment[6]]
        inner = np.flatnonzero(~runs)
        self.safe = (first + int(inner[0]), first + int(inner[-1]) + 1) if len(inner) else (first, first - 1)


def referenced_best_response(
    problem: PlayerProblem, y: float, method: GlobalScan | None = None
) -> tuple[BestResponseResult, ScanReference | None]:
    """:func:`global_best_response` by a full scan, with the scan kept for continuation.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    method : GlobalScan, optional
        The polish and the scan's size (default :class:`NewtonPolish`).

    Returns
    -------
    result : BestResponseResult
    reference : ScanReference or None
        ``None`` when the result is not a verified best response (nothing to continue).
    """
    method = method or NewtonPolish()
    segments: list[_Segment] = []
    res = _scan_and_polish(method, problem, y, time.perf_counter(), segments)
    if not res.success or not segments or any(seg.data is None for seg in segments):
        return res, None
    n_uniform = method.settings["scan"]
    xs, F, data, gaps, dip, anchor, spans = [], [], [], [], [], [], []
    first = 0
    for s_i, seg in enumerate(segments):
        m = len(seg.xs)
        slope = seg.data[:, 1]
        h = np.diff(seg.xs)
        valley = (slope[:-1] <= 0.0) & (slope[1:] >= 0.0)
        dip.append(np.where(valley, (slope[1:] - slope[:-1]) * h / 4.0, 0.0))
        anc = np.full(m - 1, -1)
        lo_run, hi_run = _barrier_start(seg, n_uniform, "lo"), _barrier_start(seg, n_uniform, "hi")
        if hi_run is not None:
            anc[hi_run:] = first + hi_run
        if lo_run is not None:
            anc[:lo_run] = first + lo_run
        anchor.append(anc)
        gaps.append(first + np.stack([np.arange(m - 1), np.arange(1, m)], axis=1))
        spans.append((seg, first, first + m - 1, lo_run, hi_run, s_i))
        xs.append(seg.xs)
        F.append(seg.fs)
        data.append(seg.data)
        first += m
    data = np.concatenate(data)
    F = np.concatenate(F)
    best = int(np.argmin(F))
    seg, lo_i, hi_i, lo_run, hi_run, s_best = next(sp for sp in spans if sp[1] <= best <= sp[2])
    w0, w1 = max(lo_i, best - CONTINUE_WINDOW), min(hi_i, best + CONTINUE_WINDOW)
    if (hi_run is not None and w1 >= lo_i + hi_run) or (lo_run is not None and w0 <= lo_i + lo_run):
        return res, None  # the best bracket is in the approach to an edge of D: always scanned
    ref = ScanReference(
        player=problem.player,
        y=float(y),
        theta=np.array(problem.cm.theta, dtype=float),
        graphs=problem.graphs,
        segment=(seg.lo, seg.hi, seg.lo_edge, seg.hi_edge, lo_i, hi_i, s_best),
        best=best,
        xs=np.concatenate(xs),
        F=F,
        G=data[:, 2].copy(),
        Theta=data[:, 3:].copy(),
        gaps=np.concatenate(gaps),
        dip=np.concatenate(dip),
        anchor=np.concatenate(anchor),
        in_run=np.isin(np.arange(first), np.concatenate(anchor)),
        curved=frozenset(zip(*(a.tolist() for a in problem.graphs.theta_structure[0].nonzero()))),
    )
    return res, ref


def _barrier_start(seg: _Segment, n_uniform: int, side: str) -> int | None:
    """The inner node (index in ``seg``) of the barrier run at the ``side`` edge of ``seg``, or ``None``."""
    xs, fs = seg.xs, seg.fs
    gap = (seg.hi - seg.lo) / max(n_uniform - 1, 1) * (1.0 + 1e-9)
    if side == "hi":
        if not seg.hi_edge:
            return None
        near = np.flatnonzero(xs >= seg.hi - gap)
        start = max(int(near[0]) - 1, 0) if len(near) else len(xs) - 1
        run = fs[start:]
        return start if len(run) >= 2 and bool(np.all(np.diff(run) > 0.0)) else None
    if not seg.lo_edge:
        return None
    near = np.flatnonzero(xs <= seg.lo + gap)
    end = min(int(near[-1]) + 1, len(xs) - 1) if len(near) else 0
    run = fs[: end + 1]
    return end if len(run) >= 2 and bool(np.all(np.diff(run) < 0.0)) else None


def _failing(ref: ScanReference, low: np.ndarray, known: np.ndarray, skip: slice, v: float) -> np.ndarray:
    """Nodes not known exactly whose gaps' lower bounds are below ``v`` (all of them if a known gap fails).

    ``skip``: the gaps not checked (the window's).
    """
    lb = np.minimum(low[ref.gaps[:, 0]], low[ref.gaps[:, 1]])
    lb -= ref.dip
    barrier = ref.barrier
    lb[barrier] = low[ref.anchor[barrier]]
    fail = lb < v
    fail[skip] = False
    if not fail.any():
        return np.empty(0, dtype=int)
    gaps = ref.gaps.copy()
    gaps[barrier] = ref.anchor[barrier][:, None]
    nodes = np.unique(gaps[fail])
    unknown = nodes[~known[nodes]]
    return unknown if len(unknown) else nodes


def _values(problem: PlayerProblem, xs: np.ndarray, y: float) -> np.ndarray:
    """``f`` at ``xs`` by the vectorised Function of the next power-of-two size (few sizes, few builds)."""
    n = len(xs)
    size = 1 << max(2, (n - 1).bit_length())
    return problem.scan(np.concatenate([xs, np.full(size - n, xs[-1])]), y)[:n]


def continued_best_response(
    problem: PlayerProblem,
    y: float,
    reference: ScanReference,
    hint: float | None = None,
    rho: float | None = None,
    at_hint: tuple[float, float] | None = None,
) -> tuple[BestResponseResult | None, ScanReference | None, str]:
    """The global best response continued from a nearby full scan, or why a full scan is needed.

    See :class:`ScanReference` for the bound and for when it does not suffice.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem at the new point.
    y : float
        The opponent's probability there.
    reference : ScanReference
        The full scan continued.
    hint : float, optional
        Where the best response is expected (a certificate's candidate: at an equilibrium
        each player's own probability is its best response); the window is centred on the
        node nearest it in the reference's best interval (default: the reference's best node).
    rho : float, optional
        ``ρ`` at ``(hint, y)`` (in the game's order), when the caller computed it.
    at_hint : (float, float), optional
        ``f`` and ``f'`` at ``hint``, when the caller computed them (a certificate's KKT point).

    Returns
    -------
    result : BestResponseResult or None
        The best response; ``None`` when a full scan is needed.
    reference : ScanReference or None
        The reference with one more use (``None`` with ``result``).
    reason : str
        Why a full scan is needed (empty when continued).
    """
    t0 = time.perf_counter()
    ref = reference
    if problem.graphs is not ref.graphs or problem.player != ref.player:
        return None, None, "the game's graphs changed"
    if ref.uses >= CONTINUE_MAX_POINTS:
        return None, None, f"{CONTINUE_MAX_POINTS} points continued from one scan"
    dy = y - ref.y
    dth = problem.cm.theta - ref.theta
    changed = dth.nonzero()[0].tolist()
    if any((i, j) in ref.curved for i in changed for j in changed):
        return None, None, "the objective is not affine in the parameters that changed"
    tally = Tally()
    lo, hi, lo_edge, hi_edge, first, last, gap_shift = ref.segment
    centre = ref.best
    if hint is not None and lo <= hint <= hi:
        xl = ref.segment_xs
        k = bisect.bisect_left(xl, hint)
        centre = first + (k - 1 if k == len(xl) or (k > 0 and hint - xl[k - 1] < xl[k] - hint) else k)
    w0, w1 = max(first, centre - CONTINUE_WINDOW), min(last, centre + CONTINUE_WINDOW)
    window_gaps = slice(w0 - gap_shift, w1 - gap_shift)  # the gaps between the window's nodes
    if w0 < ref.safe[0] or w1 > ref.safe[1]:
        return None, None, "the best bracket touches the approach to an edge of D"
    wx = ref.xs[w0 : w1 + 1]
    wf = problem.scan(wx, y)
    tally.nfev += len(wx)
    pred = ref.F + ref.G * dy
    for i in changed:
        pred += ref.Theta[:, i] * dth[i]
    # The remainder of the prediction, measured at the centre; elsewhere it differs from that by at
    # most the allowance (and rounding).
    remainder = wf - pred[w0 : w1 + 1]
    r_c = float(remainder[centre - w0])
    if not math.isfinite(r_c):
        return None, None, "the objective is not finite next to the best response"
    allowance = np.abs(ref.G - ref.G[centre])
    allowance *= CONTINUE_ALLOWANCE * abs(dy)
    allowance += SCAN_RTOL * max(1.0, abs(float(wf[centre - w0])))
    remainder -= r_c
    if not (np.abs(remainder) <= allowance[w0 : w1 + 1]).all():
        return None, None, "the bound failed next to the best response"
    low = pred
    low += r_c
    low -= allowance
    wl = wf.tolist()
    j = wl.index(min(wl))
    if (j == 0 and w0 > first) or (j == len(wl) - 1 and w1 < last):
        return None, None, "the best node moved out of the window"
    if any(a < b for a, b in itertools.pairwise(wl[: j + 1])) or any(
        a > b for a, b in itertools.pairwise(wl[j:])
    ):
        return None, None, "the window holds a second scanned minimum"
    # The window as the polish's segment: its end nodes are the interval's ends only where they are.
    window = _Segment(lo, hi, lo_edge, hi_edge, wx, wf)
    scale = max(1.0, abs(wl[j]))
    out = None
    if hint is not None and 0 < j < len(wl) - 1 and wx[j - 1] < hint < wx[j + 1]:
        # At an equilibrium the player's own probability is stationary already: one evaluation shows it.
        if at_hint is None:
            f, g, _ = problem.derivatives(hint, y).tolist()
            tally.nfev, tally.ngev = tally.nfev + 1, tally.ngev + 1
        else:
            f, g = at_hint
        tally.nit += 1
        if math.isfinite(f) and abs(g) <= NEWTON_GRADIENT_RTOL * scale:
            out = (float(hint), f, 0.0, "converged")
    if out is None:
        out = _polish_newton(problem, y, window, j, scale, tally, hint)
    if isinstance(out, str):
        return None, None, f"the polish failed ({out})"
    v = out[1]
    low[w0 : w1 + 1] = wf
    # Every gap but the window's (exact, holding one scanned minimum, polished) must be bounded by v;
    # at once when the lowest node bound, less the largest interpolation term, is (window nodes >= v).
    if float(low.min()) >= v and all(
        min(low[a], low[b]) - d >= v for g, a, b, d in ref.valleys if not (w0 <= a and b <= w1)
    ):
        nodes = ()
    else:
        known = np.zeros(len(ref.xs), dtype=bool)
        known[w0 : w1 + 1] = True
        nodes = _failing(ref, low, known, window_gaps, v)
    if len(nodes):
        if known[nodes].all():
            return None, None, "a bracket could beat the continued best response"
        if len(nodes) > RESCAN_MAX_FRACTION * len(ref.xs):
            return None, None, "too many brackets could beat the continued best response"
        low[nodes] = _values(problem, ref.xs[nodes], y)
        known[nodes] = True
        tally.nfev += len(nodes)
        for x in ref.xs[nodes[ref.in_run[nodes]]]:
            if not problem.rho(float(x), y) < 1.0:
                return None, None, "a re-scanned node next to an edge of D left D"
        if not np.isfinite(low[nodes]).all() or len(_failing(ref, low, known, window_gaps, v)):
            return None, None, "a re-scanned bracket could beat the continued best response"
    known_rho = None if rho is None or hint is None else (float(hint), rho)
    res = _verdict(problem, y, _CONTINUED, t0, tally, (*out, window), wl[j], float(wx[j]), known_rho)
    if not res.success:
        return None, None, f"the continued best response is not verified ({res.status})"
    ref.uses += 1
    return res, ref, ""


class _ContinuedNewton(NewtonPolish):
    """How a continued search names itself in its results."""

    how = "continued scan + safeguarded Newton"


_CONTINUED = _ContinuedNewton()
