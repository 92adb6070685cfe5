"""The polish of a scanned bracket: IPOPT, or a safeguarded Newton iteration on ``f'``.

Step 3 of :mod:`nash.best_response`: the scan (:mod:`nash.best_response.scan`) finds the
brackets of its best local minima on an admissible interval (a :class:`Segment`); a polish
refines one of them to rounding.  It is local: what makes the answer global is the scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .problem import PlayerProblem
from .results import Tally

__all__ = [
    "NEWTON_MAX_ITER",
    "Segment",
    "polish_ipopt",
    "polish_newton",
]

#: Iteration cap of the Newton polish (it halves the bracket at worst, so 60 steps reach rounding).
NEWTON_MAX_ITER = 60
#: The Newton polish stops when ``|f'|`` is below this, relative to the scale of ``f``.
NEWTON_GRADIENT_RTOL = 1e-14
#: A point where IPOPT stalled is accepted when ``|f'|`` is below this, relative: rounding level.
STALLED_GRADIENT_RTOL = 1e-9
#: Iterations of the golden-section search at most (each shrinks the bracket by 0.618).
GOLDEN_MAX_ITER = 200


@dataclass
class Segment:
    """One admissible interval and the scan on it, whose brackets a polish refines.

    Attributes
    ----------
    lo, hi : float
        The interval's ends.
    lo_edge, hi_edge : bool
        Whether that end is an edge of ``D`` (not of the box ``[0, 1]``).
    xs, fs : numpy.ndarray
        The scanned points where ``f`` is finite, and ``f`` there.
    data : numpy.ndarray or None
        The node data (:meth:`PlayerProblem.nodes`) at ``xs`` when the scan is kept.
    """

    lo: float
    hi: float
    lo_edge: bool
    hi_edge: bool
    xs: np.ndarray
    fs: np.ndarray
    data: np.ndarray | None = None


def polish_ipopt(
    problem: PlayerProblem, y: float, seg: Segment, i: int, scale: float, tally: Tally
) -> tuple[float, float, float, str] | str:
    """IPOPT from scanned point ``i``, a box-constrained NLP on the interval of ``seg``.

    Where IPOPT stalls at rounding level (e.g. ``Search_Direction_Becomes_Too_Small``) the
    point is accepted if it is stationary to rounding and inside the interval.

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    seg : Segment
        The admissible interval and its scan.
    i : int
        The scanned local minimum IPOPT starts from.
    scale : float
        ``max(1, |f|)`` at the best scanned point: the objective is scaled by it.
    tally : Tally
        Counts of iterations and evaluations, updated.

    Returns
    -------
    (x, f, multiplier, status) or str
        The polished point, or IPOPT's status if it failed.
    """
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


def polish_newton(
    problem: PlayerProblem,
    y: float,
    seg: Segment,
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
    not, so it converges in every case (quadratically once close).

    Parameters
    ----------
    problem : PlayerProblem
        The player's problem.
    y : float
        The opponent's probability.
    seg : Segment
        The admissible interval and its scan.
    i : int
        The scanned local minimum whose bracket is refined.
    scale : float
        ``max(1, |f|)`` at the best scanned point: the gradient tolerance is relative to it.
    tally : Tally
        Counts of iterations and evaluations, updated.
    x0 : float, optional
        A better start than ``x_i`` inside the bracket (not used at an end of the interval).

    Returns
    -------
    (x, f, multiplier, status) or str
        The refined point (``status`` ``"converged"``, ``"bound"`` or ``"golden_section"``), or
        why the refinement failed (``"non_finite"``, ``"max_iter"``).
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
