"""The dispatcher: validate the options, run a method from its starts, certify, summarise.

Every candidate a method converges to is checked to lie in the admissible
set, deduplicated and certified (:func:`nash.certify`); only certified points
are reported as equilibria by the exact methods, the others are kept in
``SolveResult.rejected`` with the reason.  ``pgd`` reports its end points with
their (usually failed) certificates, because reproducing the paper's numbers
is its purpose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import (
    ErrorModel,
    Game,
    check_choice,
    check_int,
    check_positive,
    cost_model,
    make_sigma_backend,
    resolve_sigma,
    resolve_truncation,
)
from model.sigma import AUTO

from ..best_response import player_problem
from ..certificate import DEFAULT_GAIN_RTOL, Certificate, certificate
from ..kkt import KKTSystem, kkt_system
from .exhaustive import run_exhaustive
from .iterative import run_iterative
from .mcp import mcp_solver, run_mcp
from .newton import fischer_burmeister, run_newton
from .pgd import run_pgd
from .results import DEDUP_TOL, METHODS, PGD_DEDUP_TOL, Equilibrium, Run, SolveResult, dedupe, pareto_front
from .screening import SCREEN_GRID, admissible_extent, choose_starts, random_admissible

__all__ = ["solve"]

#: Default number of starts of the MCP methods and ``iterative`` / of ``pgd``.
DEFAULT_STARTS = 9
PGD_STARTS = 10


@dataclass(frozen=True)
class _Settings:
    method: str
    sigma: str
    truncation: int | None
    starts: Any
    seed: int | None
    tol: float
    max_iter: int | None
    grid: int
    eta: float
    kappa: float
    epsilon: float
    rtol: float
    certify: bool
    screen: int
    sigma_choice: str


def _settings(game, method, sigma, truncation, starts, seed, tol, max_iter, grid, eta, kappa, epsilon, rtol,
              certify_results, screen) -> _Settings:
    method = check_choice("method", method, METHODS)
    choice = "requested"
    if sigma is None and method == "pgd":
        # The paper's setting, where its graph fits; else the automatic choice.
        fits = make_sigma_backend("truncated", truncation).estimate(game.n).excess() is None
        sigma = "truncated" if fits else AUTO
    if sigma is None or sigma == AUTO:
        choice = f"auto for n = {game.n}"
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    if seed is not None:
        seed = check_int("seed", seed, 0)
    return _Settings(
        method=method, sigma=sigma, truncation=truncation, starts=starts, seed=seed,
        tol=check_positive("tol", tol), max_iter=None if max_iter is None else check_int("max_iter", max_iter),
        grid=check_int("grid", grid, 3), eta=check_positive("eta", eta), kappa=check_positive("kappa", kappa),
        epsilon=check_positive("epsilon", epsilon), rtol=check_positive("rtol", rtol),
        certify=bool(certify_results), screen=check_int("screen", screen, 3), sigma_choice=choice,
    )


def _run_from(s: _Settings, game: Game, system: KKTSystem, start: tuple[float, float],
              known: list[tuple[float, float]]) -> Run:
    if s.method == "mcp":
        r = run_mcp(system, start, known)
        if r.success:
            return r
        # Near the edge of D IPOPT can be drawn past it; the damped Newton method
        # on the same complementarity problem keeps every iterate inside D.
        n = run_newton(system, start)
        return Run(start, n.p, n.q, n.success, f"{r.status} -> newton {n.status}",
                   f"IPOPT: {r.message}; Newton (smoothed Fischer-Burmeister) from the same start: {n.message}",
                   r.nit + n.nit, r.nfev + n.nfev, r.ngev + n.ngev, r.wall_time_s + n.wall_time_s)
    if s.method == "mcp-newton":
        return run_newton(system, start)
    if s.method == "iterative":
        return run_iterative(game, s.sigma, s.truncation, start, s.tol, s.max_iter or 200)
    return run_pgd(game, s.sigma, s.truncation, start, s.epsilon, s.max_iter or 10_000, s.eta, s.kappa)


def _run(s: _Settings, game: Game, system: KKTSystem) -> tuple[list[Run], dict[str, Any], float]:
    """Every run of the method, the options it used, and the time spent choosing starts."""
    options: dict[str, Any] = {"seed": s.seed}
    em = system.cm.error_model
    t0 = time.perf_counter()
    if s.method == "exhaustive":
        options.update(grid=s.grid, crossing_tol=1.0 / (s.grid - 1))
        return run_exhaustive(game, s.sigma, s.truncation, system, s.grid), options, 0.0
    if s.method == "pgd":
        if isinstance(s.starts, (int, np.integer)) or s.starts is None:
            pts = random_admissible(em, int(s.starts or PGD_STARTS), s.seed)
        else:
            pts = choose_starts(system, s.starts, s.seed, PGD_STARTS, s.screen)
        options.update(starts=[list(p) for p in pts], eta=s.eta, kappa=s.kappa, epsilon=s.epsilon)
        screen = time.perf_counter() - t0
        return _run_all(s, game, system, pts, []), options, screen
    if s.method == "iterative":
        options["tol"] = s.tol
    pts = choose_starts(system, s.starts, s.seed, DEFAULT_STARTS, s.screen)
    screen = time.perf_counter() - t0
    options["starts"] = [list(p) for p in pts]
    runs = _run_all(s, game, system, pts, [])
    if not any(r.success for r in runs) and isinstance(s.starts, (int, np.integer, type(None))):
        # Every screened start failed: widen the search with seeded random starts.
        extra = random_admissible(em, int(s.starts or DEFAULT_STARTS), None if s.seed is None else s.seed + 1)
        options["retry_starts"] = [list(p) for p in extra]
        runs = _run_all(s, game, system, extra, runs)
    return runs, options, screen


def _run_all(s: _Settings, game: Game, system: KKTSystem, starts: list[tuple[float, float]], runs: list[Run]
             ) -> list[Run]:
    """Run from every start in turn; each run knows the equilibria found before it."""
    runs = list(runs)
    for start in starts:
        runs.append(_run_from(s, game, system, start, [(r.p, r.q) for r in runs if r.success]))
    return runs


def _uncertified(p: float, q: float, system: KKTSystem, s: _Settings) -> Certificate:
    nan2 = (math.nan, math.nan)
    ev = system.cm.evaluate(p, q)
    return Certificate(p=p, q=q, J1=ev.J1, J2=ev.J2, deviation_gain=nan2, best_deviation=nan2, kkt_residual=nan2,
                       rho=ev.rho, truncation_bound=ev.truncation_bound, tolerance=nan2, certified=False,
                       reason="not certified (certify_results=False)", sigma=s.sigma, truncation=s.truncation)


def _judge(s: _Settings, game: Game, system: KKTSystem, runs: list[Run]
           ) -> tuple[list[Equilibrium], list[Equilibrium]]:
    """Distinct end points, certified: (equilibria, rejected)."""
    found = [(r.p, r.q) for r in runs if r.success and math.isfinite(r.p)]
    equilibria: list[Equilibrium] = []
    rejected: list[Equilibrium] = []
    for (p, q), count in dedupe(found, PGD_DEDUP_TOL if s.method == "pgd" else DEDUP_TOL):
        cert = certificate(system, game, p, q, rtol=s.rtol) if s.certify else _uncertified(p, q, system, s)
        eq = Equilibrium(p, q, cert.J1, cert.J2, cert, count)
        if s.method != "pgd" and s.certify and not cert.certified:
            rejected.append(eq)
        else:
            equilibria.append(eq)
    equilibria.sort(key=lambda e: (e.p, e.q))
    return equilibria, rejected


def _verdict(s: _Settings, runs: list[Run], equilibria: list[Equilibrium], rejected: list[Equilibrium],
             em: ErrorModel) -> tuple[bool, str]:
    n_ok = sum(r.success for r in runs)
    if s.method == "pgd":
        return bool(equilibria), (f"{n_ok} of {len(runs)} runs converged to {len(equilibria)} distinct end "
                                  "point(s) (approximate equilibria by construction; see their certificates)")
    success = any(e.certified for e in equilibria) if s.certify else bool(equilibria)
    message = f"{len(equilibria)} distinct equilibri{'um' if len(equilibria) == 1 else 'a'}"
    message += " (certified)" if s.certify else " (NOT certified: certify_results=False)"
    dropped = ""
    if rejected:
        dropped = (f"{len(rejected)} KKT point(s) failed certification and were set aside (see rejected): "
                   + "; ".join(f"({e.p:.6g}, {e.q:.6g}): {e.certificate.reason}" for e in rejected[:3]))
        message += "; " + dropped
    if not equilibria:
        reasons = sorted({r.message for r in runs if not r.success})
        parts = ([dropped] if dropped else []) + reasons[:3]
        message = (f"no equilibrium found from {len(runs)} start(s)" + (f": {'; '.join(parts)}" if parts else "")
                   + f" ({admissible_extent(em)})")
    return success, message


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
    screen: int = SCREEN_GRID,
) -> SolveResult:
    """Find the Nash equilibria of ``game``.

    Parameters
    ----------
    game : Game
    method : {"mcp", "mcp-newton", "iterative", "exhaustive", "pgd"}
        See :mod:`nash.equilibrium`.  Default ``"mcp"``.
    sigma : {"auto", "exact", "structured", "truncated"}, optional
        Σ∞ backend; default ``"auto"`` (exact for small games, structured
        above: :func:`model.sigma.choose_sigma`), except ``"truncated"`` for
        ``pgd`` (the paper's setting) where its graph fits.  The result says
        which was used and how it was chosen (``sigma``, ``sigma_choice``).
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).
    starts : int or list of (p, q)
        Number of start points (default 9 for the MCP methods and
        ``iterative``, 10 for ``pgd``) or the points themselves.  An integer
        ``k`` takes the (at most ``k``) local minima of the natural KKT residual
        on the ``screen``×``screen`` grid inside the admissible set, best first — each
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
    screen : int
        Points per axis of the screening grid (default 11; see
        :mod:`nash.equilibrium.screening`).

    Returns
    -------
    SolveResult

    Raises
    ------
    OptionError
        Unknown method or backend (the message lists the valid ones), bad option.

    Examples
    --------
    >>> from model import load_game
    >>> res = solve(load_game("examples/scalar.toml"))      # doctest: +SKIP
    >>> e = res.equilibria[0]; e.p, e.q, e.certified         # doctest: +SKIP
    """
    t0 = time.perf_counter()
    s = _settings(game, method, sigma, truncation, starts, seed, tol, max_iter, grid, eta, kappa, epsilon, rtol,
                  certify_results, screen)
    # Graphs and solvers are built once per game and backend (cached); their
    # construction is reported apart from the solve itself.
    cm = cost_model(game, s.sigma, s.truncation)
    system = kkt_system(cm)
    mcp_solver(cm.graphs)
    fischer_burmeister(cm.graphs)
    player_problem(game, s.sigma, s.truncation, 1)
    player_problem(game, s.sigma, s.truncation, 2)
    setup_time = time.perf_counter() - t0
    t_solve = time.perf_counter()
    runs, options, screen_time = _run(s, game, system)
    solve_time = time.perf_counter() - t_solve
    t_cert = time.perf_counter()
    equilibria, rejected = _judge(s, game, system, runs)
    certify_time = time.perf_counter() - t_cert
    front, best = pareto_front(equilibria) if equilibria else ((), None)
    success, message = _verdict(s, runs, equilibria, rejected, cm.error_model)
    return SolveResult(
        equilibria=tuple(equilibria), best=best, pareto=front, success=success, message=message,
        runs=tuple(runs), method=s.method, sigma=s.sigma, truncation=s.truncation,
        nit=sum(r.nit for r in runs), nfev=sum(r.nfev for r in runs), ngev=sum(r.ngev for r in runs),
        setup_time_s=setup_time, solve_time_s=solve_time, certify_time_s=certify_time,
        wall_time_s=time.perf_counter() - t0, options=options, rejected=tuple(rejected), screen_time_s=screen_time,
        sigma_choice=s.sigma_choice,
    )
