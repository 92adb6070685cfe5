"""The other designer's problem: the free prices that minimise a linear cost of the certified equilibrium.

Minimise ``Σ w_k m_k`` over ``m = (J1, J2, E, 1 − p*, 1 − q*)`` (``E = J̃* +
tr(Λ̃ Σ∞)`` the estimation part both players share) over the free prices, by
IPOPT with the gradient from the inner map of :mod:`.price_map` (the chain
rule through ``dp*/dθ``, ``dq*/dθ``, ``dJ1/dθ``, ``dJ2/dθ``) and a
limited-memory Hessian, in log-prices.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from model import Game

from ..kkt import IPOPT_DEFAULTS
from ..names import COST_TERMS, DESIGN_COST_MAX_ITER
from .price_callback import PriceCallback
from .price_map import (
    DEFAULT_PRICE_BOUNDS,
    DESIGN_PARAMETERS,
    DesignError,
    EquilibriumMap,
    design_start,
)
from .results import CostDesignResult

__all__ = ["COST_TERMS", "design_for_cost"]

#: IPOPT's tolerances on the designer's cost (relative: the cost is divided by its size at the start).
OUTER_TOL = 1e-10
OUTER_ACCEPTABLE_TOL = 1e-8
#: The cost counts as minimised when every free price's derivative is below this, relative to the cost.
STATIONARY_RTOL = 1e-6


def _check_cost(cost: Any) -> dict[str, float]:
    if not isinstance(cost, dict) or not cost:
        raise DesignError(
            f"cost must be a non-empty mapping of terms {list(COST_TERMS)} to weights, got {cost!r}"
        )
    out = {}
    for k, w in cost.items():
        if k not in COST_TERMS:
            raise DesignError(f"cost term {k!r} is not one of {list(COST_TERMS)}")
        if (
            isinstance(w, (bool, np.bool_))
            or not isinstance(w, (int, float, np.integer, np.floating))
            or not math.isfinite(float(w))
        ):
            raise DesignError(f"weight of {k} must be a finite number, got {w!r}")
        out[k] = float(w)
    return out


class _CostMap:
    """Log-prices ``u`` → the designer's cost at the certified equilibrium, and its gradient."""

    def __init__(self, inner: EquilibriumMap, weights: dict[str, float]) -> None:
        self.inner, self.weights = inner, weights

    def terms(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``(m, dm/du)`` for ``m = (J1, J2, E, 1 − p*, 1 − q*)``, or ``None`` without an equilibrium."""
        v = self.inner.point(u)
        if v is None or v[1] is None:
            return None
        eq, sens = v[0], v[1]
        g = self.inner.game_at(u)
        c = g.cost_scale
        lam = np.exp(np.asarray(u, dtype=float))
        comm = c * (g.lambda11 * (1 - eq.p) + g.lambda12 * (1 - eq.q))
        m = np.array([eq.J1, eq.J2, eq.J1 - comm, 1 - eq.p, 1 - eq.q])
        # d(comm)/dθ: the explicit price term of lambda11 and the moves of p*, q*.
        dcomm = c * (-g.lambda11 * sens.dp - g.lambda12 * sens.dq)
        dcomm = dcomm + np.array([c * (1 - eq.p) if n == "lambda11" else 0.0 for n in self.inner.names])
        dm = np.vstack([sens.dJ1, sens.dJ2, sens.dJ1 - dcomm, -sens.dp, -sens.dq]) * lam[None, :]
        return m, dm

    def value(self, u: np.ndarray) -> float:
        t = self.terms(u)
        if t is None:
            return math.nan
        w = np.array([self.weights.get(k, 0.0) for k in COST_TERMS])
        return float(w @ t[0])

    def gradient(self, u: np.ndarray) -> np.ndarray:
        t = self.terms(u)
        if t is None:
            return np.full(len(u), np.nan)
        w = np.array([self.weights.get(k, 0.0) for k in COST_TERMS])
        return w @ t[1]


def design_for_cost(
    game: Game,
    cost: dict[str, float],
    free: Sequence[str] = DESIGN_PARAMETERS,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    bounds: tuple[float, float] = DEFAULT_PRICE_BOUNDS,
    max_iter: int = DESIGN_COST_MAX_ITER,
) -> CostDesignResult:
    """The free prices that minimise a designer's linear cost of the certified equilibrium.

    Parameters
    ----------
    game : Game
        Its prices are the starting point.
    cost : dict
        Weights of the terms :data:`COST_TERMS`: ``J1``, ``J2``, ``E`` (the
        estimation part ``J̃* + tr(Λ̃ Σ∞)``), ``rate1 = 1 − p*``, ``rate2 = 1 − q*``;
        e.g. ``{"E": 1, "rate1": 20, "rate2": 20}`` trades estimation quality for network load.
    free, sigma, truncation, bounds, max_iter
        As in :func:`design`.

    Returns
    -------
    CostDesignResult
        The prices, the re-solved certified equilibrium there and the cost, and
        whether the optimum is interior (zero gradient) or on a bound of the prices.

    Raises
    ------
    DesignError
        An unknown term or a weight that is not finite; as :func:`design` for ``free`` and ``bounds``.
    """
    t0 = time.perf_counter()
    weights = _check_cost(cost)
    ds = design_start(game, free, bounds, max_iter, sigma, truncation)
    names, inner = ds.names, ds.inner
    cmap = _CostMap(inner, weights)
    c0 = cmap.value(ds.u0)
    if not math.isfinite(c0):
        raise ds.no_start_error()
    n = len(names)
    cb = PriceCallback("designer_cost", n, 1, cmap.value, cmap.gradient)
    u = ca.MX.sym("u", n)
    scale = max(1.0, abs(c0))
    solver = ca.nlpsol(
        "design_cost",
        "ipopt",
        {"x": u, "f": cb(u) / scale},
        {
            **IPOPT_DEFAULTS,
            "ipopt.hessian_approximation": "limited-memory",
            "ipopt.tol": OUTER_TOL,
            "ipopt.acceptable_tol": OUTER_ACCEPTABLE_TOL,
            "ipopt.max_iter": ds.max_iter,
        },
    )
    lbx, ubx = ds.log_bounds
    sol = solver(x0=ds.u0, lbx=lbx, ubx=ubx)
    st = solver.stats()
    u_best = ds.best_solved(np.array(sol["x"]).ravel(), cmap.value)
    prices = np.exp(u_best)
    eqs = ds.resolved(u_best)
    ref = inner.point(u_best)
    eq = min(eqs, key=lambda e: max(abs(e.p - ref[0].p), abs(e.q - ref[0].q))) if eqs and ref else None
    grad = cmap.gradient(u_best)
    at_bound = ds.at_bound(u_best)
    # A price whose own player's probability is held at a bound moves nothing there: the cost is flat in it.
    held = ref[1].held if ref and ref[1] is not None else (None, None)
    flat = tuple(nm for nm in names if held[DESIGN_PARAMETERS.index(nm)] is not None and nm not in at_bound)
    free_grad = [abs(g) for nm, g in zip(names, grad) if nm not in at_bound]
    stationary = bool(free_grad) and max(free_grad) <= STATIONARY_RTOL * scale or not free_grad
    return CostDesignResult(
        cost=tuple(weights.items()),
        free=tuple(names),
        start=tuple(float(v) for v in ds.start),
        prices=tuple(float(v) for v in prices),
        start_value=c0,
        value=math.nan if eq is None else cmap.value(u_best),
        p=math.nan if eq is None else eq.p,
        q=math.nan if eq is None else eq.q,
        J1=math.nan if eq is None else eq.J1,
        J2=math.nan if eq is None else eq.J2,
        gradient=tuple(float(g) for g in grad),
        at_bound=at_bound,
        flat=flat,
        stationary=stationary,
        certified=eq is not None,
        status=str(st["return_status"]),
        nit=int(st.get("iter_count", 0)),
        inner_solves=inner.solves,
        inner_failures=inner.failures,
        wall_time_s=time.perf_counter() - t0,
        bounds=ds.bounds,
        clipped=ds.clipped,
    )
