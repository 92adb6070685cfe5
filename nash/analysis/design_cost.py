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

from model import Game, check_int, resolve_sigma, resolve_truncation

from ..equilibrium import solve
from ..kkt import IPOPT_DEFAULTS
from .price_map import (
    DEFAULT_PRICE_BOUNDS,
    DESIGN_PARAMETERS,
    DesignError,
    EquilibriumMap,
    PriceCallback,
    check_bounds,
    check_free,
    no_start_error,
    start_prices,
)
from .results import CostDesignResult

__all__ = ["COST_TERMS", "design_for_cost"]

#: The terms a designer's cost may weight: both costs, their shared estimation part, both rates.
COST_TERMS = ("J1", "J2", "E", "rate1", "rate2")


def _check_cost(cost: Any) -> dict[str, float]:
    if not isinstance(cost, dict) or not cost:
        raise DesignError(f"cost must be a non-empty mapping of terms {list(COST_TERMS)} to weights, got {cost!r}")
    out = {}
    for k, w in cost.items():
        if k not in COST_TERMS:
            raise DesignError(f"cost term {k!r} is not one of {list(COST_TERMS)}")
        if isinstance(w, (bool, np.bool_)) or not isinstance(w, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(w)):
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
    max_iter: int = 100,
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
    names = check_free(game, free)
    lo, hi = check_bounds(bounds)
    max_iter = check_int("max_iter", max_iter, 1)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    start, u0, clipped = start_prices(game, names, lo, hi)
    inner = EquilibriumMap(game, names, sigma, truncation)
    cmap = _CostMap(inner, weights)
    c0 = cmap.value(u0)
    if not math.isfinite(c0):
        raise no_start_error(names, start, u0, clipped, (lo, hi))
    n = len(names)
    cb = PriceCallback("designer_cost", n, 1, cmap.value, cmap.gradient)
    u = ca.MX.sym("u", n)
    scale = max(1.0, abs(c0))
    solver = ca.nlpsol("design_cost", "ipopt", {"x": u, "f": cb(u) / scale},
                       {**IPOPT_DEFAULTS, "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-10,
                        "ipopt.acceptable_tol": 1e-8, "ipopt.max_iter": max_iter})
    sol = solver(x0=u0, lbx=[math.log(lo)] * n, ubx=[math.log(hi)] * n)
    st = solver.stats()
    u_best = np.array(sol["x"]).ravel()
    values = [(cmap.value(np.array(k)), k) for k, v in inner.cache.items() if v is not None]
    best_seen = min(values)
    if not math.isfinite(cmap.value(u_best)) or best_seen[0] < cmap.value(u_best):
        u_best = np.array(best_seen[1])
    prices = np.exp(u_best)
    designed = inner.game_at(u_best)
    eqs = [e for e in solve(designed, sigma=sigma, truncation=truncation).equilibria if e.certified]
    ref = inner.point(u_best)
    eq = min(eqs, key=lambda e: max(abs(e.p - ref[0].p), abs(e.q - ref[0].q))) if eqs and ref else None
    grad = cmap.gradient(u_best)
    at_bound = tuple(nm for nm, v in zip(names, u_best) if v <= math.log(lo) + 1e-9 or v >= math.log(hi) - 1e-9)
    # A price whose own player's probability is held at a bound moves nothing there: the cost is flat in it.
    held = ref[1].held if ref and ref[1] is not None else (None, None)
    flat = tuple(nm for nm in names if held[0 if nm == "lambda11" else 1] is not None and nm not in at_bound)
    free_grad = [abs(g) for nm, g in zip(names, grad) if nm not in at_bound]
    stationary = bool(free_grad) and max(free_grad) <= 1e-6 * scale or not free_grad
    return CostDesignResult(
        cost=tuple(weights.items()), free=tuple(names), start=tuple(float(v) for v in start),
        prices=tuple(float(v) for v in prices), start_value=c0,
        value=math.nan if eq is None else cmap.value(u_best),
        p=math.nan if eq is None else eq.p, q=math.nan if eq is None else eq.q,
        J1=math.nan if eq is None else eq.J1, J2=math.nan if eq is None else eq.J2,
        gradient=tuple(float(g) for g in grad), at_bound=at_bound, flat=flat, stationary=stationary,
        certified=eq is not None, status=str(st["return_status"]), nit=int(st.get("iter_count", 0)),
        inner_solves=inner.solves, inner_failures=inner.failures, wall_time_s=time.perf_counter() - t0,
        bounds=(lo, hi), clipped=clipped,
    )
