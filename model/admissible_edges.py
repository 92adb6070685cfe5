"""The edges of ``D`` along a line above the dense size: a scan of the exact test, each change located by a root-finder.

:func:`model.admissible.admissible_intervals` computes them from one generalised eigenvalue
problem up to ``model.admissible.DENSE_MAX_N`` states; above, :func:`scanned_intervals` does,
with no eigenvalue at all (the identity test of
:meth:`model.structured_stein.StructuredStein.level_test`).
"""

from __future__ import annotations

import math

import numpy as np

from .discretization import ErrorModel
from .structured_stein import structured_stein

__all__ = [
    "EDGE_AIM_SHORT",
    "EDGE_MAX_TRIES",
    "EDGE_SCAN",
    "EDGE_UNDECIDED_SHARE",
    "EDGE_UNDECIDED_XTOL",
    "EDGE_XTOL",
    "scanned_intervals",
]

#: Points per unit of the scan that brackets the edges of D along a line above the dense size.
EDGE_SCAN = 10
#: Width to which :func:`admissible_intervals` bisects an edge of ``D`` above the dense size.
EDGE_XTOL = 1e-10
#: Width at which :func:`_edge_between` closes a bracket whose failing end is a test that did
#: not decide: there ``ρ`` lies within the solve's reach of the level over a stretch (a flat
#: approach to the edge), so the edge is not determined more finely than that stretch.
EDGE_UNDECIDED_XTOL = 1e-6
#: ... or at this fraction of the distance from the passing end to the nearest point shown
#: outside, if that is wider.  The edge lies somewhere in that distance, and tries that do not
#: decide cannot narrow it; a finer bracket would only prove at most this share more of the
#: stretch inside, where on such games the costs cannot be computed either (the solves for Σ∞
#: need more digits than the test does), at a fraction of a second a try.
EDGE_UNDECIDED_SHARE = 0.02
#: Tries of :func:`_edge_between` at most (a bracket halves at least every three tries).
EDGE_MAX_TRIES = 200
#: Fraction of the distance to the extrapolated edge by which :func:`_edge_between` aims short,
#: so that its tries land inside (where ``g`` is informative) and close in geometrically.
EDGE_AIM_SHORT = 0.05


def scanned_intervals(model: ErrorModel, player: int, y: float, r: float) -> list[tuple[float, float]]:
    """:func:`model.admissible.admissible_intervals` above the dense size: the exact test scanned, each change located.

    The pencil of the dense route would be N(N+1)/2 square (1275 at n = 25).
    Here no eigenvalue is computed: ``ρ < r`` holds exactly when ``(I −
    L/r)⁻¹(I) ≻ 0`` (:meth:`~model.structured_stein.StructuredStein.level_test`,
    one preconditioned solve), so that test is sampled at :data:`EDGE_SCAN` +
    1 points and every change between neighbours is located by
    :func:`_edge_between`.  Every end returned passes the test, and lies
    within :data:`EDGE_XTOL` of a point that fails it (or, where the test cannot decide, within
    :data:`EDGE_UNDECIDED_XTOL` of such a point, or :data:`EDGE_UNDECIDED_SHARE` of the
    distance to the nearest point shown outside if that is wider; the stretch between the end
    and that undecided point is not scanned).  Unlike the dense route
    this can miss a component of ``D`` narrower than the scan's step.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.
    player : {1, 2}
        Whose probability varies along the line.
    y : float
        The opponent's fixed probability.
    r : float
        The level: the intervals keep ``ρ < r``.

    Returns
    -------
    list of (lo, hi)
        Disjoint, in increasing order; possibly empty.
    """
    s = structured_stein(model)

    def test(x: float) -> tuple[bool, float]:
        a, b = (x, y) if player == 1 else (y, x)
        with np.errstate(over="ignore", invalid="ignore"):
            return s.level_test(a, b, level=r)

    xs = np.linspace(0.0, 1.0, EDGE_SCAN + 1).tolist()
    tests = [test(x) for x in xs]
    ok = [t[0] for t in tests]
    out: list[tuple[float, float]] = []
    k = 0
    while k <= EDGE_SCAN:
        if not ok[k]:
            k += 1
            continue
        lo = (
            xs[k]
            if k == 0 or ok[k - 1]
            else _edge_between(test, xs[k], tests[k][1], xs[k - 1], tests[k - 1][1])
        )
        j = k
        while j < EDGE_SCAN and ok[j + 1]:
            j += 1
        hi = xs[j] if j == EDGE_SCAN else _edge_between(test, xs[j], tests[j][1], xs[j + 1], tests[j + 1][1])
        out.append((lo, hi))
        k = j + 1
    return out


def _edge_between(test, good: float, g_good: float, bad: float, g_bad: float) -> float:
    """The point nearest ``bad`` that passes ``test``, within :data:`EDGE_XTOL` of one that fails.

    ``test(x)`` returns the exact verdict and ``g(x) = 1/tr X``, which goes to zero
    linearly at the edge from inside (see
    :meth:`~model.structured_stein.StructuredStein.level_test`); outside, and right at
    the edge, ``g`` carries little information (it is flat there, or NaN where the solve
    does not decide, which counts as failing).  So each try aims at the root of ``g``
    extrapolated from the two passing points nearest the edge, stopping
    :data:`EDGE_AIM_SHORT` of the way short of it so that the try lands inside and the
    next extrapolation is closer still; with only one passing point, regula falsi
    through a decided failure.  Once the extrapolated root is within the tolerance, one
    try just past ``good`` closes the bracket.  Where a try would not shrink the bracket
    (the extrapolation stalls against an undecidable zone), or two tries have not
    halved it, one bisection.  The verdict, never ``g``, moves the ends.  Where ``g``
    is smooth an edge takes a handful of solves, against the ~30 of plain bisection
    from the scan's step to :data:`EDGE_XTOL`.  A bracket whose failing end did not
    decide is closed at :data:`EDGE_UNDECIDED_XTOL` instead, or at :data:`EDGE_UNDECIDED_SHARE`
    of the distance to the nearest point shown outside where that is wider (the edge is
    somewhere in that distance, out of the tests' reach).
    """
    tol = EDGE_XTOL * max(1.0, abs(good))
    tol_undecided = EDGE_UNDECIDED_XTOL * max(1.0, abs(good))
    shown_out = bad if math.isfinite(g_bad) else None  # the nearest point decided outside
    undecided = False  # whether bad is a try that did not decide
    prev: tuple[float, float] | None = None  # the passing point before good, with its g
    bad_moved = False  # whether the last try failed
    widths: list[float] = []
    for _ in range(EDGE_MAX_TRIES):
        width = abs(bad - good)
        reach = (
            tol_undecided
            if shown_out is None
            else max(tol_undecided, EDGE_UNDECIDED_SHARE * abs(shown_out - good))
        )
        if width <= tol or (undecided and width <= reach):
            break
        widths.append(width)
        lo, hi = min(good, bad) + 0.5 * tol, max(good, bad) - 0.5 * tol
        x = 0.5 * (good + bad)
        stalled = len(widths) > 2 and width > 0.5 * widths[-3]
        cand = None
        if not stalled and math.isfinite(g_good) and g_good > 0.0:
            if prev is not None and prev[1] > g_good:
                # The root of the line through the two passing points nearest the edge.
                root = good + (good - prev[0]) * g_good / (prev[1] - g_good)
                cand = good + (root - good) * (1.0 - EDGE_AIM_SHORT)
                if abs(root - good) <= tol:
                    cand = good + (bad - good) * min(1.0, 0.75 * tol / width)
            elif math.isfinite(g_bad) and g_bad < 0.0 and not bad_moved:
                # Regula falsi, not twice running from the same passing end: past the edge g is
                # nearly flat at a tiny negative value, and the next root would land next to bad.
                cand = good + (bad - good) * g_good / (g_good - g_bad)
        if cand is not None and (bad - cand) * (cand - good) > 0.0:
            x = min(max(cand, lo), hi)
        inside, g = test(x)
        bad_moved = not inside
        if inside:
            prev = (good, g_good) if math.isfinite(g) and g > 0.0 else None
            good, g_good = x, g
        else:
            bad, g_bad = x, (g if math.isfinite(g) and g < 0.0 else math.nan)
            undecided = not math.isfinite(g)
            if not undecided:
                shown_out = x
    return good
