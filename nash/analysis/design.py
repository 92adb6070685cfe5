"""Inverse design of the communication prices: which ``λ11``, ``λ22`` make the equilibrium transmit at given rates.

A bilevel problem.  The inner map (:class:`.price_map.EquilibriumMap`) takes
the free prices to the certified equilibrium of the game with those prices and
its derivatives by the implicit function theorem.  The outer problem is
the least-squares fit of the transmission rates ``(1 − p*, 1 − q*)`` to the
target,

    min_u  ½ ‖(1 − p*(e^u), 1 − q*(e^u)) − target‖²,     u = log λ_free ∈ [log lo, log hi],

solved by IPOPT as a Gauss–Newton method (the residual a variable, its
definition a constraint, the Hessian that of ``½‖r‖²`` alone), the inner map a
``casadi.Callback`` that supplies its Jacobian from the sensitivity
(``dλ/du = λ``).

A probability held at a bound is replaced by its virtual Newton position (see
:mod:`.price_map`).  The reported rates are always the re-solved
equilibrium's own.  Log-prices
keep ``λ > 0`` and make steps relative.  The answer is re-solved from scratch
and certified; a target the prices cannot reach is reported with the closest
reachable rates (the least-squares optimum).

:func:`reachable_rates` maps a log grid of the prices to their equilibria's
rates (the design figure draws them).  The other designer's problem, a cost
of the equilibrium, is :func:`nash.analysis.design_cost.design_for_cost`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from model import Game, with_parameters
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_int

from ..equilibrium import solve
from ..kkt import IPOPT_DEFAULTS
from ..names import DESIGN_MAX_ITER
from .price_callback import PriceCallback
from .price_map import (
    DEFAULT_PRICE_BOUNDS,
    DESIGN_PARAMETERS,
    MAX_INNER_FAILURES,
    DesignError,
    check_bounds,
    check_free,
    design_start,
)
from .results import DesignResult, ReachableRates

__all__ = [
    "DEFAULT_PRICE_BOUNDS",
    "DESIGN_PARAMETERS",
    "RATE_TOL",
    "DesignError",
    "design",
    "reachable_rates",
]

#: A target is reached when every rate is within this of it.
RATE_TOL = 1e-6
#: Values of each free price on the grid of :func:`reachable_rates` (the design figure's).
REACHABLE_POINTS = 12
#: IPOPT's tolerance on the outer least-squares problem: the rates are wanted to rounding.
OUTER_TOL = 1e-14
#: ... and the level IPOPT may stop at when it cannot reach that.
OUTER_ACCEPTABLE_TOL = 1e-12


def _check_target(target: Any) -> tuple[float, float]:
    try:
        r1, r2 = target
        r1, r2 = float(r1), float(r2)
    except (TypeError, ValueError):
        raise DesignError(
            f"target must be a pair of transmission rates (1 - p*, 1 - q*), got {target!r}"
        ) from None
    for i, r in enumerate((r1, r2), start=1):
        if not (math.isfinite(r) and 0.0 < r < 1.0):
            raise DesignError(
                f"target rate of player {i} must be in (0, 1) (the probability of transmitting at a "
                f"step, strictly between never and always), got {r}"
            )
    return r1, r2


def design(
    game: Game,
    target: Sequence[float],
    free: Sequence[str] = DESIGN_PARAMETERS,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    bounds: tuple[float, float] = DEFAULT_PRICE_BOUNDS,
    max_iter: int = DESIGN_MAX_ITER,
) -> DesignResult:
    """The communication prices whose certified equilibrium transmits at the target rates.

    Parameters
    ----------
    game : Game
        The game; its prices are the starting point.
    target : (float, float)
        Transmission rates ``(1 − p*, 1 − q*)``, each in ``(0, 1)``.
    free : sequence of str
        The prices to move: ``lambda11`` and/or ``lambda22``.
    sigma, truncation
        Σ∞ backend.
    bounds : (float, float)
        Lower and upper bound of every free price (``0 < lo < hi``).
    max_iter : int
        IPOPT iterations of the outer problem.

    Returns
    -------
    DesignResult
        The prices, the re-solved and certified equilibrium, the rates it
        transmits at, whether the target was reached (within
        :data:`RATE_TOL`) and, if not, the closest reachable rates.

    Raises
    ------
    DesignError
        A target outside ``(0, 1)``, a free parameter that cannot move the
        rates, bad bounds.
    ParameterError
        A free parameter that does not exist (the message names the prices design moves).
    NoEquilibriumError
        No certified equilibrium at the starting prices: the game's own, clipped
        to ``bounds`` (the message says which were clipped).

    Examples
    --------
    >>> from model import load_game
    >>> d = design(load_game("examples/scalar.toml"), target=(0.5, 0.5))   # doctest: +SKIP
    >>> d.prices, d.rates, d.reached                                       # doctest: +SKIP
    """
    t0 = time.perf_counter()
    r_target = np.array(_check_target(target))
    ds = design_start(game, free, bounds, max_iter, sigma, truncation)
    names, (lo, hi), inner = ds.names, ds.bounds, ds.inner
    if inner.point(ds.u0) is None:
        raise ds.no_start_error()
    cb = PriceCallback("rates", len(names), 2, inner.rates, inner.jacobian)
    n = len(names)
    # Gauss-Newton in IPOPT: the residual r is a variable, r = R(u) - target a constraint whose Jacobian
    # comes from the sensitivity, and the Hessian of the Lagrangian is that of 0.5 |r|^2 alone (the
    # curvature of the equilibrium map, which nothing supplies, is left out), as nash.equilibrium.mcp
    # leaves out the constraints' curvature.
    u = ca.MX.sym("u", n)
    r = ca.MX.sym("r", 2)
    x = ca.vertcat(u, r)
    xs, lam_f, lam_g = ca.SX.sym("x", n + 2), ca.SX.sym("lam_f"), ca.SX.sym("lam_g", 2)
    H = ca.diag(ca.vertcat(ca.SX.zeros(n), lam_f * ca.SX.ones(2)))
    hess = ca.Function(
        "nlp_hess_l",
        [xs, ca.SX.sym("p", 0), lam_f, lam_g],
        [ca.triu(ca.sparsify(H))],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    solver = ca.nlpsol(
        "design",
        "ipopt",
        {"x": x, "f": 0.5 * ca.sumsqr(r), "g": cb(u) - ca.DM(r_target) - r},
        {
            **IPOPT_DEFAULTS,
            "hess_lag": hess,
            "ipopt.tol": OUTER_TOL,
            "ipopt.acceptable_tol": OUTER_ACCEPTABLE_TOL,
            "ipopt.max_iter": ds.max_iter,
            "ipopt.mu_strategy": "adaptive",
        },
    )
    r0 = inner.rates(ds.u0) - r_target
    lbx, ubx = ds.log_bounds
    sol = solver(
        x0=[*ds.u0, *r0], lbx=lbx + [-math.inf] * 2, ubx=ubx + [math.inf] * 2, lbg=[0.0, 0.0], ubg=[0.0, 0.0]
    )
    st = solver.stats()
    u_best = ds.best_solved(
        np.array(sol["x"]).ravel()[:n], lambda u: float(np.linalg.norm(inner.rates(u) - r_target))
    )
    prices = np.exp(u_best)
    eqs = ds.resolved(u_best)
    eq = min(eqs, key=lambda e: max(abs(1 - e.p - r_target[0]), abs(1 - e.q - r_target[1]))) if eqs else None
    rates = (math.nan, math.nan) if eq is None else (1.0 - eq.p, 1.0 - eq.q)
    error = float(np.max(np.abs(np.array(rates) - r_target))) if eq is not None else math.inf
    reached = error <= RATE_TOL
    at_bound = ds.at_bound(u_best)
    if eq is None:
        message = "the designed game has no certified equilibrium when re-solved"
    elif reached:
        message = (
            f"target reached: rates within {error:.1e} of the target, equilibrium re-solved and certified"
        )
    else:
        # A price on its bound limits the answer: it is the closest within the bounds, not the closest at all.
        within = f" within the price bounds [{lo:g}, {hi:g}]" if at_bound else ""
        why = f"; {', '.join(at_bound)} at a bound (wider bounds may come closer)" if at_bound else ""
        if inner.failures >= MAX_INNER_FAILURES:
            why += (
                f"; stopped after {inner.failures} prices without a certified equilibrium on the way "
                "(the region the target asks for has none)"
            )
        message = (
            f"target NOT reachable with {', '.join(names)} free: the closest reachable rates{within} are "
            f"({rates[0]:.6g}, {rates[1]:.6g}), {error:.3g} from the target{why}"
        )
    return DesignResult(
        target=(float(r_target[0]), float(r_target[1])),
        free=tuple(names),
        start=tuple(float(v) for v in ds.start),
        prices=tuple(float(v) for v in prices),
        p=math.nan if eq is None else eq.p,
        q=math.nan if eq is None else eq.q,
        J1=math.nan if eq is None else eq.J1,
        J2=math.nan if eq is None else eq.J2,
        rates=rates,
        error=error,
        reached=reached,
        certified=eq is not None,
        at_bound=at_bound,
        message=message,
        status=str(st["return_status"]),
        nit=int(st.get("iter_count", 0)),
        inner_solves=inner.solves,
        inner_failures=inner.failures,
        wall_time_s=time.perf_counter() - t0,
        bounds=(lo, hi),
        clipped=ds.clipped,
        path=tuple(
            (tuple(float(math.exp(v)) for v in k), (1.0 - v[0].p, 1.0 - v[0].q))
            for k, v in inner.cache.items()
            if v is not None
        ),
    )


def reachable_rates(
    game: Game,
    free: Sequence[str],
    bounds: tuple[float, float] = DEFAULT_PRICE_BOUNDS,
    points: int = REACHABLE_POINTS,
    sigma: str = "auto",
    truncation: int | None = None,
) -> ReachableRates:
    """The rates ``(1 − p*, 1 − q*)`` of the certified equilibria on a log grid of the free prices.

    ``points`` log-spaced values of each free price in ``bounds`` (``points**len(free)`` equilibrium
    solves); at prices with several certified equilibria the first is kept, at prices with none nothing.

    Parameters
    ----------
    game : Game
    free : sequence of str
        The prices that vary (:data:`~nash.names.DESIGN_PARAMETERS`).
    bounds : (float, float)
        The range of every free price.
    points : int
        Values of each free price.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.

    Returns
    -------
    ReachableRates
        Iterates as ``(prices, rates)`` pairs, ``prices`` in the order of ``free``.

    Raises
    ------
    DesignError
        ``free`` or ``bounds`` as in :func:`design`.
    """
    t0 = time.perf_counter()
    names = check_free(game, free)
    lo, hi = check_bounds(bounds)
    points = check_int("points", points, 1)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    axes = [np.geomspace(lo, hi, points) for _ in names]
    mesh = np.meshgrid(*axes, indexing="ij")
    prices, rates = [], []
    for idx in np.ndindex(*mesh[0].shape):
        values = {n: float(m[idx]) for n, m in zip(names, mesh)}
        eqs = [
            e
            for e in solve(with_parameters(game, values), sigma=sigma, truncation=truncation).equilibria
            if e.certified
        ]
        for e in eqs[:1]:
            prices.append(tuple(values.values()))
            rates.append((1.0 - e.p, 1.0 - e.q))
    return ReachableRates(
        free=tuple(names),
        bounds=(lo, hi),
        points=points,
        prices=tuple(prices),
        rates=tuple(rates),
        missing=mesh[0].size - len(rates),
        wall_time_s=time.perf_counter() - t0,
    )
