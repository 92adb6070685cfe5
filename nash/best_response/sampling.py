"""The global best response's scan: where it samples an admissible interval, and how it evaluates there.

:func:`scan_intervals` is step 2 of :mod:`nash.best_response`: uniform points on every admissible
interval and a geometric approach to each end that is an edge of ``D``, where the objective can
turn sharply (Σ∞ grows like 1/(1 − ρ)).  :mod:`nash.best_response.scan` polishes its best brackets.
"""

from __future__ import annotations

import numpy as np

from model.cache import memoized
from model.parallel import FORK_MIN_N, can_fork, spare_cpus

from .polish import Segment
from .problem import PlayerProblem
from .results import Tally

__all__ = ["EDGE_OFFSETS", "HELD_WITHIN", "scan_intervals"]


#: Relative offsets ``10^-2 .. 10^-8`` (one a decade) of the geometric approach to an edge of D.
EDGE_OFFSETS = 10.0 ** -np.arange(2, 9)
#: On an iterative backend, scan points nearer an edge of D than this fraction of the width (the
#: geometric approach from its second offset on, and the edge itself) are held back and tried
#: towards the edge (:func:`scan_intervals`); it lies between the first two offsets, so rounding never decides.
HELD_WITHIN = float(np.sqrt(EDGE_OFFSETS[0] * EDGE_OFFSETS[1]))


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


def scan_intervals(
    problem: PlayerProblem,
    y: float,
    intervals: list[tuple[float, float]],
    n: int,
    tally: Tally,
    keep: bool = False,
) -> list[Segment]:
    """Scan every admissible interval, its points in one call (with the node data when ``keep``).

    On a backend whose solves are iterative (:attr:`model.sigma.SigmaBackend.iterative`) the
    points nearer an edge of ``D`` than :data:`HELD_WITHIN` of the width are held back, and then
    evaluated towards the edge, as many at a time as there are CPUs free to solve them side by
    side.  After a batch with a point that cannot be evaluated the edge itself is tried: if it
    fails too, so would the points between (the solves grow harder towards the edge, each failure
    costing the full iteration cap), and they count as unevaluated, not tried; if it evaluates,
    they are all evaluated.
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
    for x, r, approaches in zip(xs, rows, held):
        for anchor, towards in approaches:
            if np.isfinite(r[anchor]).all():
                _approach_edge(evaluate, x, r, towards, problem.cm.game.n)
    tally.nfev += evaluate.count
    out = []
    for (lo, hi, le, he), x, r in zip(pts, xs, rows):
        ok = np.isfinite(r).all(axis=1)
        tally.unevaluated += int(len(ok) - np.count_nonzero(ok))
        if ok.any():
            out.append(Segment(lo, hi, le, he, x[ok], r[ok, 0], r[ok] if evaluate.nodes else None))
    return out


def _approach_edge(evaluate, x: np.ndarray, r: np.ndarray, towards: np.ndarray, n: int) -> None:
    """Fill the rows ``r[towards]`` (ordered towards an edge of D) as :func:`scan_intervals` says."""
    # As many points at a time as CPUs are free to solve them side by side (model.parallel): a
    # benign edge then costs what it costs in the batch, and a failing one at most that many solves.
    step = 1 + spare_cpus() if n >= FORK_MIN_N and can_fork() else 1
    for k in range(0, len(towards), step):
        some = towards[k : k + step]
        r[some] = evaluate(x[some])
        if np.isfinite(r[some]).all():
            continue
        rest = towards[k + step :]
        if len(rest):
            r[rest[-1:]] = evaluate(x[rest[-1:]])  # the edge itself
            if np.isfinite(r[rest[-1]]).all() and len(rest) > 1:
                r[rest[:-1]] = evaluate(x[rest[:-1]])  # the failure was not the edge's: try them all
        return


def _approach(
    x: np.ndarray, lo: float, hi: float, lo_edge: bool, hi_edge: bool
) -> list[tuple[int, np.ndarray]]:
    """The points of ``x`` nearer an edge of D than :data:`HELD_WITHIN` of the width, per edge:
    ``(anchor, towards)``, the indices ordered towards the edge and the point just before them."""
    width = hi - lo
    out = []
    if hi_edge:
        towards = np.flatnonzero(x > hi - HELD_WITHIN * width)
        if 0 < len(towards) and towards[0] > 0:
            out.append((int(towards[0]) - 1, towards))
    if lo_edge:
        towards = np.flatnonzero(x < lo + HELD_WITHIN * width)[::-1]
        if 0 < len(towards) and towards[0] < len(x) - 1:
            out.append((int(towards[0]) + 1, towards))
    return out


class _Evaluator:
    """The scan's objective (or node data, when kept) at a batch of points, with a count."""

    def __init__(self, problem: PlayerProblem, y: float, keep: bool) -> None:
        self.problem, self.y, self.nodes, self.count = problem, y, keep, 0

    def __call__(self, xs: np.ndarray) -> np.ndarray:
        """One row per point: the node data when kept, else ``f`` alone (one column)."""
        if not len(xs):
            return np.empty((0, 1))
        self.count += len(xs)
        if self.nodes:
            try:
                return self.problem.nodes(xs, self.y)
            except (RuntimeError, NotImplementedError):
                if self.count > len(xs):
                    raise  # rows of node data were kept already: the scan's rows must keep one width
                self.nodes = False  # a backend whose graph CasADi cannot differentiate in y, θ: nothing kept
        return np.asarray(self.problem.scan(xs, self.y), dtype=float).reshape(-1, 1)
