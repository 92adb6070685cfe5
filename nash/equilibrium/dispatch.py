"""The dispatcher: validate the options, run a method from its starts, certify, summarise.

Every candidate a method converges to is checked to lie in the admissible
set, deduplicated and certified (:func:`nash.certify`); only certified points
are reported as equilibria by the exact methods, the others are kept in
``SolveResult.rejected`` with the reason.  A method whose end points are
approximate by construction (``EquilibriumMethod.exact`` false: the paper's
``pgd``) has them reported with their (usually failed) certificates, because
reproducing the paper's numbers is its purpose.  The dispatcher never asks
which method it runs: the method's class says what differs
(:mod:`nash.equilibrium.base`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import ErrorModel, Game, cost_model
from model.errors import PolicyError
from model.sigma import AUTO, resolve_sigma, resolve_truncation
from model.validation import check_int, check_positive

from ..best_response import player_problem
from ..certificate import DEFAULT_GAIN_RTOL, Certificate, certificate
from ..kkt import KKTSystem, kkt_system
from .base import EquilibriumMethod, SolveContext
from .registry import DEFAULT_METHOD, make_method
from .results import Equilibrium, Run, SolveResult, dedupe, pareto_front
from .screening import admissible_extent, screen_grid

__all__ = ["solve"]


@dataclass(frozen=True)
class _Settings:
    sigma: str
    truncation: int | None
    sigma_choice: str
    rtol: float
    certify: bool


def _settings(
    game: Game, method: EquilibriumMethod, sigma: Any, truncation: Any, rtol: Any, certify_results: Any
) -> _Settings:
    choice = "requested"
    if sigma is None:
        sigma = method.default_sigma(game)
        if sigma is not None:
            choice = f"{method.name}'s default"
    if sigma is None or sigma == AUTO:
        choice = f"auto for n = {game.n}"
    sigma = resolve_sigma(sigma, game.n, truncation)
    return _Settings(
        sigma=sigma,
        truncation=resolve_truncation(sigma, truncation),
        sigma_choice=choice,
        rtol=check_positive("rtol", rtol),
        certify=bool(certify_results),
    )


def _check_starts(starts: Any) -> Any:
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, (bool, np.bool_)):
        return check_int("starts", starts, 1)
    return starts


def _uncertified(p: float, q: float, system: KKTSystem, s: _Settings) -> Certificate:
    nan2 = (math.nan, math.nan)
    ev = system.cm.evaluate(p, q)
    return Certificate(
        p=p,
        q=q,
        J1=ev.J1,
        J2=ev.J2,
        deviation_gain=nan2,
        best_deviation=nan2,
        kkt_residual=nan2,
        rho=ev.rho,
        truncation_bound=ev.truncation_bound,
        tolerance=nan2,
        certified=False,
        reason="not certified (certify_results=False)",
        sigma=s.sigma,
        truncation=s.truncation,
    )


def _judge(
    s: _Settings, method: EquilibriumMethod, game: Game, system: KKTSystem, runs: list[Run]
) -> tuple[list[Equilibrium], list[Equilibrium]]:
    """Distinct end points, certified: (equilibria, rejected)."""
    found = [(r.p, r.q) for r in runs if r.success and math.isfinite(r.p)]
    equilibria: list[Equilibrium] = []
    rejected: list[Equilibrium] = []
    for (p, q), count in dedupe(found, method.dedup_tol):
        cert = certificate(system, game, p, q, rtol=s.rtol) if s.certify else _uncertified(p, q, system, s)
        eq = Equilibrium(p, q, cert.J1, cert.J2, cert, count)
        if method.exact and s.certify and not cert.certified:
            rejected.append(eq)
        else:
            equilibria.append(eq)
    equilibria.sort(key=lambda e: (e.p, e.q))
    return equilibria, rejected


def _verdict(
    s: _Settings,
    method: EquilibriumMethod,
    runs: list[Run],
    equilibria: list[Equilibrium],
    rejected: list[Equilibrium],
    em: ErrorModel,
) -> tuple[bool, str]:
    n_ok = sum(r.success for r in runs)
    if not method.exact:
        return bool(equilibria), (
            f"{n_ok} of {len(runs)} runs converged to {len(equilibria)} distinct end "
            "point(s) (approximate equilibria by construction; see their certificates)"
        )
    success = any(e.certified for e in equilibria) if s.certify else bool(equilibria)
    message = f"{len(equilibria)} distinct equilibri{'um' if len(equilibria) == 1 else 'a'}"
    message += " (certified)" if s.certify else " (NOT certified: certify_results=False)"
    dropped = ""
    if rejected:
        dropped = (
            f"{len(rejected)} KKT point(s) failed certification and were set aside (see rejected): "
            + "; ".join(f"({e.p:.6g}, {e.q:.6g}): {e.certificate.reason}" for e in rejected[:3])
        )
        message += "; " + dropped
    if not equilibria:
        reasons = sorted({r.message for r in runs if not r.success})
        parts = ([dropped] if dropped else []) + reasons[:3]
        message = (
            f"no equilibrium found from {len(runs)} start(s)"
            + (f": {'; '.join(parts)}" if parts else "")
            + f" ({admissible_extent(em)})"
        )
    return success, message


def solve(
    game: Game,
    method: str = DEFAULT_METHOD,
    sigma: str | None = None,
    truncation: int | None = None,
    *,
    options: Mapping[str, Any] | None = None,
    starts: int | list[tuple[float, float]] | None = None,
    seed: int | None = 0,
    screen: int | None = None,
    rtol: float = DEFAULT_GAIN_RTOL,
    certify_results: bool = True,
    policy: Any = None,
    max_period: int | None = None,
    paths: int | None = None,
    steps: int | None = None,
    weights: tuple[Any, Any] | None = None,
) -> Any:
    """Find the Nash equilibria of ``game``.

    Parameters
    ----------
    game : Game
        The game.
    method : {"mcp", "mcp-newton", "iterative", "exhaustive", "pgd"}
        See :mod:`nash.equilibrium` (:data:`~nash.equilibrium.registry.METHODS`).
        Default ``"mcp"``.
    sigma : {"auto", "exact", "exact-symbolic", "structured", "truncated"}, optional
        Σ∞ backend; default ``"auto"`` (by the game's size:
        :func:`model.sigma.choose_sigma`), except ``"truncated"`` for ``pgd``
        (the paper's setting) up to :data:`~nash.names.PGD_SERIES_MAX_N` states.  The result says which was
        used and how it was chosen (``sigma``, ``sigma_choice``).
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).
    options : dict, optional
        The method's own options, as ``scipy.optimize.minimize`` takes them:
        ``"mcp-newton"``: ``max_iter``, ``eps0``; ``"iterative"``: ``tol``,
        ``max_iter``; ``"exhaustive"``: ``grid`` (the paper's step is
        ``1/(grid − 1)``); ``"pgd"``: ``eta``, ``kappa``, ``epsilon``,
        ``max_iter``; ``"mcp"`` has none.  Each method's class declares them
        with their defaults (``method_class(name).options``); the solvers page
        of the documentation lists them.
    starts : int or list of (p, q)
        Number of start points (default 9; ``pgd``: 10) or the points
        themselves.  An integer ``k`` takes the (at most ``k``) local minima of
        the natural KKT residual on the ``screen × screen`` grid inside the
        admissible set, best first — each equilibrium is a zero of that
        residual — and, if every one of them fails, ``k`` seeded random
        admissible points; ``pgd`` takes ``k`` seeded random admissible
        points, as the paper does; ``exhaustive`` takes none.
    seed : int, optional
        Seed of the random starts.
    screen : int, optional
        Points per axis of the screening grid; by default 11, and 6 above 50 states
        (:func:`~nash.equilibrium.screening.screen_grid`).
    rtol : float
        Deviation-gain tolerance of the certificates.
    certify_results : bool
        Certify every equilibrium (default).  Without it, nothing is marked
        certified.
    policy : str or (str, str), optional
        The players' scheduling classes (:mod:`model.policies`): ``"bernoulli"`` (the default, the
        paper's game, solved by ``method``), ``"periodic"``, or one class per player, e.g.
        ``("periodic", "bernoulli")``.  With a periodic player the game is solved by enumeration
        (:func:`nash.schedules.solve_schedules`) and a :class:`~nash.schedules.ScheduleSolveResult`
        is returned; with a threshold player (``"threshold"``, ``("threshold", "bernoulli")``, ...) by
        best-response iteration on Monte Carlo costs (:func:`nash.schedules.solve_thresholds`, ``seed`` its
        seed) and a :class:`~nash.schedules.ThresholdSolveResult` is returned.
    max_period : int, optional
        With a periodic player: the longest period it may choose (default: four times its expected
        interval between transmissions at the Bernoulli equilibrium).
    paths, steps : int, optional
        With a threshold player: the Monte Carlo paths and steps of every batch (defaults of
        :func:`nash.schedules.solve_thresholds`).
    weights : (array_like or None, array_like or None), optional
        With a threshold player: each threshold player's weight ``S_i`` (default the identity).

    Returns
    -------
    SolveResult or ScheduleSolveResult
        The certified equilibria, the points set aside, every run and the timings; for a game with a
        periodic player, its equilibria certified over the range of periods searched.

    Raises
    ------
    OptionError
        Unknown method, backend or option (the message lists the valid ones), or a bad value.
    PolicyError
        An unknown policy class, a method or backend given for a game with a periodic player, or a
        range of periods out of reach.
    ProblemSizeError
        The game is too large for the backend (before anything is built).
    ProbabilityError
        A start point given is not in ``[0, 1]²``.

    Examples
    --------
    >>> from model import load_game
    >>> res = solve(load_game("examples/scalar.toml"))
    >>> e = res.equilibria[0]
    >>> print(f"{e.p:.6f} {e.q:.6f} {e.certified}")
    0.392127 0.521685 True
    >>> solve(load_game("examples/scalar.toml"), "pgd", options={"eta": 1e-3}).method
    'pgd'
    """
    if policy is not None and _with_threshold(policy):
        return _solve_thresholds(
            game, method, sigma, truncation, options, policy, max_period, seed, paths, steps, weights
        )
    if paths is not None or steps is not None or weights is not None:
        raise PolicyError(
            "paths, steps and weights apply to a game with a threshold player: give policy='threshold'"
        )
    if policy is not None and _with_schedules(policy):
        return _solve_schedules(game, method, sigma, truncation, options, policy, max_period, rtol)
    if max_period is not None:
        raise PolicyError(
            "max_period applies to a periodic player: give policy='periodic' (or a pair of classes)"
        )
    t0 = time.perf_counter()
    m = make_method(method, options)
    s = _settings(game, m, sigma, truncation, rtol, certify_results)
    context_args = {
        "starts": _check_starts(starts),
        "seed": None if seed is None else check_int("seed", seed, 0),
        "screen": screen_grid(game.n) if screen is None else check_int("screen", screen, 3),
    }
    # What the method's runs and the certificates use is built (once per game structure and
    # backend) before the clock of the solve starts.
    cm = cost_model(game, s.sigma, s.truncation)
    system = kkt_system(cm)
    context = SolveContext(game=game, sigma=s.sigma, truncation=s.truncation, system=system, **context_args)
    m.prepare(context)
    if s.certify:
        for player in (1, 2):
            player_problem(game, s.sigma, s.truncation, player)
    setup_time = time.perf_counter() - t0
    t_solve = time.perf_counter()
    out = m.runs(context)
    solve_time = time.perf_counter() - t_solve
    t_cert = time.perf_counter()
    equilibria, rejected = _judge(s, m, game, system, out.runs)
    certify_time = time.perf_counter() - t_cert
    front, best = pareto_front(equilibria) if equilibria else ((), None)
    success, message = _verdict(s, m, out.runs, equilibria, rejected, cm.error_model)
    runs = out.runs
    return SolveResult(
        equilibria=tuple(equilibria),
        best=best,
        pareto=front,
        success=success,
        message=message,
        runs=tuple(runs),
        method=m.name,
        sigma=s.sigma,
        truncation=s.truncation,
        nit=sum(r.nit for r in runs),
        nfev=sum(r.nfev for r in runs),
        ngev=sum(r.ngev for r in runs),
        setup_time_s=setup_time,
        solve_time_s=solve_time,
        certify_time_s=certify_time,
        wall_time_s=time.perf_counter() - t0,
        options=out.options,
        rejected=tuple(rejected),
        screen_time_s=out.screen_time_s,
        sigma_choice=s.sigma_choice,
    )


def _with_schedules(policy: Any) -> bool:
    """Whether ``policy`` asks for a game with a periodic player (checked: one class, or a pair of them)."""
    from model.names import GAME_POLICY_CLASSES

    if isinstance(policy, str):
        classes: tuple = (policy, policy)
    elif isinstance(policy, (tuple, list)):
        classes = tuple(policy)
    else:
        classes = ()
    if len(classes) != 2 or any(c not in GAME_POLICY_CLASSES for c in classes):
        raise PolicyError(
            f"policy must be one of {list(GAME_POLICY_CLASSES)} or a pair of them, got {policy!r}"
        )
    return classes != (GAME_POLICY_CLASSES[0], GAME_POLICY_CLASSES[0])


def _with_threshold(policy: Any) -> bool:
    """Whether ``policy`` names a threshold player (one class, or a pair of classes)."""
    if isinstance(policy, str):
        return policy == "threshold"
    return isinstance(policy, (tuple, list)) and "threshold" in policy


def _solve_thresholds(
    game, method, sigma, truncation, options, policy, max_period, seed, paths, steps, weights
):
    from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
    from ..schedules import solve_thresholds

    _refuse_bernoulli_options(method, sigma, truncation, options, "a threshold player's costs are simulated")
    return solve_thresholds(
        game,
        policy,
        paths=DEFAULT_THRESHOLD_PATHS if paths is None else paths,
        steps=DEFAULT_THRESHOLD_STEPS if steps is None else steps,
        seed=0 if seed is None else seed,
        max_period=max_period,
        weights=(None, None) if weights is None else weights,
    )


def _refuse_bernoulli_options(method, sigma, truncation, options, why: str) -> None:
    defaults = (
        ("method", method, DEFAULT_METHOD),
        ("sigma", sigma, None),
        ("truncation", truncation, None),
        ("options", options, None),
    )
    given = [name for name, value, default in defaults if value != default]
    if given:
        raise PolicyError(
            f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} to the Bernoulli game; {why}"
        )


def _solve_schedules(game, method, sigma, truncation, options, policy, max_period, rtol):
    from ..schedules import solve_schedules

    defaults = (
        ("method", method, DEFAULT_METHOD),
        ("sigma", sigma, None),
        ("truncation", truncation, None),
        ("options", options, None),
    )
    given = [name for name, value, default in defaults if value != default]
    if given:
        raise PolicyError(
            f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} to the Bernoulli game; a game with a "
            "periodic player is solved by enumerating its periods, its costs exactly"
        )
    return solve_schedules(game, policy, max_period, rtol)
