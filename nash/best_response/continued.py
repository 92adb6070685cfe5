"""The continued deviation search: a full scan kept, and nearby points answered from it.

A sweep's continued certificates (:func:`nash.certificate.continued_certificate`) search each
player's deviation at a warm point from the last full scan of the same branch:
:func:`referenced_best_response` makes the full scan
(:func:`~nash.best_response.scan.global_best_response`) and keeps it as a :class:`ScanReference`;
:func:`continued_best_response` bounds every node of it at the new point and evaluates only what
the bound cannot settle, or says why a full scan is needed.
"""

from __future__ import annotations

import bisect
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from .polish import NEWTON_GRADIENT_RTOL, Segment, polish_newton
from .problem import PlayerProblem
from .results import BestResponseResult, Tally
from .scan import SCAN_RTOL, GlobalScan, NewtonPolish, scan_and_polish, verdict

__all__ = [
    "CONTINUE_ALLOWANCE",
    "CONTINUE_MAX_POINTS",
    "CONTINUE_WINDOW",
    "RESCAN_MAX_FRACTION",
    "ScanReference",
    "continued_best_response",
    "referenced_best_response",
]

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

    Made by :func:`referenced_best_response`: the scan of
    :func:`~nash.best_response.scan.global_best_response` at the opponent's probability ``y_r``
    and cost parameters ``θ_r``, with, at every node ``x_j``, ``F_j = f(x_j)``, the slope
    ``F'_j`` and the sensitivities ``G_j = ∂f/∂y`` and ``Θ_j = ∂f/∂θ``.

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
    unevaluated : int
        Scanned points inside ``D`` whose cost the full scan could not compute, or did not try
        (next to an edge); every search continued from it leaves them out too, and counts them.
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
    unevaluated: int = 0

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
    """:func:`~nash.best_response.scan.global_best_response` by a full scan, kept for continuation.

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
    segments: list[Segment] = []
    res = scan_and_polish(method, problem, y, time.perf_counter(), segments)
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
        unevaluated=res.unevaluated,
    )
    return res, ref


def _barrier_start(seg: Segment, n_uniform: int, side: str) -> int | None:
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
    tally = Tally(unevaluated=ref.unevaluated)  # the full scan's uncovered points stay uncovered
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
    window = Segment(lo, hi, lo_edge, hi_edge, wx, wf)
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
        out = polish_newton(problem, y, window, j, scale, tally, hint)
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
    res = verdict(problem, y, _CONTINUED, t0, tally, (*out, window), wl[j], float(wx[j]), known_rho)
    if not res.success:
        return None, None, f"the continued best response is not verified ({res.status})"
    ref.uses += 1
    return res, ref, ""


class _ContinuedNewton(NewtonPolish):
    """How a continued search names itself in its results."""

    how = "continued scan + safeguarded Newton"


_CONTINUED = _ContinuedNewton()
