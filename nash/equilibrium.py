"""Nash equilibria of the scheduling game, by five methods.

An equilibrium ``(p*, q*)`` makes ``p*`` a best response of player 1 (who
minimises ``J1``) to ``q*`` and ``q*`` a best response of player 2 (who
maximises ``J2``) to ``p*``.  Its first-order conditions form one mixed
complementarity problem (MCP) on the box:

    p ∈ [0, 1] ⊥ F1 = ∂J1/∂p,      q ∈ [0, 1] ⊥ F2 = −∂J2/∂q,

i.e. ``F_i ≥ 0`` at a lower bound, ``F_i ≤ 0`` at an upper bound, ``F_i = 0``
inside.  The methods:

``"mcp"`` (default)
    The MCP with bound multipliers as variables, ``F1 − a1 + b1 = 0``,
    ``F2 − a2 + b2 = 0``, ``a, b ≥ 0``, and the complementarity products
    ``a1 p + b1 (1 − p) + a2 q + b2 (1 − q)`` minimised to zero by IPOPT (an
    exact penalty for the complementarity constraints), from several starts.
``"mcp-newton"``
    The same MCP written as a square system with the smoothed
    Fischer–Burmeister function for boxes (Billups' form) and solved by a
    damped, projected Newton method with a decreasing smoothing parameter.
``"iterative"``
    The paper's Algorithm 3: alternate global best responses (scan + IPOPT).
``"exhaustive"``
    The paper's Algorithm 2: both best-response curves on a grid, their
    crossings located and each polished to an exact equilibrium by
    ``mcp-newton``.
``"pgd"``
    The paper-faithful baseline: Algorithm 3 with Algorithm 1 (projected
    gradient) best responses on the truncated series, ``t_p = 400``,
    ``η = ε = κ = 1e-4``, random starts.  Its answers are approximate by
    construction (spec §7).

Every candidate is checked to lie in the admissible set, deduplicated and
certified (:func:`nash.certify`); only certified points are reported as
equilibria by the exact methods.  ``pgd`` reports its end points with their
(usually failed) certificates, because reproducing the paper's numbers is its
purpose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from model import (
    DEFAULT_TRUNCATION,
    Game,
    InadmissibleError,
    OptionError,
    check_probability,
    cost_model,
    spectral_radius,
)
from model.covariance import spectral_radii

from .best_response import IPOPT_DEFAULTS, best_response, check_sigma
from .best_response import _tools as _br_tools
from .certificate import DEFAULT_GAIN_RTOL, Certificate, certify

__all__ = [
    "METHODS",
    "Equilibrium",
    "Run",
    "SolveResult",
    "solve",
]

METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "pgd")

#: Two candidates closer than this (max-norm in (p, q)) are the same equilibrium.
DEDUP_TOL = 1e-6
#: Natural residual below which an MCP solve counts as converged.
KKT_TOL = 1e-9


@dataclass(frozen=True)
class Run:
    """One start of a method: where it began, where it ended, and how."""

    start: tuple[float, float]
    p: float
    q: float
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    ngev: int
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "start": list(self.start), "p": self.p, "q": self.q, "success": self.success,
            "status": self.status, "message": self.message, "nit": self.nit, "nfev": self.nfev,
            "ngev": self.ngev, "wall_time_s": self.wall_time_s,
        }


@dataclass(frozen=True)
class Equilibrium:
    """One equilibrium (or, for ``pgd``, one end point) with its certificate."""

    p: float
    q: float
    J1: float
    J2: float
    certificate: Certificate
    found_by: int

    @property
    def certified(self) -> bool:
        return self.certificate.certified

    def to_dict(self) -> dict[str, Any]:
        c = self.certificate
        return {
            "p": self.p, "q": self.q, "J1": self.J1, "J2": self.J2, "certified": c.certified,
            "deviation_gain": list(c.deviation_gain), "kkt_residual": list(c.kkt_residual),
            "rho": c.rho, "truncation_bound": c.truncation_bound, "found_by": self.found_by,
            "certificate": c.to_dict(),
        }


@dataclass(frozen=True)
class SolveResult:
    """Every distinct equilibrium a method found, and how it went.

    Attributes
    ----------
    equilibria : tuple of Equilibrium
        Distinct, certified equilibria (``pgd``: distinct end points, each with
        its certificate, usually not certified).
    best : int or None
        Index of the equilibrium that Pareto-dominates all others (player 1
        prefers lower ``J1``, player 2 higher ``J2``), when one does.
    pareto : tuple of int
        Indices of the equilibria no other equilibrium dominates.
    success : bool
        At least one certified equilibrium (``pgd``: at least one run converged).
    message : str
    runs : tuple of Run
        Every start, including the failed ones.
    method, sigma : str
    truncation : int or None
    nit, nfev, ngev : int
        Totals over the runs (solver iterations, cost and derivative evaluations).
    setup_time_s, solve_time_s, certify_time_s, wall_time_s : float
        Building the graphs and solvers (zero once cached), the method itself,
        the certificates, and the total.
    options : dict
        The method's settings.
    rejected : tuple of Equilibrium
        KKT points the method converged to that failed certification, with
        their certificates (the reason is in ``certificate.reason``).
    """

    equilibria: tuple[Equilibrium, ...]
    best: int | None
    pareto: tuple[int, ...]
    success: bool
    message: str
    runs: tuple[Run, ...]
    method: str
    sigma: str
    truncation: int | None
    nit: int
    nfev: int
    ngev: int
    setup_time_s: float
    solve_time_s: float
    certify_time_s: float
    wall_time_s: float
    options: dict[str, Any] = field(default_factory=dict)
    rejected: tuple[Equilibrium, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "equilibria": [e.to_dict() for e in self.equilibria],
            "best": self.best, "pareto": list(self.pareto), "success": self.success,
            "message": self.message, "method": self.method, "sigma": self.sigma,
            "truncation": self.truncation, "nit": self.nit, "nfev": self.nfev, "ngev": self.ngev,
            "setup_time_s": self.setup_time_s, "solve_time_s": self.solve_time_s, "certify_time_s": self.certify_time_s,
            "wall_time_s": self.wall_time_s, "options": self.options,
            "runs": [r.to_dict() for r in self.runs],
            "rejected": [e.to_dict() for e in self.rejected],
        }


# --------------------------------------------------------------------------- MCP (IPOPT)


class _McpTools:
    """The stacked KKT system of both players as CasADi graphs and solvers."""

    def __init__(self, game: Game, sigma: str, truncation: int | None) -> None:
        self.cm = cm = cost_model(game, sigma, truncation)
        p, q = ca.SX.sym("p"), ca.SX.sym("q")
        out = cm.costs(p, q)
        F = ca.vertcat(out[2], -out[3])
        self.F = ca.Function("F", [p, q], [F], ["p", "q"], ["F"])
        self.J = ca.Function("J", [p, q], [ca.vertcat(out[0], out[1])], ["p", "q"], ["J"])
        self._maps: dict[int, ca.Function] = {}
        # IPOPT form: z = (p, q, a1, b1, a2, b2).
        a = ca.SX.sym("a", 2)
        b = ca.SX.sym("b", 2)
        z = ca.vertcat(p, q, a[0], b[0], a[1], b[1])
        # diag Σ∞ ≥ 0 holds in D (Σ∞ is a covariance) and fails just past its edge,
        # where the linear solve changes sign: it keeps IPOPT from settling on the
        # meaningless KKT points outside D.
        diag = ca.diag(cm.Sigma(p, q))
        # F is divided by a cost scale s (parameter) so that tolerances are relative.
        s = ca.SX.sym("s")
        g = ca.vertcat(F / s - a + b, diag)
        self.n_diag = int(diag.numel())
        comp = a[0] * p + b[0] * (1 - p) + a[1] * q + b[1] * (1 - q)
        self.ipopt = ca.nlpsol("mcp", "ipopt", {"x": z, "p": s, "f": comp, "g": g}, IPOPT_DEFAULTS)
        # Newton form: Billups' box Fischer–Burmeister function, smoothed by eps.
        eps = ca.SX.sym("eps")

        def fb(u, v):
            return u + v - ca.sqrt(u**2 + v**2 + 2 * eps**2)

        x = ca.vertcat(p, q)
        R = ca.vertcat(*[fb(x[i], -fb(1 - x[i], -F[i])) for i in range(2)])
        self.newton = ca.Function("fb", [x, eps], [R, ca.jacobian(R, x)], ["x", "eps"], ["R", "JR"])
        self.kkt = cm.kkt

    def F_map(self, n: int) -> ca.Function:
        if n not in self._maps:
            self._maps[n] = self.F.map(n)
        return self._maps[n]

    def scale(self, p: float, q: float) -> float:
        """Cost scale ``max(1, |J1|, |J2|)``: residuals are compared relative to it."""
        J = np.array(self.J(p, q)).ravel()
        return float(max(1.0, *np.abs(J))) if np.all(np.isfinite(J)) else 1.0

    def natural_residual(self, p: float, q: float, relative: bool = True) -> float:
        """``max_i |x_i − Π[0,1](x_i − F_i/s)|`` with ``s`` the cost scale (1 if not relative)."""
        F = np.array(self.F(p, q)).ravel() / (self.scale(p, q) if relative else 1.0)
        x = np.array([p, q])
        return float(np.max(np.abs(x - np.clip(x - F, 0.0, 1.0))))


@lru_cache(maxsize=32)
def _mcp_tools(game: Game, sigma: str, truncation: int | None) -> _McpTools:
    return _McpTools(game, sigma, truncation)


def _rho(tools: _McpTools, p: float, q: float) -> float:
    return spectral_radius(tools.cm.error_model, p, q)


def _run_mcp_ipopt(tools: _McpTools, start: tuple[float, float]) -> Run:
    t0 = time.perf_counter()
    p0, q0 = start
    s0 = tools.scale(p0, q0)
    F0 = np.array(tools.F(p0, q0)).ravel() / s0
    a0, b0 = np.maximum(F0, 0.0), np.maximum(-F0, 0.0)
    z0 = [p0, q0, a0[0], b0[0], a0[1], b0[1]]
    lbz = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    ubz = [1.0, 1.0, math.inf, math.inf, math.inf, math.inf]
    lbg = [0.0, 0.0] + [0.0] * tools.n_diag
    ubg = [0.0, 0.0] + [math.inf] * tools.n_diag
    sol = tools.ipopt(x0=z0, p=s0, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    st = tools.ipopt.stats()
    z = np.array(sol["x"]).ravel()
    p, q = float(z[0]), float(z[1])
    nit = int(st.get("iter_count", 0))
    nfev = int(st.get("n_call_nlp_f", 0)) + int(st.get("n_call_nlp_g", 0))
    ngev = int(st.get("n_call_nlp_grad_f", 0)) + int(st.get("n_call_nlp_jac_g", 0))
    status = st["return_status"]
    p, q = _polish(tools, p, q)
    ok, message = _accept(tools, p, q, bool(st["success"]), status)
    return Run(start, p, q, ok, status, message, nit, nfev, ngev, time.perf_counter() - t0)


def _polish(tools: _McpTools, p: float, q: float, tol: float = 1e-8) -> tuple[float, float]:
    """Finish an approximate MCP solution on its active set.

    Interior-point and smoothed methods stop a hair inside an active bound,
    and the other coordinate then carries an error proportional to the
    coupling.  A coordinate within ``tol`` of a bound whose ``F`` points
    outwards is put on the bound; Newton steps on ``F = 0`` in the free
    coordinates finish the rest.  The polished point is kept only if its
    natural residual is not larger.
    """
    x = np.array([p, q], dtype=float)
    F = np.array(tools.F(x[0], x[1])).ravel()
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
        Fy, JF = tools.kkt(y[0], y[1])
        Fy = np.array(Fy).ravel()
        JF = np.array(JF) * np.array([[1.0], [-1.0]])   # rows of F = [dJ1/dp, -dJ2/dq]
        Fy = Fy * np.array([1.0, -1.0])
        try:
            d = np.linalg.solve(JF[np.ix_(free, free)], -Fy[free])
        except np.linalg.LinAlgError:
            break
        z = y.copy()
        z[free] = np.clip(y[free] + d, 0.0, 1.0)
        if not _rho(tools, z[0], z[1]) < 1.0:
            break
        y = z
        if np.max(np.abs(d)) <= 1e-15:
            break
    # Rounding makes residuals of 1e-15 incomparable: accept at that level too.
    if tools.natural_residual(y[0], y[1]) <= max(tools.natural_residual(x[0], x[1]), 1e-12):
        return float(y[0]), float(y[1])
    return float(x[0]), float(x[1])


def _accept(tools: _McpTools, p: float, q: float, converged: bool, status: str) -> tuple[bool, str]:
    if not converged:
        return False, f"solver did not converge ({status})"
    rho = _rho(tools, p, q)
    if not rho < 1.0:
        return False, f"converged to a point outside the admissible set (rho = {rho:.6g} >= 1): discarded"
    res = tools.natural_residual(p, q)
    if res > KKT_TOL:
        return False, f"relative natural KKT residual {res:.3g} > {KKT_TOL:g}"
    return True, f"KKT point, natural residual {res:.2g}, rho = {rho:.6g}"


# --------------------------------------------------------------------------- MCP (Newton)


def _run_mcp_newton(
    tools: _McpTools, start: tuple[float, float], max_iter: int = 100, eps0: float = 1e-2
) -> Run:
    t0 = time.perf_counter()
    x = np.clip(np.array(start, dtype=float), 0.0, 1.0)
    eps = eps0
    nfev = 0
    status, message = "max_iter", f"no convergence in {max_iter} Newton steps"

    def residual(xv, e):
        nonlocal nfev
        nfev += 1
        R, JR = tools.newton(xv, e)
        return np.array(R).ravel(), np.array(JR)

    def admissible(xv):
        return _rho(tools, xv[0], xv[1]) < 1.0

    k = 0
    for k in range(1, max_iter + 1):
        R, JR = residual(x, eps)
        R0 = residual(x, 0.0)[0]
        scale = max(1.0, float(np.max(np.abs(np.array(tools.F(x[0], x[1])).ravel()))))
        if np.max(np.abs(R0)) <= 1e-13 * scale and eps <= 1e-12 * scale:
            status, message = "converged", "Fischer-Burmeister residual at rounding level"
            break
        try:
            step = np.linalg.solve(JR, -R)
        except np.linalg.LinAlgError:
            status, message = "singular_jacobian", f"singular Newton matrix at (p, q) = ({x[0]:g}, {x[1]:g})"
            break
        if not np.all(np.isfinite(step)):
            status, message = "non_finite", f"non-finite Newton step at (p, q) = ({x[0]:g}, {x[1]:g})"
            break
        # Backtracking on the smoothed residual, staying in the box and in D.
        t = 1.0
        norm = np.linalg.norm(R)
        while t > 1e-8:
            xn = np.clip(x + t * step, 0.0, 1.0)
            if admissible(xn):
                Rn = residual(xn, eps)[0]
                if np.all(np.isfinite(Rn)) and np.linalg.norm(Rn) <= (1 - 1e-4 * t) * norm + 1e-15 * scale:
                    break
            t *= 0.5
        else:
            # No decrease: either at the precision floor (accept) or stuck.
            if eps <= 1e-12 * scale and tools.natural_residual(x[0], x[1]) <= KKT_TOL:
                status, message = "converged", "no further decrease at the precision floor"
            else:
                status, message = ("line_search_failed",
                                   f"no decrease along the Newton step at ({x[0]:g}, {x[1]:g})")
            break
        x = xn
        # Shrink the smoothing with the true residual (superlinear once close).
        r0 = float(np.max(np.abs(residual(x, 0.0)[0])))
        eps = min(0.2 * eps, r0)
    p, q = _polish(tools, float(x[0]), float(x[1]))
    if status != "converged" and tools.natural_residual(p, q) <= KKT_TOL:
        # Degenerate complementarity slows Newton down; the active-set polish finished it.
        status = "converged"
    if status == "converged":
        ok, message = _accept(tools, p, q, True, status)
    else:
        ok = False
    return Run(start, p, q, ok, status, message, k, nfev, nfev, time.perf_counter() - t0)


# --------------------------------------------------------------------------- iterative (Alg. 3)


def _run_iterative(
    game: Game, sigma: str, truncation: int | None, start: tuple[float, float], tol: float, max_iter: int,
    br_method: str = "ipopt", br_options: dict[str, Any] | None = None,
) -> Run:
    t0 = time.perf_counter()
    p, q = start
    nit = nfev = ngev = 0
    opts = br_options or {}
    status, message = "max_iter", f"best responses still moving after {max_iter} rounds"
    for k in range(1, max_iter + 1):
        kw1 = {"x0": p, **opts} if br_method == "pgd" else opts
        b1 = best_response(game, 1, q, br_method, sigma, truncation, **kw1)
        nfev, ngev = nfev + b1.nfev, ngev + b1.ngev
        if not b1.success:
            status, message = b1.status, f"player 1's best response failed in round {k}: {b1.message}"
            break
        kw2 = {"x0": q, **opts} if br_method == "pgd" else opts
        b2 = best_response(game, 2, b1.x, br_method, sigma, truncation, **kw2)
        nfev, ngev = nfev + b2.nfev, ngev + b2.ngev
        if not b2.success:
            status, message = b2.status, f"player 2's best response failed in round {k}: {b2.message}"
            p = b1.x
            break
        nit += b1.nit + b2.nit
        moved = max(abs(b1.x - p), abs(b2.x - q))
        p, q = b1.x, b2.x
        if moved <= tol:
            status, message = "converged", f"both best responses moved <= {tol:g} in round {k}"
            break
    ok = status == "converged"
    return Run(start, float(p), float(q), ok, status, message, nit, nfev, ngev, time.perf_counter() - t0)


# --------------------------------------------------------------------------- exhaustive (Alg. 2)


def _exhaustive(
    game: Game, sigma: str, truncation: int | None, grid: int, sigma_tol: float
) -> tuple[Run, list[tuple[float, float]]]:
    """Best-response curves on a grid; candidates where they cross.

    Player 1's curve ``p = BR1(q)`` is computed on a grid of ``q`` (step
    ``ε = 1/(grid − 1)``); player 2's curve is evaluated exactly at each point of
    it, ``d(q) = BR2(BR1(q)) − q``.  The curves cross where ``d`` changes sign
    between grid neighbours or ``|d| ≤ σ`` (Algorithm 2's tolerance) — this
    includes crossings on the edges of the box, which an interpolated second
    curve misses.
    """
    t0 = time.perf_counter()
    xs = np.linspace(0.0, 1.0, grid)
    nfev = ngev = n_br = 0
    d: list[tuple[float, float, float] | None] = []   # (q_j, BR1(q_j), BR2(BR1(q_j)) - q_j)
    for y in xs:
        entry = None
        try:
            r1 = best_response(game, 1, float(y), "ipopt", sigma, truncation)
            nfev, ngev, n_br = nfev + r1.nfev, ngev + r1.ngev, n_br + 1
            if r1.success:
                r2 = best_response(game, 2, r1.x, "ipopt", sigma, truncation)
                nfev, ngev, n_br = nfev + r2.nfev, ngev + r2.ngev, n_br + 1
                if r2.success:
                    entry = (float(y), r1.x, r2.x - float(y))
        except InadmissibleError:
            pass
        d.append(entry)
    candidates: list[tuple[float, float]] = []
    for k, e in enumerate(d):
        if e is None:
            continue
        qj, pj, dj = e
        if abs(dj) <= sigma_tol:
            candidates.append((pj, qj + dj))
        nxt = d[k + 1] if k + 1 < len(d) else None
        if nxt is not None and dj * nxt[2] < 0:
            qn, pn, dn = nxt
            w = dj / (dj - dn)
            candidates.append((pj + w * (pn - pj), qj + w * (qn - qj)))
    n_curve = sum(e is not None for e in d)
    run = Run((math.nan, math.nan), math.nan, math.nan, bool(candidates), "grid",
              f"{n_br} best responses: BR1 on a {grid}-point grid of q ({n_curve} with BR2 defined), "
              f"{len(candidates)} crossing candidate(s)",
              n_br, nfev, ngev, time.perf_counter() - t0)
    return run, candidates


# --------------------------------------------------------------------------- driver


def _screened_starts(tools: _McpTools, k: int, n: int = 21) -> list[tuple[float, float]]:
    """Up to ``k`` starts: local minima of the natural KKT residual on an n×n grid in D.

    Every equilibrium is a zero of the residual, so each lies in the basin of
    some grid local minimum; one vectorised evaluation of ``F`` on the grid
    replaces many blind starts.
    """
    g = np.linspace(0.0, 1.0, n)
    P, Q = np.meshgrid(g, g, indexing="ij")
    Fm = tools.F_map(n * n)
    F = np.array(Fm(P.ravel()[None, :], Q.ravel()[None, :]))
    res = np.maximum(np.abs(P.ravel() - np.clip(P.ravel() - F[0], 0, 1)),
                     np.abs(Q.ravel() - np.clip(Q.ravel() - F[1], 0, 1))).reshape(n, n)
    res = np.where(np.isfinite(res), res, np.inf)
    is_min = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(n):
            if np.isfinite(res[i, j]):
                is_min[i, j] = res[i, j] <= res[max(0, i - 1): i + 2, max(0, j - 1): j + 2].min()
    # Adjacent minima (a flat valley of the residual) lead to the same
    # equilibrium: keep the lowest of each 8-connected group.
    minima = []
    seen = np.zeros_like(is_min)
    for i in range(n):
        for j in range(n):
            if not is_min[i, j] or seen[i, j]:
                continue
            stack, group = [(i, j)], []
            seen[i, j] = True
            while stack:
                a, b = stack.pop()
                group.append((a, b))
                for da in (-1, 0, 1):
                    for db in (-1, 0, 1):
                        u, v = a + da, b + db
                        if 0 <= u < n and 0 <= v < n and is_min[u, v] and not seen[u, v]:
                            seen[u, v] = True
                            stack.append((u, v))
            a, b = min(group, key=lambda ab: res[ab])
            minima.append((res[a, b], (float(g[a]), float(g[b]))))
    # Outside D the residual is meaningless: keep only admissible minima.
    if minima:
        rho = spectral_radii(tools.cm.error_model, np.array([m[1][0] for m in minima]), np.array([m[1][1] for m in minima]))
        minima = [m for m, r in zip(minima, rho) if r < 1.0]
    minima.sort(key=lambda m: m[0])
    return [pt for _, pt in minima[:k]]


def _starts(tools: _McpTools, starts: Any, seed: int | None, default: int) -> list[tuple[float, float]]:
    """Start points: screened grid minima of the KKT residual, else seeded random points."""
    if starts is None:
        starts = default
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, bool):
        if starts < 1:
            raise OptionError(f"starts must be >= 1 or a list of (p, q) points, got {starts!r}")
        pts = _screened_starts(tools, int(starts))
        if not pts:
            pts = _random_admissible(tools, int(starts), seed)
        return pts
    try:
        pts = [(check_probability("start p", s[0]), check_probability("start q", s[1])) for s in starts]
    except (TypeError, IndexError, KeyError):
        raise OptionError(f"starts must be an integer or a list of (p, q) pairs, got {starts!r}") from None
    if not pts:
        raise OptionError("starts must not be empty")
    return pts


def _random_admissible(tools: _McpTools, n: int, seed: int | None) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    pts: list[tuple[float, float]] = []
    tries = 0
    while len(pts) < n and tries < 1000 * n:
        tries += 1
        pt = (float(rng.random()), float(rng.random()))
        if _rho(tools, *pt) < 1.0:
            pts.append(pt)
    if not pts:
        raise InadmissibleError("the admissible set looks empty: rho >= 1 at every sampled start point")
    return pts


def _dedupe(points: list[tuple[float, float]], tol: float) -> list[tuple[tuple[float, float], int]]:
    out: list[tuple[tuple[float, float], int]] = []
    for pt in points:
        for k, (ref, count) in enumerate(out):
            if max(abs(pt[0] - ref[0]), abs(pt[1] - ref[1])) <= tol:
                out[k] = (ref, count + 1)
                break
        else:
            out.append((pt, 1))
    return out


def _pareto(eqs: list[Equilibrium]) -> tuple[tuple[int, ...], int | None]:
    def dominates(a: Equilibrium, b: Equilibrium) -> bool:
        tol = 1e-9 * max(1.0, abs(a.J1), abs(a.J2))
        no_worse = a.J1 <= b.J1 + tol and a.J2 >= b.J2 - tol
        better = a.J1 < b.J1 - tol or a.J2 > b.J2 + tol
        return no_worse and better

    front = tuple(i for i, e in enumerate(eqs) if not any(dominates(o, e) for o in eqs if o is not e))
    best = None
    if len(eqs) == 1:
        best = 0
    elif len(front) == 1 and all(dominates(eqs[front[0]], e) for i, e in enumerate(eqs) if i != front[0]):
        best = front[0]
    return front, best


def solve(
    game: Game,
    method: str = "mcp",
    sigma: str | None = None,
    truncation: int | None = None,
    *,
    starts: int | list[tuple[float, float]] | None = None,
    seed: int | None = 0,
    tol: float = 1e-10,
    max_iter: int | None = None,
    grid: int = 51,
    eta: float = 1e-4,
    kappa: float = 1e-4,
    epsilon: float = 1e-4,
    rtol: float = DEFAULT_GAIN_RTOL,
    certify_results: bool = True,
) -> SolveResult:
    """Find the Nash equilibria of ``game``.

    Parameters
    ----------
    game : Game
    method : {"mcp", "mcp-newton", "iterative", "exhaustive", "pgd"}
        See the module docstring.  Default ``"mcp"``.
    sigma : {"exact", "truncated"}, optional
        Σ∞ backend; default ``"exact"``, except ``"truncated"`` for ``pgd``
        (the paper's setting).
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).
    starts : int or list of (p, q)
        Number of start points (default 9 for the MCP methods and
        ``iterative``, 10 for ``pgd``) or the points themselves.  An integer
        ``k`` takes the (at most ``k``) local minima of the natural KKT residual
        on a 21×21 grid inside the admissible set, best first — each
        equilibrium is a zero of that residual — and, if every one of them
        fails, ``k`` seeded random admissible points; ``pgd`` takes ``k``
        seeded random admissible points, as the paper does.
    seed : int, optional
        Seed of the random starts.
    tol : float
        Convergence tolerance of ``iterative`` (best responses moving less).
    max_iter : int, optional
        Rounds of ``iterative``/``pgd`` (default 200 / 10000).
    grid : int
        Grid points per axis of ``exhaustive`` (the paper's step ``ε``).
    eta, kappa, epsilon : float
        ``pgd``'s step, inner and outer stopping tolerances (paper: 1e-4).
    rtol : float
        Deviation-gain tolerance of the certificates.
    certify_results : bool
        Certify every equilibrium (default).  Without it, nothing is marked
        certified.

    Returns
    -------
    SolveResult

    Raises
    ------
    OptionError
        Unknown method or backend (the message lists the valid ones), bad option.
    InadmissibleError
        The admissible set is empty.
    """
    t0 = time.perf_counter()
    if not isinstance(method, str) or method not in METHODS:
        raise OptionError(f"method must be one of {list(METHODS)}, got {method!r}")
    if sigma is None:
        sigma = "truncated" if method == "pgd" else "exact"
    check_sigma(sigma, truncation)
    if sigma == "truncated" and truncation is None:
        truncation = DEFAULT_TRUNCATION
    for name, value in (("tol", tol), ("eta", eta), ("kappa", kappa), ("epsilon", epsilon), ("rtol", rtol)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise OptionError(f"{name} must be a positive number, got {value!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise OptionError(f"seed must be a non-negative integer or None, got {seed!r}")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 3:
        raise OptionError(f"grid must be an integer >= 3, got {grid!r}")
    if max_iter is not None and (isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer))
                                 or max_iter < 1):
        raise OptionError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    # Graphs and solvers are built once per game and backend (cached); their
    # construction is reported apart from the solve itself.
    tools = _mcp_tools(game, sigma, truncation)
    _br_tools(game, sigma, truncation, 1)
    _br_tools(game, sigma, truncation, 2)
    setup_time = time.perf_counter() - t0
    t0s = time.perf_counter()
    options: dict[str, Any] = {"seed": seed}
    runs: list[Run] = []
    if method in ("mcp", "mcp-newton", "iterative"):

        def run_from(s: tuple[float, float]) -> Run:
            if method == "mcp":
                r = _run_mcp_ipopt(tools, s)
                if r.success:
                    return r
                # Near the edge of D IPOPT can be drawn past it; the damped Newton method
                # on the same complementarity problem keeps every iterate inside D.
                n = _run_mcp_newton(tools, s)
                return Run(s, n.p, n.q, n.success, f"{r.status} -> newton {n.status}",
                           f"IPOPT: {r.message}; Newton (smoothed Fischer-Burmeister) from the same start: "
                           f"{n.message}", r.nit + n.nit, r.nfev + n.nfev, r.ngev + n.ngev,
                           r.wall_time_s + n.wall_time_s)
            if method == "mcp-newton":
                return _run_mcp_newton(tools, s)
            return _run_iterative(game, sigma, truncation, s, tol, max_iter or 200)

        if method == "iterative":
            options["tol"] = tol
        pts = _starts(tools, starts, seed, 9)
        options["starts"] = [list(s) for s in pts]
        runs.extend(run_from(s) for s in pts)
        if not any(r.success for r in runs) and isinstance(starts, (int, np.integer, type(None))):
            # Every screened start failed: widen the search with seeded random starts.
            extra = _random_admissible(tools, int(starts or 9), None if seed is None else seed + 1)
            options["retry_starts"] = [list(s) for s in extra]
            runs.extend(run_from(s) for s in extra)
        found = [(r.p, r.q) for r in runs if r.success]
    elif method == "exhaustive":
        options.update(grid=grid, crossing_tol=1.0 / (grid - 1))
        grid_run, candidates = _exhaustive(game, sigma, truncation, grid, 1.0 / (grid - 1))
        runs.append(grid_run)
        for c in candidates:
            r = _run_mcp_newton(tools, c)
            runs.append(r)
        found = [(r.p, r.q) for r in runs[1:] if r.success]
    else:  # pgd
        if isinstance(starts, (int, np.integer)) or starts is None:
            pts = _random_admissible(tools, int(starts or 10), seed)
        else:
            pts = _starts(tools, starts, seed, 10)
        options.update(starts=[list(s) for s in pts], eta=eta, kappa=kappa, epsilon=epsilon)
        for s in pts:
            runs.append(_run_iterative(game, sigma, truncation, s, epsilon, max_iter or 10_000,
                                       br_method="pgd", br_options={"eta": eta, "kappa": kappa}))
        found = [(r.p, r.q) for r in runs if r.success]
    solve_time = time.perf_counter() - t0s
    t1 = time.perf_counter()
    dedup_tol = 1e-3 if method == "pgd" else DEDUP_TOL
    equilibria: list[Equilibrium] = []
    rejected: list[Equilibrium] = []
    for (p, q), count in _dedupe(found, dedup_tol):
        ev = tools.cm.evaluate(p, q)
        if certify_results:
            cert = certify(game, p, q, sigma, truncation, rtol=rtol)
        else:
            cert = Certificate(p=p, q=q, J1=ev.J1, J2=ev.J2, deviation_gain=(math.nan, math.nan),
                               best_deviation=(math.nan, math.nan), kkt_residual=(math.nan, math.nan),
                               rho=ev.rho, truncation_bound=ev.truncation_bound, tolerance=(math.nan, math.nan),
                               certified=False, reason="not certified (certify_results=False)",
                               sigma=sigma, truncation=truncation)
        if method != "pgd" and certify_results and not cert.certified:
            rejected.append(Equilibrium(p, q, ev.J1, ev.J2, cert, count))
            continue
        equilibria.append(Equilibrium(p, q, ev.J1, ev.J2, cert, count))
    certify_time = time.perf_counter() - t1
    equilibria.sort(key=lambda e: (e.p, e.q))
    front, best = _pareto(equilibria) if equilibria else ((), None)
    n_ok = sum(r.success for r in runs)
    if method == "pgd":
        success = bool(equilibria)
        message = (f"{n_ok} of {len(runs)} runs converged to {len(equilibria)} distinct end point(s) "
                   "(approximate equilibria by construction; see their certificates)")
    else:
        success = any(e.certified for e in equilibria) if certify_results else bool(equilibria)
        message = f"{len(equilibria)} distinct equilibri{'um' if len(equilibria) == 1 else 'a'}"
        message += " (certified)" if certify_results else " (NOT certified: certify_results=False)"
        dropped = ""
        if rejected:
            dropped = (f"{len(rejected)} KKT point(s) failed certification and were set aside (see rejected): "
                       + "; ".join(f"({e.p:.6g}, {e.q:.6g}): {e.certificate.reason}" for e in rejected[:3]))
            message += "; " + dropped
        if not equilibria:
            reasons = sorted({r.message for r in runs if not r.success})
            parts = ([dropped] if dropped else []) + reasons[:3]
            message = "no equilibrium found" + (f": {'; '.join(parts)}" if parts else "")
    return SolveResult(
        equilibria=tuple(equilibria), best=best, pareto=front, success=success, message=message,
        runs=tuple(runs), method=method, sigma=sigma, truncation=truncation,
        nit=sum(r.nit for r in runs), nfev=sum(r.nfev for r in runs), ngev=sum(r.ngev for r in runs),
        setup_time_s=setup_time, solve_time_s=solve_time, certify_time_s=certify_time,
        wall_time_s=time.perf_counter() - t0,
        options=options, rejected=tuple(rejected),
    )
