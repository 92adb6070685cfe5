"""Inverse design of the communication prices: which ``λ11``, ``λ22`` make the equilibrium transmit at given rates.

A bilevel problem.  The inner map takes the free prices to the certified
equilibrium of the game with those prices (:func:`nash.solve`; where the game
has several, the one nearest the previous answer) and its derivatives by the
implicit function theorem (:func:`nash.sensitivity`).  The outer problem is
the least-squares fit of the transmission rates ``(1 − p*, 1 − q*)`` to the
target,

    min_u  ½ ‖(1 − p*(e^u), 1 − q*(e^u)) − target‖²,     u = log λ_free ∈ [log lo, log hi],

solved by IPOPT as a Gauss–Newton method (the residual a variable, its
definition a constraint, the Hessian that of ``½‖r‖²`` alone), the inner map a
``casadi.Callback`` that supplies its Jacobian from the sensitivity
(``dλ/du = λ``).

A probability held at a bound (``p* = 0`` with ``F1 > 0``: player 1 always
transmits) does not move with the prices, so its derivative is zero and the
outer problem would stall there.  The inner map therefore reports, for a held
coordinate, the *virtual* position one Newton step on its own first-order
condition away, ``p̃ = p* − F1/(∂F1/∂p)`` (below 0 while the bound holds, 0
where it stops holding), with the derivative ``−(∂F1/∂θ)/(∂F1/∂p)``: the map
is continuous across the bound and its slope tells the outer problem which
way the bound lets go.  The reported rates are always the re-solved
equilibrium's own.  Log-prices
keep ``λ > 0`` and make steps relative.  The answer is re-solved from scratch
and certified; a target the prices cannot reach is reported with the closest
reachable rates (the least-squares optimum).

:func:`design_for_cost` solves the other designer's problem: minimise a
linear cost of the equilibrium, ``Σ w_k m_k`` over ``m = (J1, J2, E, 1 − p*,
1 − q*)`` (``E = J̃* + tr(Λ̃ Σ∞)`` the estimation part both players share), over
the free prices, by IPOPT with the gradient from the same inner map (the
chain rule through ``dp*/dθ``, ``dq*/dθ``, ``dJ1/dθ``, ``dJ2/dθ``) and a
limited-memory Hessian.

Only ``lambda11`` and ``lambda22`` move best responses: ``λ12`` and ``λ21``
change what a player pays for the opponent's transmissions, never what it
chooses, so naming them is an error, as is any other parameter.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from model import (
    COST_PARAMETERS,
    Game,
    ParameterError,
    check_int,
    cost_model,
    game_parameter,
    resolve_truncation,
    with_parameters,
)

from ..equilibrium import solve
from ..kkt import IPOPT_DEFAULTS, kkt_system
from ..sensitivities import SensitivityError, sensitivity, theta_partials
from .results import AnalysisError, CostDesignResult, DesignResult, NoEquilibriumError

__all__ = ["COST_TERMS", "DEFAULT_PRICE_BOUNDS", "DESIGN_PARAMETERS", "RATE_TOL", "DesignError", "design",
           "design_for_cost", "reachable_rates"]

#: The prices a design may move: the ones that enter the players' own first-order conditions.
DESIGN_PARAMETERS = ("lambda11", "lambda22")
#: Default bounds of every free price.
DEFAULT_PRICE_BOUNDS = (1e-3, 1e4)
#: The terms a designer's cost may weight: both costs, their shared estimation part, both rates.
COST_TERMS = ("J1", "J2", "E", "rate1", "rate2")
#: A target is reached when every rate is within this of it.
RATE_TOL = 1e-6
#: After this many prices without a certified equilibrium the inner map stops solving (it answers NaN,
#: which ends IPOPT's line search) and the best point solved so far is the answer: far in a region
#: without equilibria each failed solve costs a full search of starts.
MAX_INNER_FAILURES = 100


class DesignError(AnalysisError):
    """A design request that cannot be answered as asked (bad target, a price that cannot move the rates)."""


def _check_target(target: Any) -> tuple[float, float]:
    try:
        r1, r2 = target
        r1, r2 = float(r1), float(r2)
    except (TypeError, ValueError):
        raise DesignError(f"target must be a pair of transmission rates (1 - p*, 1 - q*), got {target!r}") from None
    for i, r in enumerate((r1, r2), start=1):
        if not (math.isfinite(r) and 0.0 < r < 1.0):
            raise DesignError(f"target rate of player {i} must be in (0, 1) (the probability of transmitting at a "
                              f"step, strictly between never and always), got {r}")
    return r1, r2


def _check_free(game: Game, free: Any) -> list[str]:
    if isinstance(free, str):
        free = [free]
    names = []
    for n in free:
        try:
            names.append(game_parameter(n, game).name)
        except ParameterError:
            raise ParameterError(f"unknown free parameter {n!r}: design moves {' and/or '.join(DESIGN_PARAMETERS)}"
                                 ) from None
    if not names:
        raise DesignError("free must name at least one price: lambda11, lambda22")
    if len(set(names)) != len(names):
        raise DesignError(f"free names a price twice: {names}")
    for n in names:
        if n in ("lambda12", "lambda21"):
            raise DesignError(f"free parameter {n} cannot move the rates: a price of the opponent's transmissions "
                              "changes the costs' values, never a best response; free prices are lambda11, lambda22")
        if n not in DESIGN_PARAMETERS:
            raise DesignError(f"free parameter {n} is not a communication price; design moves lambda11 and/or "
                              "lambda22 (use nash.sensitivity for the effect of other parameters)")
    return names


def _check_bounds(bounds: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise DesignError(f"bounds must be a pair (lo, hi) of prices, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise DesignError(f"bounds must satisfy 0 < lo < hi (finite), got ({lo}, {hi})")
    return lo, hi


def _start(game: Game, names: list[str], lo: float, hi: float) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The game's own free prices, the log-prices the design starts from (clipped to the bounds), the clipped."""
    start = np.array([game_parameter(n, game).value(game) for n in names])
    clipped = tuple(n for n, v in zip(names, start) if not lo <= v <= hi)
    return start, np.log(np.clip(start, lo, hi)), clipped


def _no_start(names: list[str], start: np.ndarray, u0: np.ndarray, clipped: tuple[str, ...],
              bounds: tuple[float, float]) -> NoEquilibriumError:
    at = ", ".join(f"{n} = {v:g}" for n, v in zip(names, np.exp(u0)))
    if clipped:
        own = ", ".join(f"{n} = {v:g}" for n, v in zip(names, start) if n in clipped)
        where = (f"at its starting prices ({at}: the game's {own} clipped to the price bounds "
                 f"[{bounds[0]:g}, {bounds[1]:g}])")
    else:
        where = f"at its own prices ({at})"
    return NoEquilibriumError(f"the game has no certified equilibrium {where}: the design starts from one "
                              "(ccgame analyse no-equilibrium explains why there is none)")


class _EquilibriumMap:
    """Log-prices ``u`` → the certified equilibrium and its derivatives, cached per point."""

    def __init__(self, game: Game, names: list[str], sigma: str, truncation: int | None) -> None:
        self.game, self.names, self.sigma, self.truncation = game, names, sigma, truncation
        self.cache: dict[tuple[float, ...], Any] = {}
        self.last: tuple[float, float] | None = None
        self.solves = 0
        self.failures = 0

    def game_at(self, u: np.ndarray) -> Game:
        return with_parameters(self.game, {n: float(math.exp(v)) for n, v in zip(self.names, u)})

    def point(self, u: np.ndarray) -> Any:
        key = tuple(float(v) for v in u)
        if key in self.cache:
            return self.cache[key]
        if self.failures >= MAX_INNER_FAILURES:
            return None
        g = self.game_at(u)
        self.solves += 1
        res = solve(g, sigma=self.sigma, truncation=self.truncation)
        eqs = [e for e in res.equilibria if e.certified]
        value = None
        if eqs:
            ref = self.last
            eq = eqs[0] if ref is None else min(eqs, key=lambda e: max(abs(e.p - ref[0]), abs(e.q - ref[1])))
            try:
                sens = sensitivity(g, eq, wrt=self.names, sigma=self.sigma, truncation=self.truncation)
            except SensitivityError:
                sens = None
            value = (eq, sens, self._virtual(g, eq, sens))
            self.last = (eq.p, eq.q)
        else:
            self.failures += 1
        self.cache[key] = value
        return value

    def _virtual(self, g: Game, eq: Any, sens: Any) -> tuple[np.ndarray, np.ndarray] | None:
        """``(x̃, dx̃/dθ)``: the equilibrium, a held coordinate replaced by its virtual position (module docstring)."""
        if sens is None:
            return None
        x = np.array([eq.p, eq.q])
        dx = np.vstack([sens.dp, sens.dq])
        if sens.held == (None, None):
            return x, dx
        cm = cost_model(g, self.sigma, self.truncation)
        pt = kkt_system(cm).at(eq.p, eq.q)
        dF = theta_partials(cm, eq.p, eq.q)[0][:, [COST_PARAMETERS.index(n) for n in self.names]]
        JF = pt.jacobian
        for i, held in enumerate(sens.held):
            if held is not None and JF[i, i] > 0:
                x[i] -= pt.F[i] / JF[i, i]
                dx[i] = -dF[i] / JF[i, i]
        return x, dx

    def rates(self, u: np.ndarray) -> np.ndarray:
        v = self.point(u)
        if v is None:
            return np.full(2, np.nan)
        x = np.array([v[0].p, v[0].q]) if v[2] is None else v[2][0]
        return 1.0 - x

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        v = self.point(u)
        if v is None or v[2] is None:
            return np.full((2, len(u)), np.nan)
        lam = np.exp(np.asarray(u, dtype=float))
        return -v[2][1] * lam[None, :]


class _Rates(ca.Callback):
    """``u -> (1 − p*, 1 − q*)`` for IPOPT, with the implicit-function Jacobian."""

    def __init__(self, inner: _EquilibriumMap, n: int) -> None:
        ca.Callback.__init__(self)
        self.inner, self.n = inner, n
        self.construct("rates", {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(2, 1)

    def eval(self, arg: list) -> list:
        return [ca.DM(self.inner.rates(np.array(arg[0]).ravel()))]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        self._jac = _RatesJacobian(name, self.inner, self.n, opts)
        return self._jac


class _RatesJacobian(ca.Callback):
    def __init__(self, name: str, inner: _EquilibriumMap, n: int, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.inner, self.n = inner, n
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1) if i == 0 else ca.Sparsity.dense(2, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(2, self.n)

    def eval(self, arg: list) -> list:
        return [ca.DM(self.inner.jacobian(np.array(arg[0]).ravel()))]


def design(
    game: Game,
    target: Sequence[float],
    free: Sequence[str] = DESIGN_PARAMETERS,
    sigma: str = "exact",
    truncation: int | None = None,
    *,
    bounds: tuple[float, float] = DEFAULT_PRICE_BOUNDS,
    max_iter: int = 50,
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
    names = _check_free(game, free)
    lo, hi = _check_bounds(bounds)
    max_iter = check_int("max_iter", max_iter, 1)
    truncation = resolve_truncation(sigma, truncation)
    start, u0, clipped = _start(game, names, lo, hi)
    inner = _EquilibriumMap(game, names, sigma, truncation)
    if inner.point(u0) is None:
        raise _no_start(names, start, u0, clipped, (lo, hi))
    cb = _Rates(inner, len(names))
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
    hess = ca.Function("nlp_hess_l", [xs, ca.SX.sym("p", 0), lam_f, lam_g], [ca.triu(ca.sparsify(H))],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    solver = ca.nlpsol("design", "ipopt", {"x": x, "f": 0.5 * ca.sumsqr(r), "g": cb(u) - ca.DM(r_target) - r},
                       {**IPOPT_DEFAULTS, "hess_lag": hess, "ipopt.tol": 1e-14, "ipopt.acceptable_tol": 1e-12,
                        "ipopt.max_iter": max_iter, "ipopt.mu_strategy": "adaptive"})
    r0 = inner.rates(u0) - r_target
    sol = solver(x0=[*u0, *r0], lbx=[math.log(lo)] * n + [-math.inf] * 2, ubx=[math.log(hi)] * n + [math.inf] * 2,
                 lbg=[0.0, 0.0], ubg=[0.0, 0.0])
    st = solver.stats()
    u_best = np.array(sol["x"]).ravel()[:n]
    # IPOPT may end on a trial point whose inner solve failed; keep the best point that was solved.
    solved = [(np.linalg.norm(np.array([1 - v[0].p, 1 - v[0].q]) - r_target), k) for k, v in inner.cache.items()
              if v is not None]
    if inner.point(u_best) is None or (solved and min(solved)[0] < np.linalg.norm(inner.rates(u_best) - r_target)):
        u_best = np.array(min(solved)[1])
    prices = np.exp(u_best)
    designed = inner.game_at(u_best)
    check = solve(designed, sigma=sigma, truncation=truncation)
    eqs = [e for e in check.equilibria if e.certified]
    eq = min(eqs, key=lambda e: max(abs(1 - e.p - r_target[0]), abs(1 - e.q - r_target[1]))) if eqs else None
    rates = (math.nan, math.nan) if eq is None else (1.0 - eq.p, 1.0 - eq.q)
    error = float(np.max(np.abs(np.array(rates) - r_target))) if eq is not None else math.inf
    reached = error <= RATE_TOL
    at_bound = tuple(n for n, v in zip(names, u_best) if v <= math.log(lo) + 1e-9 or v >= math.log(hi) - 1e-9)
    if eq is None:
        message = "the designed game has no certified equilibrium when re-solved"
    elif reached:
        message = f"target reached: rates within {error:.1e} of the target, equilibrium re-solved and certified"
    else:
        # A price on its bound limits the answer: it is the closest within the bounds, not the closest at all.
        within = f" within the price bounds [{lo:g}, {hi:g}]" if at_bound else ""
        why = (f"; {', '.join(at_bound)} at a bound (wider bounds may come closer)" if at_bound else "")
        if inner.failures >= MAX_INNER_FAILURES:
            why += (f"; stopped after {inner.failures} prices without a certified equilibrium on the way "
                    "(the region the target asks for has none)")
        message = (f"target NOT reachable with {', '.join(names)} free: the closest reachable rates{within} are "
                   f"({rates[0]:.6g}, {rates[1]:.6g}), {error:.3g} from the target{why}")
    return DesignResult(
        target=(float(r_target[0]), float(r_target[1])), free=tuple(names), start=tuple(float(v) for v in start),
        prices=tuple(float(v) for v in prices), p=math.nan if eq is None else eq.p,
        q=math.nan if eq is None else eq.q, J1=math.nan if eq is None else eq.J1,
        J2=math.nan if eq is None else eq.J2, rates=rates, error=error, reached=reached,
        certified=eq is not None, at_bound=at_bound, message=message, status=str(st["return_status"]),
        nit=int(st.get("iter_count", 0)), inner_solves=inner.solves, inner_failures=inner.failures,
        wall_time_s=time.perf_counter() - t0, bounds=(lo, hi), clipped=clipped,
        path=tuple((tuple(float(math.exp(v)) for v in k), (1.0 - v[0].p, 1.0 - v[0].q))
                   for k, v in inner.cache.items() if v is not None),
    )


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

    def __init__(self, inner: _EquilibriumMap, weights: dict[str, float]) -> None:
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


class _Cost(ca.Callback):
    def __init__(self, cost: _CostMap, n: int) -> None:
        ca.Callback.__init__(self)
        self.cost, self.n = cost, n
        self.construct("designer_cost", {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg: list) -> list:
        return [ca.DM(self.cost.value(np.array(arg[0]).ravel()))]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        self._jac = _CostGradient(name, self.cost, self.n, opts)
        return self._jac


class _CostGradient(ca.Callback):
    def __init__(self, name: str, cost: _CostMap, n: int, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.cost, self.n = cost, n
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1) if i == 0 else ca.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, self.n)

    def eval(self, arg: list) -> list:
        return [ca.DM(self.cost.gradient(np.array(arg[0]).ravel())).T]


def design_for_cost(
    game: Game,
    cost: dict[str, float],
    free: Sequence[str] = DESIGN_PARAMETERS,
    sigma: str = "exact",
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
    names = _check_free(game, free)
    lo, hi = _check_bounds(bounds)
    max_iter = check_int("max_iter", max_iter, 1)
    truncation = resolve_truncation(sigma, truncation)
    start, u0, clipped = _start(game, names, lo, hi)
    inner = _EquilibriumMap(game, names, sigma, truncation)
    cmap = _CostMap(inner, weights)
    c0 = cmap.value(u0)
    if not math.isfinite(c0):
        raise _no_start(names, start, u0, clipped, (lo, hi))
    n = len(names)
    cb = _Cost(cmap, n)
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


def reachable_rates(game: Game, free: Sequence[str], bounds: tuple[float, float] = DEFAULT_PRICE_BOUNDS,
                    points: int = 12, sigma: str = "exact", truncation: int | None = None
                    ) -> list[tuple[tuple[float, ...], tuple[float, float]]]:
    """The rates ``(1 − p*, 1 − q*)`` of the certified equilibria on a log grid of the free prices.

    ``points`` log-spaced values of each free price in ``bounds`` (``points**len(free)`` equilibrium
    solves); at prices with several certified equilibria the first is kept, at prices with none nothing.

    Returns
    -------
    list of (prices, rates)
        ``prices`` in the order of ``free``.

    Raises
    ------
    DesignError
        ``free`` or ``bounds`` as in :func:`design`.
    """
    names = _check_free(game, free)
    lo, hi = _check_bounds(bounds)
    points = check_int("points", points, 1)
    truncation = resolve_truncation(sigma, truncation)
    axes = [np.geomspace(lo, hi, points) for _ in names]
    mesh = np.meshgrid(*axes, indexing="ij")
    out = []
    for idx in np.ndindex(*mesh[0].shape):
        values = {n: float(m[idx]) for n, m in zip(names, mesh)}
        eqs = [e for e in solve(with_parameters(game, values), sigma=sigma, truncation=truncation).equilibria
               if e.certified]
        for e in eqs[:1]:
            out.append((tuple(values.values()), (1.0 - e.p, 1.0 - e.q)))
    return out
