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
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from model import CostModel, spectral_radius

__all__ = [
    "IPOPT_DEFAULTS",
    "KKT_TOL",
    "KKTSystem",
    "cost_scale",
    "free_coordinates",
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
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.honor_original_bounds": "yes",
    "ipopt.max_iter": 200,
}

#: Relative natural residual below which a point counts as a KKT point.
KKT_TOL = 1e-9


def cost_scale(J1: float, J2: float) -> float:
    """``max(1, |J1|, |J2|)``; 1 when either is not finite."""
    if not (math.isfinite(J1) and math.isfinite(J2)):
        return 1.0
    return max(1.0, abs(J1), abs(J2))


def natural_residuals(x: np.ndarray, F: np.ndarray) -> np.ndarray:
    """``|x_i − Π[0,1](x_i − F_i)|`` for each coordinate (zero exactly at a KKT point)."""
    x = np.asarray(x, dtype=float)
    return np.abs(x - np.clip(x - np.asarray(F, dtype=float), 0.0, 1.0))


def free_coordinates(x: np.ndarray, F: np.ndarray) -> list[int]:
    """The coordinates not held at a bound (``x_i = 0`` with ``F_i ≥ 0``, ``x_i = 1`` with ``F_i ≤ 0``)."""
    return [i for i in range(len(x))
            if not ((x[i] == 0.0 and F[i] >= 0.0) or (x[i] == 1.0 and F[i] <= 0.0))]


def newton_step(F: np.ndarray, JF: np.ndarray, free: list[int]) -> np.ndarray | None:
    """Newton step ``d`` on ``F = 0`` over ``free`` (zero elsewhere); ``None`` if singular or not finite."""
    d = np.zeros(len(F))
    if not free:
        return d
    try:
        d[free] = np.linalg.solve(JF[np.ix_(free, free)], -F[free])
    except np.linalg.LinAlgError:
        return None
    return d if np.all(np.isfinite(d)) else None


class KKTSystem:
    """The first-order map of one cost model, evaluated as numbers.

    Parameters
    ----------
    cm : model.CostModel
    """

    def __init__(self, cm: CostModel) -> None:
        self.cm = cm
        self._costs = cm.costs
        self._kkt = cm.kkt
        self._i = {name: cm.costs.index_out(name) for name in cm.costs.name_out()}
        self._maps: dict[int, Any] = {}

    def F(self, p: float, q: float) -> np.ndarray:
        """``F = [∂J1/∂p, −∂J2/∂q]`` at ``(p, q)``."""
        out = self._costs(p, q)
        return np.array([float(out[self._i["dJ1_dp"]]), -float(out[self._i["dJ2_dq"]])])

    def F_and_scale(self, p: float, q: float) -> tuple[np.ndarray, float]:
        """``F`` and the cost scale at ``(p, q)`` from one call."""
        out = self._costs(p, q)
        F = np.array([float(out[self._i["dJ1_dp"]]), -float(out[self._i["dJ2_dq"]])])
        return F, cost_scale(float(out[self._i["J1"]]), float(out[self._i["J2"]]))

    def jacobian(self, p: float, q: float) -> tuple[np.ndarray, np.ndarray]:
        """``(F, JF)`` at ``(p, q)``."""
        F, JF = self._kkt(p, q)
        return np.array(F).ravel(), np.array(JF)

    def scale(self, p: float, q: float) -> float:
        """Cost scale ``max(1, |J1|, |J2|)``: residuals are compared relative to it."""
        return self.F_and_scale(p, q)[1]

    def natural_residual(self, p: float, q: float, relative: bool = True) -> float:
        """Largest natural residual at ``(p, q)``, divided by the cost scale if ``relative``."""
        F, s = self.F_and_scale(p, q)
        return float(np.max(natural_residuals([p, q], F / (s if relative else 1.0))))

    def grid(self, ps: np.ndarray, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``F`` (2×K) and the cost scale (K) at K points, in one vectorised call."""
        K = len(ps)
        fm = self._maps.get(K)
        if fm is None:
            fm = self._maps[K] = self._costs.map(K)
        out = fm(np.asarray(ps, dtype=float)[None, :], np.asarray(qs, dtype=float)[None, :])
        J1, J2, d1, d2 = (np.array(out[self._i[k]]).ravel() for k in ("J1", "J2", "dJ1_dp", "dJ2_dq"))
        with np.errstate(invalid="ignore", over="ignore"):
            scale = np.maximum.reduce([np.ones(K), np.abs(J1), np.abs(J2)])
        scale = np.where(np.isfinite(J1) & np.isfinite(J2), scale, 1.0)
        return np.vstack([d1, -d2]), scale

    def rho(self, p: float, q: float) -> float:
        return spectral_radius(self.cm.error_model, p, q)

    def accept(self, p: float, q: float, converged: bool, status: str) -> tuple[bool, str]:
        """Whether a solver's end point is a KKT point inside the admissible set, and why (not)."""
        if not converged:
            return False, f"solver did not converge ({status})"
        rho = self.rho(p, q)
        if not rho < 1.0:
            return False, f"converged to a point outside the admissible set (rho = {rho:.6g} >= 1): discarded"
        res = self.natural_residual(p, q)
        if res > KKT_TOL:
            return False, f"relative natural KKT residual {res:.3g} > {KKT_TOL:g}"
        return True, f"KKT point, natural residual {res:.2g}, rho = {rho:.6g}"

    def distance_estimate(self, p: float, q: float) -> float:
        """Max-norm of the Newton step on the free coordinates: an estimate of the distance to the KKT point."""
        F, JF = self.jacobian(p, q)
        d = newton_step(F, JF, free_coordinates(np.array([p, q]), F))
        return math.inf if d is None else float(np.max(np.abs(d)))

    def polish(self, p: float, q: float, tol: float = 1e-8) -> tuple[float, float]:
        """Finish an approximate KKT point on its active set.

        Interior-point and smoothed methods stop a hair inside an active bound,
        and the other coordinate then carries an error proportional to the
        coupling.  A coordinate within ``tol`` of a bound whose ``F`` points
        outwards is put on the bound; Newton steps on ``F = 0`` in the free
        coordinates finish the rest, staying in the box and in the admissible
        set.  The polished point is kept only if its natural residual is not
        larger.
        """
        x = np.array([p, q], dtype=float)
        F = self.F(x[0], x[1])
        y = x.copy()
        for i in range(2):
            if y[i] <= tol and F[i] >= -1e-6 * max(1.0, abs(F[i])):
                y[i] = 0.0
            elif y[i] >= 1.0 - tol and F[i] <= 1e-6 * max(1.0, abs(F[i])):
                y[i] = 1.0
        free = [i for i in range(2) if 0.0 < y[i] < 1.0]
        for _ in range(6):
            if not free:
                break
            Fy, JF = self.jacobian(y[0], y[1])
            d = newton_step(Fy, JF, free)
            if d is None:
                break
            z = np.clip(y + d, 0.0, 1.0)
            if not self.rho(z[0], z[1]) < 1.0:
                break
            y = z
            if np.max(np.abs(d)) <= 1e-15:
                break
        # Rounding makes residuals of 1e-15 incomparable: accept at that level too.
        if self.natural_residual(y[0], y[1]) <= max(self.natural_residual(x[0], x[1]), 1e-12):
            return float(y[0]), float(y[1])
        return float(x[0]), float(x[1])


@lru_cache(maxsize=32)
def kkt_system(cm: CostModel) -> KKTSystem:
    """The :class:`KKTSystem` of a cost model, built once (its grid maps are kept)."""
    return KKTSystem(cm)
