"""Best responses: one player's optimal scheduling probability against a fixed opponent.

Player 1 minimises ``J1(p, q)`` over ``p``; player 2 maximises ``J2(p, q)`` over
``q``.  Internally both are written as minimising ``f(x; y)`` over the player's
own probability ``x`` with the opponent's ``y`` fixed: ``f = J1(x, y)`` for
player 1 and ``f = −J2(y, x)`` for player 2.

Two methods:

``"ipopt"`` (default)
    The global best response on the admissible part of ``[0, 1]``.  The
    admissible interval(s) for the fixed opponent are located first (see
    :mod:`model.admissible`:
    outside ``D`` the cost graph has no meaning), ``f`` is scanned on each,
    and IPOPT polishes the best scanned points as a box-constrained NLP in one
    variable.  One parametric ``nlpsol`` per player and Σ backend is built
    once (the opponent's probability is the NLP parameter) and reused.
``"pgd"``
    The paper's Algorithm 1: projected gradient steps ``x ← Π(x − η f'(x))``
    until ``|x_new − x| ≤ κ`` (defaults ``η = κ = 1e-4``).  It is the
    baseline, reproduced as printed but with the derivative of the cost
    itself, ``∂J1/∂p = tr(Λ̃Σ_p) − cλ11`` (the paper writes ``+λ11``, which
    contradicts its own cost; see :mod:`model.costs`).

A best response need not exist: when the player's objective keeps improving as
``ρ → 1`` at an edge of ``D``, there is no minimiser.  That is reported as
``success = False`` with the edge, never as a point at the edge.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from model import (
    Game,
    InadmissibleError,
    OptionError,
    admissible_intervals,
    check_choice,
    check_int,
    check_positive,
    check_probability,
    cost_model,
    resolve_truncation,
    spectral_radius,
)

from .kkt import IPOPT_DEFAULTS

__all__ = [
    "BR_METHODS",
    "DEFAULT_SCAN",
    "BestResponseResult",
    "PlayerProblem",
    "best_response",
    "check_player",
    "ipopt_options_key",
    "player_problem",
    "projected_gradient",
]

BR_METHODS = ("ipopt", "pgd")

#: Points of the coarse scan on each admissible interval.
DEFAULT_SCAN = 41


def check_player(player: Any) -> int:
    """Return ``player`` as 1 or 2, else raise :class:`OptionError`."""
    if isinstance(player, (bool, np.bool_)) or player not in (1, 2):
        raise OptionError(f"player must be 1 or 2, got {player!r}")
    return int(player)


@dataclass(frozen=True)
class BestResponseResult:
    """A best response of one player against a fixed opponent.

    Attributes
    ----------
    player : int
        1 (chooses ``p``, minimises ``J1``) or 2 (chooses ``q``, maximises ``J2``).
    against : float
        The opponent's fixed probability.
    x : float
        The best response (the player's probability of not transmitting).  With
        ``success = False`` it is the last iterate, not a best response.
    J : float
        The player's own cost at ``x`` (``J1`` for player 1, ``J2`` for player 2).
    success : bool
        True only if a minimiser was found and verified (solver converged, point
        admissible, not beaten by any scanned point).
    status : str
        Solver status (IPOPT's ``return_status``, or a short code such as
        ``"no_minimiser"``, ``"left_admissible_set"``, ``"max_iter"``).
    message : str
        Human-readable explanation.
    nit : int
        Iterations (IPOPT iterations summed over starts, or gradient steps).
    nfev, ngev : int
        Evaluations of the cost and of its derivative.
    multiplier : float
        Multiplier of the active bound of ``x`` (0 when ``x`` is interior); its
        sign follows CasADi: positive at an upper bound, negative at a lower one.
    active_bound : str or None
        ``"lower"`` or ``"upper"`` when ``x`` sits on a bound of ``[0, 1]``.
    interval : tuple of float
        The admissible interval the answer lies in.
    edge : float or None
        When no minimiser exists: the edge of ``D`` the objective improves towards.
    rho : float
        ``ρ`` at the answer.
    method, sigma : str
    truncation : int or None
    wall_time_s : float
    """

    player: int
    against: float
    x: float
    J: float
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    ngev: int
    multiplier: float
    active_bound: str | None
    interval: tuple[float, float] | None
    edge: float | None
    rho: float
    method: str
    sigma: str
    truncation: int | None
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["interval"] = list(self.interval) if self.interval is not None else None
        return d

    def format(self) -> str:
        """The best response (or why there is none) and the solver statistics, as text."""
        own, other = ("p", "q") if self.player == 1 else ("q", "p")
        goal = "minimises J1" if self.player == 1 else "maximises J2"
        lines = [f"player {self.player} ({goal}) against {other} = {self.against:g}   method: {self.method}"]
        if self.success:
            lines.append(f"best response {own} = {self.x:.12g}   J{self.player} = {self.J:.12g}   rho = {self.rho:.6g}")
            if self.active_bound:
                lines.append(f"on the {self.active_bound} bound of [0, 1] (multiplier {self.multiplier:.4g})")
            lines.append(self.message)
        else:
            lines.append(f"FAILED ({self.status}): {self.message}")
        lines.append(f"iterations {self.nit}, evaluations {self.nfev} + {self.ngev}; "
                     f"wall time {self.wall_time_s * 1e3:.2f} ms")
        return "\n".join(lines)


class PlayerProblem:
    """Graphs and the parametric IPOPT solver of one player's best response.

    The objective to minimise is ``f(x; y) = J1(x, y)`` for player 1 and
    ``f(x; y) = −J2(y, x)`` for player 2; ``x`` is the player's own
    probability, ``y`` the opponent's.  Built once per game, backend and
    player by :func:`player_problem`.
    """

    def __init__(
        self, game: Game, sigma: str, truncation: int | None, player: int, options: tuple = ()
    ) -> None:
        self.cm = cost_model(game, sigma, truncation)
        self.player = player
        x = ca.SX.sym("x")
        y = ca.SX.sym("y")
        if player == 1:
            f = self.cm.J1(x, y)
        else:
            f = -self.cm.J2(y, x)
        df = ca.gradient(f, x)
        self.f = ca.Function(f"f{player}", [x, y], [f], ["x", "y"], ["f"])
        self.df = ca.Function(f"df{player}", [x, y], [df], ["x", "y"], ["df"])
        self._maps: dict[int, ca.Function] = {}
        # The objective is divided by a parameter s ~ |f| so that IPOPT's tolerance
        # is relative: costs scaled by 1e4 are the same game and must solve the same.
        s = ca.SX.sym("s")
        try:
            self.solver = ca.nlpsol(f"br{player}", "ipopt", {"x": x, "p": ca.vertcat(y, s), "f": f / s},
                                    {**IPOPT_DEFAULTS, **dict(options)})
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "rejected"
            raise OptionError(f"ipopt_options were rejected by CasADi/IPOPT: {first}") from None

    def scan(self, xs: np.ndarray, y: float) -> np.ndarray:
        n = len(xs)
        fm = self._maps.get(n)
        if fm is None:
            fm = self._maps[n] = self.f.map(n)
        return np.array(fm(ca.DM(xs).T, y)).ravel()

    def own_cost(self, f_value: float) -> float:
        return f_value if self.player == 1 else -f_value

    def rho(self, x: float, y: float) -> float:
        em = self.cm.error_model
        return spectral_radius(em, x, y) if self.player == 1 else spectral_radius(em, y, x)


@lru_cache(maxsize=64)
def player_problem(
    game: Game, sigma: str, truncation: int | None, player: int, options: tuple = ()
) -> PlayerProblem:
    """The :class:`PlayerProblem` of ``player``, built once and cached.

    ``options`` are extra IPOPT options as a sorted tuple of pairs
    (:func:`ipopt_options_key`).
    """
    return PlayerProblem(game, sigma, truncation, player, options)


def ipopt_options_key(options: Any) -> tuple:
    """User IPOPT options as a hashable, sorted tuple (validated)."""
    if options is None:
        return ()
    if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
        raise OptionError(f"ipopt_options must be a dict of CasADi/IPOPT options, got {options!r}")
    try:
        key = tuple(sorted(options.items()))
        hash(key)
    except TypeError:
        raise OptionError("ipopt_options values must be numbers or strings") from None
    return key


def _intervals(tools: PlayerProblem, y: float) -> list[tuple[float, float]]:
    return admissible_intervals(tools.cm.error_model, tools.player, y, grid=41, tol=1e-13)


def _scan_points(lo: float, hi: float, n: int, d_edge_lo: bool, d_edge_hi: bool) -> np.ndarray:
    xs = list(np.linspace(lo, hi, n))
    width = hi - lo
    # Near an edge of D the objective can turn sharply (Σ∞ grows like 1/(1 − ρ));
    # a geometric approach to the edge sees that a uniform grid would miss.
    for k in range(2, 9):
        if d_edge_hi:
            xs.append(hi - width * 10.0**-k)
        if d_edge_lo:
            xs.append(lo + width * 10.0**-k)
    return np.unique(np.clip(np.array(xs), lo, hi))


def _result(tools, y, method, t0, **kw) -> BestResponseResult:
    cm = tools.cm
    x = kw.pop("x")
    fval = kw.pop("f")
    return BestResponseResult(
        player=tools.player, against=y, x=float(x), J=float(tools.own_cost(fval)),
        rho=float(tools.rho(x, y)), method=method, sigma=cm.sigma, truncation=cm.truncation,
        wall_time_s=time.perf_counter() - t0, **kw,
    )


def _ipopt_best_response(tools: PlayerProblem, y: float, scan: int, t0: float) -> BestResponseResult:
    intervals = _intervals(tools, y)
    name = "p" if tools.player == 1 else "q"
    other = "q" if tools.player == 1 else "p"
    if not intervals:
        raise InadmissibleError(
            f"no admissible {name} against {other} = {y:g}: rho >= 1 for every {name} in [0, 1], "
            "so the error covariance has no steady state"
        )
    nfev = ngev = nit = 0
    candidates = []  # (f, x, interval, lo_is_edge, hi_is_edge)
    scanned = []
    for lo, hi in intervals:
        lo_edge, hi_edge = lo > 0.0, hi < 1.0
        xs = _scan_points(lo, hi, scan, lo_edge, hi_edge)
        fs = tools.scan(xs, y)
        nfev += len(xs)
        ok = np.isfinite(fs)
        scanned.append((xs[ok], fs[ok], (lo, hi), lo_edge, hi_edge))
    best_scan = min((fs.min(), xs[np.argmin(fs)], iv, le, he) for xs, fs, iv, le, he in scanned if len(fs))
    # No minimiser: the lowest scanned value sits at an edge of D (not of the box).
    fmin, xmin, iv, le, he = best_scan
    at_edge = (he and xmin == iv[1]) or (le and xmin == iv[0])
    if at_edge:
        # Trust it only if the objective improves steadily along the geometric
        # approach to the edge (not a single value spoilt by rounding near ρ = 1).
        xs_e, fs_e = next((a, b) for a, b, ivl, _, _ in scanned if ivl == iv)
        order = np.argsort(np.abs(xs_e - xmin))[:5]
        approach = fs_e[order][::-1]            # farthest first, the edge last
        at_edge = bool(np.all(np.diff(approach) < 0))
    if at_edge:
        side = "upper" if xmin == iv[1] else "lower"
        return _result(
            tools, y, "ipopt", t0, x=xmin, f=fmin, success=False, status="no_minimiser",
            message=(
                f"no best response: player {tools.player}'s objective keeps improving as rho -> 1 at the "
                f"{side} edge {name} = {xmin:.10g} of the admissible set (against {other} = {y:g}); "
                "there is no optimum"
            ),
            nit=0, nfev=nfev, ngev=0, multiplier=0.0, active_bound=None, interval=iv, edge=float(xmin),
        )
    # Local minima of the scan, best first, polished by IPOPT.
    for xs, fs, ivl, le_, he_ in scanned:
        if not len(fs):
            continue
        idx = [i for i in range(len(fs))
               if (i == 0 or fs[i] <= fs[i - 1]) and (i == len(fs) - 1 or fs[i] <= fs[i + 1])]
        for i in idx:
            candidates.append((fs[i], xs[i], ivl, le_, he_))
    candidates.sort(key=lambda c: c[0])
    best = None
    statuses = []
    scale_f = max(1.0, abs(fmin))
    for f0, x0, ivl, le_, he_ in candidates[:3]:
        sol = tools.solver(x0=x0, p=[y, scale_f], lbx=ivl[0], ubx=ivl[1])
        st = tools.solver.stats()
        nit += int(st.get("iter_count", 0))
        nfev += int(st.get("n_call_nlp_f", 0))
        ngev += int(st.get("n_call_nlp_grad_f", 0))
        statuses.append(st["return_status"])
        xf, ff, lam = float(sol["x"]), float(sol["f"]) * scale_f, float(sol["lam_x"]) * scale_f
        status = st["return_status"]
        if not st["success"]:
            # IPOPT sometimes stalls at rounding level (e.g. Search_Direction_Becomes_Too_Small);
            # accept the point only if it is stationary to rounding and inside the interval.
            g = float(tools.df(xf, y))
            interior = ivl[0] < xf < ivl[1]
            if not (interior and math.isfinite(ff) and abs(g) <= 1e-9 * scale_f):
                continue
            status = f"{status} (accepted: |f'| = {abs(g):.1e} at rounding level)"
            lam = 0.0
        if best is None or ff < best[1]:
            best = (xf, ff, lam, ivl, le_, he_, status)
    if best is None:
        return _result(
            tools, y, "ipopt", t0, x=xmin, f=fmin, success=False, status=statuses[0] if statuses else "no_start",
            message=f"IPOPT failed from every start ({', '.join(statuses)}); the best scanned point is not "
                    "a verified best response",
            nit=nit, nfev=nfev, ngev=ngev, multiplier=0.0, active_bound=None, interval=iv, edge=None,
        )
    xf, ff, lam, ivl, le_, he_, status = best
    width = ivl[1] - ivl[0]
    scale = max(1.0, abs(ff))
    if ff > fmin + 1e-9 * scale:
        return _result(
            tools, y, "ipopt", t0, x=xf, f=ff, success=False, status="beaten_by_scan",
            message=f"IPOPT's answer f = {ff:.12g} is worse than the scanned point x = {xmin:.10g} "
                    f"(f = {fmin:.12g}); not a global best response",
            nit=nit, nfev=nfev, ngev=ngev, multiplier=lam, active_bound=None, interval=ivl, edge=None,
        )
    tol_x = 1e-9 * max(width, 1e-12)
    on_hi, on_lo = xf >= ivl[1] - tol_x, xf <= ivl[0] + tol_x
    if (on_hi and he_) or (on_lo and le_):
        edge = ivl[1] if on_hi else ivl[0]
        return _result(
            tools, y, "ipopt", t0, x=xf, f=ff, success=False, status="no_minimiser",
            message=(
                f"no best response: the objective of player {tools.player} improves up to the edge "
                f"{name} = {edge:.10g} of the admissible set (against {other} = {y:g}), where rho -> 1"
            ),
            nit=nit, nfev=nfev, ngev=ngev, multiplier=lam, active_bound=None, interval=ivl, edge=float(edge),
        )
    active = "upper" if (on_hi and ivl[1] == 1.0) else "lower" if (on_lo and ivl[0] == 0.0) else None
    if active:
        # IPOPT stops a hair inside an active bound; the minimiser is the bound itself.
        xf = ivl[1] if active == "upper" else ivl[0]
        ff = float(tools.f(xf, y))
    return _result(
        tools, y, "ipopt", t0, x=xf, f=ff, success=True, status=status,
        message="global best response on the admissible interval (scan + IPOPT)",
        nit=nit, nfev=nfev, ngev=ngev, multiplier=lam if active else 0.0, active_bound=active,
        interval=ivl, edge=None,
    )


def projected_gradient(
    gradient: Callable[[float], float], x0: float, eta: float, kappa: float, max_iter: int
) -> tuple[float, int, str]:
    """The paper's Algorithm 1: ``x ← Π[0,1](x − η f'(x))`` until ``|x_new − x| ≤ κ``.

    Returns
    -------
    x : float
        The last iterate.
    steps : int
        Gradient evaluations.
    status : str
        ``"converged"``, ``"max_iter"`` or ``"non_finite"`` (a gradient that
        is not a finite number; ``x`` is then the point where it was taken).
    """
    x = x0
    for k in range(1, max_iter + 1):
        g = gradient(x)
        if not math.isfinite(g):
            return x, k, "non_finite"
        x_new = min(1.0, max(0.0, x - eta * g))
        if abs(x_new - x) <= kappa:
            return x_new, k, "converged"
        x = x_new
    return x, max_iter, "max_iter"


def _pgd_best_response(
    tools: PlayerProblem, y: float, x0: float, eta: float, kappa: float, max_iter: int, t0: float
) -> BestResponseResult:
    """Algorithm 1 on the player's own objective, with the verdict on its end point."""
    df = tools.df
    x, k, status = projected_gradient(lambda v: float(df(v, y)), x0, eta, kappa, max_iter)
    if status == "non_finite":
        return _result(
            tools, y, "pgd", t0, x=x, f=float(tools.f(x, y)), success=False, status="non_finite",
            message=f"the gradient is not finite at x = {x:g}", nit=k, nfev=0, ngev=k,
            multiplier=0.0, active_bound=None, interval=None, edge=None,
        )
    if status == "max_iter":
        return _result(
            tools, y, "pgd", t0, x=x, f=float(tools.f(x, y)), success=False, status="max_iter",
            message=f"no convergence in {max_iter} projected-gradient steps", nit=max_iter, nfev=1,
            ngev=max_iter, multiplier=0.0, active_bound=None, interval=None, edge=None,
        )
    if not tools.rho(x, y) < 1.0:
        return _result(
            tools, y, "pgd", t0, x=x, f=float("nan"), success=False, status="left_admissible_set",
            message=f"the iterate x = {x:g} left the admissible set (rho >= 1); the cost graph means nothing there",
            nit=k, nfev=0, ngev=k, multiplier=0.0, active_bound=None, interval=None, edge=None,
        )
    active = "upper" if x == 1.0 else "lower" if x == 0.0 else None
    # At an active bound the multiplier is the derivative pushing against it (CasADi's sign).
    mult = -float(df(x, y)) if active else 0.0
    return _result(
        tools, y, "pgd", t0, x=x, f=float(tools.f(x, y)), success=True, status="converged",
        message=f"|x_new - x| <= kappa = {kappa:g} after {k} steps (Algorithm 1; a stationary point "
                "to the accuracy eta*|gradient| <= kappa, not a verified global best response)",
        nit=k, nfev=1, ngev=k, multiplier=mult, active_bound=active, interval=None, edge=None,
    )


def best_response(
    game: Game,
    player: int,
    opponent: float,
    method: str = "ipopt",
    sigma: str = "exact",
    truncation: int | None = None,
    *,
    scan: int = DEFAULT_SCAN,
    x0: float = 0.5,
    eta: float = 1e-4,
    kappa: float = 1e-4,
    max_iter: int = 100_000,
    ipopt_options: dict[str, Any] | None = None,
) -> BestResponseResult:
    """Best response of ``player`` to the opponent's fixed probability.

    Parameters
    ----------
    game : Game
    player : {1, 2}
        1 chooses ``p`` (minimises ``J1``), 2 chooses ``q`` (maximises ``J2``).
    opponent : float
        The opponent's probability of not transmitting, in ``[0, 1]``.
    method : {"ipopt", "pgd"}
        Global scan + IPOPT (default), or the paper's Algorithm 1.
    sigma : {"exact", "truncated"}
        Σ∞ backend; ``truncation`` is its ``t_p`` (default 400).
    scan : int
        Points of the coarse scan per admissible interval (``"ipopt"``).
    x0, eta, kappa, max_iter
        Start, step, stopping tolerance and iteration cap of ``"pgd"``.
    ipopt_options : dict, optional
        Options merged over :data:`IPOPT_DEFAULTS` (``"ipopt.max_iter"`` ...);
        a solver is built (once) per distinct set.

    Returns
    -------
    BestResponseResult

    Raises
    ------
    OptionError
        Unknown player, method or backend.
    ProbabilityError
        ``opponent`` (or ``x0``) not a number in ``[0, 1]``.
    InadmissibleError
        No probability of the player is admissible against this opponent.

    Examples
    --------
    >>> from model import load_game
    >>> br = best_response(load_game("examples/scalar.toml"), 1, 0.5)   # doctest: +SKIP
    >>> br.success, round(br.x, 4)                                      # doctest: +SKIP
    """
    t0 = time.perf_counter()
    player = check_player(player)
    y = check_probability("opponent", opponent)
    method = check_choice("method", method, BR_METHODS)
    truncation = resolve_truncation(sigma, truncation)
    tools = player_problem(game, sigma, truncation, player, ipopt_options_key(ipopt_options))
    if method == "ipopt":
        return _ipopt_best_response(tools, y, check_int("scan", scan, 3), t0)
    x0 = check_probability("x0", x0)
    eta, kappa = check_positive("eta", eta), check_positive("kappa", kappa)
    return _pgd_best_response(tools, y, x0, eta, kappa, check_int("max_iter", max_iter), t0)

