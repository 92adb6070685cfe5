"""The stacked first-order conditions of both players: the one kernel every solver shares.

An equilibrium ``x = (p, q)`` solves the mixed complementarity problem

    x ∈ [0, 1]² ⊥ F(x),    F = [∂J1/∂p, −∂J2/∂q]

(:attr:`model.CostModel.kkt`): ``F_i ≥ 0`` where ``x_i = 0``, ``F_i ≤ 0``
where ``x_i = 1``, ``F_i = 0`` inside.  Here, once for the equilibrium
methods and the certificates alike:

* the natural residual ``|x − Π[0,1](x − F)|``, per coordinate, and relative
  to the cost scale ``s = max(1, |J1|, |J2|)`` so that a game whose costs are
  multiplied by 1e4 is solved to the same digits;
* the coordinates a bound holds, and the Newton step on ``F = 0`` in the
  others — both the last step of every solver (:meth:`KKTSystem.polish`) and
  the certificate's estimate of the distance to the equilibrium;
* the IPOPT options every IPOPT solve in the package starts from.

The arithmetic at one point (the residuals, the held coordinates, the Newton
step, :class:`KKTPoint`) is :mod:`nash.kkt_point`; this module evaluates the
first-order map of a cost model (:class:`KKTSystem`) and walks it: the
Newton predictor, the polish on the active set, the acceptance test.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from model import CostModel, spectral_radius
from model.admissible import admissible_points
from model.cache import BoundedMemo
from model.cost_graphs import CostGraphs
from model.numeric import flat_function
from model.pace import Pace, running_clock

from .kkt_point import (
    PIVOT_RTOL,
    KKTPoint,
    clip_unit,
    cost_scale,
    free_coordinates,
    natural_residuals,
    newton_step,
)
from .names import SCREEN_GRID, SCREEN_GRID_LARGE, SCREEN_LARGE_N

__all__ = [
    "GRID_CHUNK",
    "GRID_CHUNK_LARGE",
    "IPOPT_DEFAULTS",
    "KKT_TOL",
    "PIVOT_RTOL",
    "KKTPoint",
    "KKTSystem",
    "cost_scale",
    "free_coordinates",
    "kkt_functions",
    "kkt_system",
    "natural_residuals",
    "newton_step",
]

#: IPOPT options of every solve in the package: quiet, and never outside the bounds
#: (``bound_relax_factor = 0``), because the bounds are edges of the admissible set.
IPOPT_DEFAULTS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": 0,
    # A NaN met on the way (a trial step past the edge of D, an overflowing derivative
    # at a huge h) is IPOPT's to handle and is reported in its status, not on stderr.
    "show_eval_warnings": False,
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.honor_original_bounds": "yes",
    "ipopt.max_iter": 200,
}

#: Relative natural residual below which a point counts as a KKT point.
KKT_TOL = 1e-9
#: Newton steps of the predictor at most.
PREDICT_MAX_STEPS = 30
#: The predictor stops when a step moves less than this (max-norm) ...
PREDICT_STEP_TOL = 1e-13
#: ... or the relative natural residual falls below this.
PREDICT_RESIDUAL_TOL = 1e-14
#: The polish puts a coordinate within this of a bound on the bound when ``F`` points outwards ...
POLISH_SNAP_TOL = 1e-8
#: ... with ``F`` allowed this far (relative) on the wrong side, which is rounding.
POLISH_SNAP_FTOL = 1e-6
#: Newton steps of the polish at most (it starts on the active set, next to the solution).
POLISH_MAX_STEPS = 6
#: The polish stops at this relative residual, or when a step moves less than this.
POLISH_TOL = 1e-15
#: Residuals below this are rounding and count as no worse than the start's.
ROUNDING_RESIDUAL = 1e-12
#: Grid sizes whose vectorised first-order map a :class:`KKTSystem` keeps.
GRID_SIZES_KEPT = 16
#: Points of one chunk of a grid evaluated under a command's clock (:meth:`KKTSystem.costs_at`): the
#: default screening grid's, and above :data:`~nash.names.SCREEN_LARGE_N` states its smaller one's.
GRID_CHUNK = SCREEN_GRID**2
GRID_CHUNK_LARGE = SCREEN_GRID_LARGE**2


class KKTSystem:
    """The first-order map of one cost model, evaluated as numbers.

    Parameters
    ----------
    cm : model.CostModel
        The cost model whose first-order map is evaluated.
    """

    def __init__(self, cm: CostModel) -> None:
        self.cm = cm
        point_flat, self._costs_flat = kkt_functions(cm.graphs)
        self._point = cm.bound_function(point_flat)
        self._costs = cm.bound_function(self._costs_flat)
        self._maps = BoundedMemo(GRID_SIZES_KEPT)
        self._last_rho: tuple[float, float, float] | None = None

    def at(self, p: float, q: float) -> KKTPoint:
        """Costs, ``F``, ``JF`` and the cost scale at ``(p, q)`` (one evaluation).

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        KKTPoint
        """
        v = self._point(p, q).tolist()
        J1, J2 = v[0], v[1]
        return KKTPoint(float(p), float(q), J1, J2, v[2], v[3], (v[4], v[5], v[6], v[7]), cost_scale(J1, J2))

    def F(self, p: float, q: float) -> np.ndarray:
        """``F = [∂J1/∂p, −∂J2/∂q]`` at ``(p, q)``.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        numpy.ndarray
            ``F``, 2 entries.
        """
        v = self._costs(p, q)
        return np.array([v[2], -v[3]])

    def F_and_scale(self, p: float, q: float) -> tuple[np.ndarray, float]:
        """``F`` and the cost scale at ``(p, q)`` from one evaluation.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        F : numpy.ndarray
            2 entries.
        scale : float
            :func:`cost_scale` of the costs there.
        """
        v = self._costs(p, q)
        return np.array([v[2], -v[3]]), cost_scale(float(v[0]), float(v[1]))

    def natural_residual(self, p: float, q: float, relative: bool = True) -> float:
        """Largest natural residual at ``(p, q)``, divided by the cost scale if ``relative``.

        Parameters
        ----------
        p, q : float
            The point.
        relative : bool
            Divide ``F`` by the cost scale first.

        Returns
        -------
        float
        """
        F, s = self.F_and_scale(p, q)
        return float(np.max(natural_residuals([p, q], F / (s if relative else 1.0))))

    def grid(
        self, ps: np.ndarray, qs: np.ndarray, what: str | None = None, advice: str | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``F`` and the cost scale at K points, in one vectorised evaluation (:meth:`costs_at`).

        Parameters
        ----------
        ps, qs : numpy.ndarray
            The points' coordinates, K each.
        what, advice : str, optional
            The grid and what would make it cheaper, for a refusal by the command's clock.

        Returns
        -------
        F : numpy.ndarray
            2×K.
        scale : numpy.ndarray
            K entries (1 where a cost is not finite).

        Raises
        ------
        ProblemSizeError
            While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
            command's time limit.
        """
        J1, J2, d1, d2 = self.costs_at(ps, qs, what, advice).T
        finite = np.isfinite(J1) & np.isfinite(J2)
        with np.errstate(invalid="ignore"):
            scale = np.where(finite, np.maximum(1.0, np.maximum(np.abs(J1), np.abs(J2))), 1.0)
        return np.vstack([d1, -d2]), scale

    def costs_at(
        self, ps: np.ndarray, qs: np.ndarray, what: str | None = None, advice: str | None = None
    ) -> np.ndarray:
        """``J1, J2, ∂J1/∂p, ∂J2/∂q`` at K points: one vectorised evaluation, or, while a command's
        clock runs (:mod:`model.pace`), chunks of :data:`GRID_CHUNK` points (:data:`GRID_CHUNK_LARGE`
        above :data:`~nash.names.SCREEN_LARGE_N` states), each measured against the command's limit.

        Parameters
        ----------
        ps, qs : numpy.ndarray
            The points' coordinates, K each.
        what : str, optional
            The grid, for a refusal (default ``"a grid of K points"``).
        advice : str, optional
            What would make it cheaper, for a refusal.

        Returns
        -------
        numpy.ndarray
            K×4; the same values either way (the evaluation is pointwise).

        Raises
        ------
        ProblemSizeError
            The measured pace would take the command past its limit.
        """
        ps, qs = np.asarray(ps, dtype=float), np.asarray(qs, dtype=float)
        K = len(ps)
        chunk = GRID_CHUNK_LARGE if self.cm.game.n > SCREEN_LARGE_N else GRID_CHUNK
        clock = running_clock()
        if clock is None or not math.isfinite(clock.limit) or K <= chunk:
            return self._mapped(K, ps, qs)
        pace = Pace(what or f"a grid of {K} points", K, advice=advice)
        out = np.empty((K, 4))
        for start in range(0, K, chunk):
            stop = min(start + chunk, K)
            # Every call has the chunk's size (the last one padded), so that one mapped function serves.
            idx = np.minimum(np.arange(start, start + chunk), K - 1)
            out[start:stop] = self._mapped(chunk, ps[idx], qs[idx])[: stop - start]
            pace.tick(stop)
        return out

    def _mapped(self, K: int, ps: np.ndarray, qs: np.ndarray) -> np.ndarray:
        fm = self._maps.get(K, lambda: self.cm.bound_function(self._costs_flat, K))
        self.cm.prefetch(zip(ps, qs), 1)
        return np.asarray(fm(ps, qs)).reshape(K, 4)

    def rho(self, p: float, q: float) -> float:
        """``ρ(p, q)``; the last point's value is kept, since solvers and certificates ask twice.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        float
        """
        last = self._last_rho
        if last is not None and last[0] == p and last[1] == q:
            return last[2]
        value = spectral_radius(self.cm.error_model, p, q)
        self._last_rho = (p, q, value)
        return value

    def inside(self, p: float, q: float) -> bool:
        """Whether ``(p, q)`` is in ``D``: ``ρ < 1`` where ``ρ`` is kept for the point, else the exact test
        that needs no eigenvalue (:func:`model.admissible.admissible_points`, one solve above n = 8, where ``ρ``
        costs several).

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        bool
            Proven inside (the test says no where it cannot prove it, at the edge of ``D``).
        """
        last = self._last_rho
        if last is not None and last[0] == p and last[1] == q:
            return last[2] < 1.0
        return bool(admissible_points(self.cm.error_model, [p], [q])[0])

    def distance_estimate(self, p: float, q: float) -> float:
        """Max-norm of the Newton step on the free coordinates: an estimate of the distance to the KKT point.

        Parameters
        ----------
        p, q : float
            The point.

        Returns
        -------
        float
            ``inf`` where the Newton matrix is singular.
        """
        d = self.at(p, q).newton_step()
        return math.inf if d is None else max(abs(d[0]), abs(d[1]))

    def predict(self, p: float, q: float, max_steps: int = PREDICT_MAX_STEPS) -> KKTPoint | None:
        """Projected Newton steps on ``F = 0`` from ``(p, q)``: the KKT point they reach, or ``None``.

        Each step solves the linearised conditions on the coordinates no bound
        holds (re-evaluated every step, so that a bound can become active or
        free) and is projected on the box.  Only the end point is checked to
        lie in the admissible set (one ρ evaluation costs more than a Newton
        step here).  It is the cheap predictor that warm-starts IPOPT and tells
        which start points lead to an equilibrium already found; it decides
        nothing by itself.

        Parameters
        ----------
        p, q : float
            The start.
        max_steps : int
            Newton steps at most.

        Returns
        -------
        KKTPoint or None
            The end point if it is a KKT point (relative residual at most
            :data:`KKT_TOL`) inside ``D``, else ``None``.
        """
        here = self.at(p, q)
        for _ in range(max_steps):
            d = here.newton_step()
            if d is None:
                return None
            here = self.at(clip_unit(here.p + d[0]), clip_unit(here.q + d[1]))
            if not here.finite:
                return None
            if max(abs(d[0]), abs(d[1])) <= PREDICT_STEP_TOL or here.residual <= PREDICT_RESIDUAL_TOL:
                break
        if here.residual > KKT_TOL or not self.inside(here.p, here.q):
            return None
        return here

    def polish(self, p: float, q: float, tol: float = POLISH_SNAP_TOL) -> tuple[float, float, KKTPoint]:
        """Finish an approximate KKT point on its active set.

        Interior-point and smoothed methods stop a hair inside an active bound,
        and the other coordinate then carries an error proportional to the
        coupling.  A coordinate within ``tol`` of a bound whose ``F`` points
        outwards is put on the bound; Newton steps on ``F = 0`` in the free
        coordinates finish the rest, staying in the box.  The polished point is
        kept only if it lies in the admissible set and its natural residual is
        not larger.

        Parameters
        ----------
        p, q : float
            The approximate KKT point.
        tol : float
            Distance to a bound within which a coordinate is put on it.

        Returns
        -------
        p, q : float
            The polished point (the start if polishing did not improve it).
        point : KKTPoint
            The first-order map there.
        """
        start = self.at(p, q)

        def snap(x: float, f: float) -> float:
            if x <= tol and f >= -POLISH_SNAP_FTOL * max(1.0, abs(f)):
                return 0.0
            if x >= 1.0 - tol and f <= POLISH_SNAP_FTOL * max(1.0, abs(f)):
                return 1.0
            return x

        y = (snap(start.p, start.F1), snap(start.q, start.F2))
        free = (0.0 < y[0] < 1.0, 0.0 < y[1] < 1.0)
        here = start if y == (start.p, start.q) else self.at(*y)
        for _ in range(POLISH_MAX_STEPS):
            if not (free[0] or free[1]) or here.residual <= POLISH_TOL:
                break
            d = here.newton_step(free)
            if d is None:
                break
            here = self.at(clip_unit(here.p + d[0]), clip_unit(here.q + d[1]))
            if max(abs(d[0]), abs(d[1])) <= POLISH_TOL:
                break
        # Rounding makes residuals that small incomparable: accept at that level too.
        if (
            here is not start
            and here.finite
            and here.residual <= max(start.residual, ROUNDING_RESIDUAL)
            and self.inside(here.p, here.q)
        ):
            return here.p, here.q, here
        return float(p), float(q), start

    def accept(
        self, p: float, q: float, converged: bool, status: str, point: KKTPoint | None = None
    ) -> tuple[bool, str]:
        """Whether a solver's end point is a KKT point inside the admissible set, and why (not).

        Parameters
        ----------
        p, q : float
            The end point.
        converged : bool
            Whether the solver reported convergence.
        status : str
            The solver's status, quoted when it did not converge.
        point : KKTPoint, optional
            The first-order map at the point, if already evaluated.

        Returns
        -------
        accepted : bool
        reason : str
        """
        if not converged:
            return False, f"solver did not converge ({status})"
        rho = self.rho(p, q)
        if not rho < 1.0:
            return False, f"converged to a point outside the admissible set (rho = {rho:.6g} >= 1): discarded"
        res = (point if point is not None else self.at(p, q)).residual
        if res > KKT_TOL:
            return False, f"relative natural KKT residual {res:.3g} > {KKT_TOL:g}"
        return True, f"KKT point, natural residual {res:.2g}, rho = {rho:.6g}"


def kkt_functions(graphs: CostGraphs) -> tuple[ca.Function, ca.Function]:
    """The flat ``(p, q, theta)`` Functions a :class:`KKTSystem` evaluates, built once per graph structure.

    Parameters
    ----------
    graphs : model.CostGraphs
        The graphs of one structure and backend.

    Returns
    -------
    point : casadi.Function
        ``(J1, J2, F, JF)`` with ``JF`` row by row.
    costs : casadi.Function
        ``(J1, J2, ∂J1/∂p, ∂J2/∂q)``.
    """
    return graphs.persistent("kkt_functions", lambda: _build_kkt_functions(graphs))


def _build_kkt_functions(graphs: CostGraphs) -> tuple[ca.Function, ca.Function]:
    sym = graphs.symbol
    p, q, theta = sym.sym("p"), sym.sym("q"), sym.sym("theta", graphs.n_theta)
    args = {"p": p, "q": q, "theta": theta}
    pt = graphs.point.call(args)
    # JF transposed in the flat vector so that it reads row by row.
    point = flat_function(
        "kkt_point", [p, q, theta], [pt["J1"], pt["J2"], pt["F"], pt["JF"].T], ["p", "q", "theta"]
    )
    c = graphs.costs.call(args)
    costs = flat_function(
        "costs_flat", [p, q, theta], [c["J1"], c["J2"], c["dJ1_dp"], c["dJ2_dq"]], ["p", "q", "theta"]
    )
    return point, costs


def kkt_system(cm: CostModel) -> KKTSystem:
    """The :class:`KKTSystem` of a cost model, built once and kept with it (its grid maps too).

    Parameters
    ----------
    cm : model.CostModel
        The cost model.

    Returns
    -------
    KKTSystem
    """
    return cm.derived("kkt_system", lambda: KKTSystem(cm))
