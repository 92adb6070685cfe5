"""Best responses: one player's optimal scheduling probability against a fixed opponent.

Player 1 minimises ``J1(p, q)`` over ``p``; player 2 maximises ``J2(p, q)`` over
``q``.  Internally both are written as minimising ``f(x; y)`` over the player's
own probability ``x`` with the opponent's ``y`` fixed: ``f = J1(x, y)`` for
player 1 and ``f = −J2(y, x)`` for player 2.

The global best response (methods ``"ipopt"`` and ``"newton"``) has three steps:

1. the admissible interval(s) of ``x`` against ``y``, exactly
   (:func:`model.admissible_intervals`; outside ``D`` the cost graph has no
   meaning);
2. a scan of ``f`` on each — uniform points plus a geometric approach to every
   edge of ``D``, where Σ∞ grows like ``1/(1 − ρ)`` and the objective can turn
   sharply — in one vectorised call;
3. a polish of the best scanned local minima, by IPOPT as a box-constrained
   NLP in one variable (``"ipopt"``: one parametric ``nlpsol`` per player and
   backend, the opponent's probability and a cost scale as parameters; where
   IPOPT stalls, on valleys 1e-3 wide next to the edge of D, the Newton
   refinement below takes over and the status says so) or by a safeguarded
   Newton iteration on ``f'`` inside the scan's bracket (``"newton"``, about
   ten times cheaper; the certificates use it).

What makes the answer global is the scan, not the polish: the polish only
refines a bracket the scan found, and an answer that any scanned point beats
is rejected (``status = "beaten_by_scan"``).  Both polishes are local
refinements of the same bracket, so they certify the same thing.

A best response need not exist: when the player's objective keeps improving as
``ρ → 1`` at an edge of ``D`` there is no minimiser (``status =
"no_minimiser"``, with the edge); when no ``x`` is admissible at all there is
nothing to choose (``status = "no_admissible_point"``).  Both are reported as
``success = False``, never as a point.

``"pgd"`` is the paper's Algorithm 1, projected gradient steps
``x ← Π(x − η f'(x))`` until ``|x_new − x| ≤ κ`` (defaults ``η = κ = 1e-4``):
the baseline, with the derivative of the cost itself,
``∂J1/∂p = tr(Λ̃Σ_p) − cλ11`` (the paper writes ``+λ11``, which contradicts
its own cost; see :mod:`model.costs`).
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
from model.numeric import NumericFunction, flat_function, sx_function

from .kkt import IPOPT_DEFAULTS

__all__ = [
    "BR_METHODS",
    "DEFAULT_SCAN",
    "BestResponseResult",
    "PlayerProblem",
    "best_response",
    "check_player",
    "global_best_response",
    "ipopt_options_key",
    "player_problem",
    "projected_gradient",
]

BR_METHODS = ("ipopt", "newton", "pgd")

#: Points of the coarse scan on each admissible interval.
DEFAULT_SCAN = 41
#: Scanned local minima polished, best first.
POLISHED_CANDIDATES = 3
#: An answer is beaten by the scan when a scanned value is lower by more than this, relative.
SCAN_RTOL = 1e-9
#: IPOPT options of the one-dimensional best response on top of :data:`IPOPT_DEFAULTS`:
#: it starts at a scanned point close to the minimiser, so a small barrier parameter
#: and a small push off the bounds save iterations (each IPOPT iteration costs about
#: as much as five cost evaluations here).
BR_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.mu_init": 1e-6,
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "calc_lam_p": False,
}
#: Iteration cap of the Newton polish (it halves the bracket at worst, so 60 steps reach rounding).
NEWTON_MAX_ITER = 60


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
        elif self.status in ("no_minimiser", "no_admissible_point"):
            msg = self.message.removeprefix("no best response: ")
            lines.append(f"NO BEST RESPONSE: {msg}")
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

    Attributes
    ----------
    f, df : casadi.Function
        ``(x, y) -> f`` and ``(x, y) -> f'``.
    fgh : casadi.Function
        ``(x, y) -> (f, f', f'')`` in one call (the Newton polish).
    solver : casadi.Function
        IPOPT on ``min f(x; y)/s`` over ``lo ≤ x ≤ hi`` with parameters ``(y, s)``.
    """

    def __init__(
        self, game: Game, sigma: str, truncation: int | None, player: int, options: tuple = ()
    ) -> None:
        self.cm = cost_model(game, sigma, truncation)
        self.player = player
        x = ca.SX.sym("x")
        y = ca.SX.sym("y")
        if player == 1:
            f = self.cm.J1.call({"p": x, "q": y})["J1"]
        else:
            f = -self.cm.J2.call({"p": y, "q": x})["J2"]
        df = ca.gradient(f, x)
        d2f = ca.gradient(df, x)
        self.f = sx_function(f"f{player}", [x, y], [f], ["x", "y"], ["f"])
        self.df = sx_function(f"df{player}", [x, y], [df], ["x", "y"], ["df"])
        self.fgh = sx_function(f"fgh{player}", [x, y], [f, df, d2f], ["x", "y"], ["f", "df", "d2f"])
        # Numeric twins for the hot paths (see model.numeric).
        self._f = NumericFunction(self.f)
        self._fgh = NumericFunction(flat_function(f"fgh{player}_flat", [x, y], [f, df, d2f], ["x", "y"]))
        self._maps: dict[int, NumericFunction] = {}
        # The objective is divided by a parameter s ~ |f| so that IPOPT's tolerance
        # is relative: costs scaled by 1e4 are the same game and must solve the same.
        s = ca.SX.sym("s")
        try:
            self.solver = ca.nlpsol(f"br{player}", "ipopt", {"x": x, "p": ca.vertcat(y, s), "f": f / s},
                                    {**IPOPT_DEFAULTS, **BR_IPOPT_OPTIONS, **dict(options)})
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "rejected"
            raise OptionError(f"ipopt_options were rejected by CasADi/IPOPT: {first}") from None

    def scan(self, xs: np.ndarray, y: float) -> np.ndarray:
        """``f`` at every point of ``xs`` in one vectorised evaluation."""
        n = len(xs)
        fm = self._maps.get(n)
        if fm is None:
            fm = self._maps[n] = NumericFunction(self.f.map(n))
        return fm(xs, y)

    def value(self, x: float, y: float) -> float:
        """``f(x; y)`` as a float."""
        return float(self._f(x, y)[0])

    def derivatives(self, x: float, y: float) -> np.ndarray:
        """``[f, f', f'']`` at ``x``."""
        return self._fgh(x, y)

    def own_cost(self, f_value: float) -> float:
        """The player's own cost (``J1`` or ``J2``) from the objective value."""
        return f_value if self.player == 1 else -f_value

    def rho(self, x: float, y: float) -> float:
        em = self.cm.error_model
        return spectral_radius(em, x, y) if self.player == 1 else spectral_radius(em, y, x)

    def intervals(self, y: float) -> list[tuple[float, float]]:
        """The admissible intervals of the player's own probability against ``y``."""
        return admissible_intervals(self.cm.error_model, self.player, y)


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


@dataclass
class _Segment:
    """One admissible interval and the scan on it."""

    lo: float
    hi: float
    lo_edge: bool             # the end is an edge of D (not of the box)
    hi_edge: bool
    xs: np.ndarray
    fs: np.ndarray


@dataclass
class _Tally:
    nit: int = 0
    nfev: int = 0
    ngev: int = 0


#: Relative offsets ``10^-2 .. 10^-8`` of the geometric approach to an edge of D.
_EDGE_OFFSETS = 10.0 ** -np.arange(2, 9)


def _scan_points(lo: float, hi: float, n: int, d_edge_lo: bool, d_edge_hi: bool) -> np.ndarray:
    width = hi - lo
    # Near an edge of D the objective can turn sharply (Σ∞ grows like 1/(1 − ρ));
    # a geometric approach to the edge sees what a uniform grid would miss.
    parts = [np.linspace(lo, hi, n)]
    if d_edge_hi:
        parts.append(hi - width * _EDGE_OFFSETS)
    if d_edge_lo:
        parts.append(lo + width * _EDGE_OFFSETS)
    return np.unique(np.clip(np.concatenate(parts), lo, hi))


def _scan(problem: PlayerProblem, y: float, intervals: list[tuple[float, float]], n: int,
          tally: _Tally) -> list[_Segment]:
    """Scan every admissible interval, all points in one call."""
    pts = [(lo, hi, lo > 0.0, hi < 1.0) for lo, hi in intervals]
    xs = [_scan_points(lo, hi, n, le, he) for lo, hi, le, he in pts]
    fs = problem.scan(np.concatenate(xs), y)
    tally.nfev += len(fs)
    out, k = [], 0
    for (lo, hi, le, he), x in zip(pts, xs):
        f = fs[k: k + len(x)]
        k += len(x)
        ok = np.isfinite(f)
        if ok.any():
            out.append(_Segment(lo, hi, le, he, x[ok], f[ok]))
    return out


def _improves_towards_edge(seg: _Segment, x_best: float) -> str | None:
    """``"upper"``/``"lower"`` when the scan's best point is an edge of D approached by steady descent."""
    side = "upper" if (seg.hi_edge and x_best == seg.hi) else "lower" if (seg.lo_edge and x_best == seg.lo) else None
    if side is None:
        return None
    # Trust it only if the objective improves steadily along the geometric approach
    # (not a single value spoilt by rounding near ρ = 1).
    order = np.argsort(np.abs(seg.xs - x_best))[:5]
    approach = seg.fs[order][::-1]            # farthest first, the edge last
    return side if bool(np.all(np.diff(approach) < 0)) else None


def _candidates(segments: list[_Segment]) -> list[tuple[float, int, _Segment]]:
    """Scanned local minima ``(f, index, segment)``, best first."""
    out = []
    for seg in segments:
        fs = seg.fs
        for i in range(len(fs)):
            if (i == 0 or fs[i] <= fs[i - 1]) and (i == len(fs) - 1 or fs[i] <= fs[i + 1]):
                out.append((float(fs[i]), i, seg))
    out.sort(key=lambda c: c[0])
    return out[:POLISHED_CANDIDATES]


def _polish_ipopt(problem: PlayerProblem, y: float, seg: _Segment, i: int, scale: float, tally: _Tally
                  ) -> tuple[float, float, float, str] | str:
    """IPOPT from the scanned point: ``(x, f, multiplier, status)``, or IPOPT's status if it failed."""
    sol = problem.solver(x0=seg.xs[i], p=[y, scale], lbx=seg.lo, ubx=seg.hi)
    st = problem.solver.stats()
    tally.nit += int(st.get("iter_count", 0))
    tally.nfev += int(st.get("n_call_nlp_f", 0))
    tally.ngev += int(st.get("n_call_nlp_grad_f", 0))
    x, f, lam = float(sol["x"]), float(sol["f"]) * scale, float(sol["lam_x"]) * scale
    status = st["return_status"]
    if st["success"]:
        return x, f, lam, status
    # IPOPT sometimes stalls at rounding level (e.g. Search_Direction_Becomes_Too_Small);
    # accept the point only if it is stationary to rounding and inside the interval.
    g = float(problem.df(x, y))
    tally.ngev += 1
    if seg.lo < x < seg.hi and math.isfinite(f) and abs(g) <= 1e-9 * scale:
        return x, f, 0.0, f"{status} (accepted: |f'| = {abs(g):.1e} at rounding level)"
    return status


def _polish_newton(problem: PlayerProblem, y: float, seg: _Segment, i: int, scale: float, tally: _Tally
                   ) -> tuple[float, float, float, str] | str:
    """Safeguarded Newton on ``f'`` inside the scan's bracket around point ``i``.

    The scanned point ``x_i`` is no higher than its neighbours, so the bracket
    ``[x_{i−1}, x_{i+1}]`` holds a local minimiser.  At an end of the interval
    where ``f'`` points outwards the minimiser is that end.  Otherwise each
    step shrinks the bracket to the side ``f'`` points to, takes the Newton
    step ``−f'/f''`` when it lands inside the bracket and bisects when it does
    not, so it converges in every case (quadratically once close).
    """
    xs = seg.xs
    a, b = float(xs[max(i - 1, 0)]), float(xs[min(i + 1, len(xs) - 1)])
    x = float(xs[i])
    tol_g = 1e-14 * scale
    eps = np.finfo(float).eps
    for k in range(NEWTON_MAX_ITER):
        f, g, h = problem.derivatives(x, y)
        tally.nit, tally.nfev, tally.ngev = tally.nit + 1, tally.nfev + 1, tally.ngev + 1
        if not (math.isfinite(f) and math.isfinite(g)):
            return "non_finite"
        if k == 0 and ((i == 0 and g >= 0.0) or (i == len(xs) - 1 and g <= 0.0)):
            return x, float(f), -float(g), "bound"
        if abs(g) <= tol_g or b - a <= 4 * eps * max(1.0, abs(x)):
            return x, float(f), 0.0, "converged"
        if g < 0.0:
            a = x
        else:
            b = x
        step = -g / h if h > 0.0 and math.isfinite(h) else math.nan
        x_new = x + step if a < x + step < b else 0.5 * (a + b)
        if abs(x_new - x) <= 2 * eps * max(1.0, abs(x)):
            return x, float(f), 0.0, "converged"
        x = x_new
    return "max_iter"


def global_best_response(problem: PlayerProblem, y: float, polish: str = "newton", scan: int = DEFAULT_SCAN,
                         t0: float | None = None) -> BestResponseResult:
    """:func:`best_response` by scan and polish, for callers that validated the arguments.

    Steps 1–3 of the module docstring, then the verdict on the polished point.
    """
    t0 = time.perf_counter() if t0 is None else t0
    tally = _Tally()
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    intervals = problem.intervals(y)
    segments = _scan(problem, y, intervals, scan, tally) if intervals else []
    if not segments:
        why = ("rho >= 1 for every" if not intervals else "the cost is not finite at any scanned")
        return _result(
            problem, y, polish, t0, tally, x=math.nan, f=math.nan, success=False, status="no_admissible_point",
            message=(f"no admissible {name} against {other} = {y:g}: {why} {name} in [0, 1], so the error "
                     f"covariance has no steady state whatever player {problem.player} does"),
            multiplier=0.0, active_bound=None, interval=None, edge=None,
        )
    f_min, x_min, seg_min = min(((float(s.fs.min()), float(s.xs[np.argmin(s.fs)]), s) for s in segments),
                                key=lambda t: t[0])
    side = _improves_towards_edge(seg_min, x_min)
    if side is not None:
        return _no_minimiser(problem, y, polish, t0, tally, x_min, f_min, seg_min, side)
    scale = max(1.0, abs(f_min))
    refine = _polish_ipopt if polish == "ipopt" else _polish_newton
    best, statuses = None, []
    for _, i, seg in _candidates(segments):
        out = refine(problem, y, seg, i, scale, tally)
        if isinstance(out, str) and polish == "ipopt":
            # IPOPT stalls on steep valleys near the edge of D (1e-3 wide, or ending on a bound);
            # the safeguarded Newton refinement of the same bracket does not.
            alt = _polish_newton(problem, y, seg, i, scale, tally)
            out = alt if isinstance(alt, str) else (*alt[:3], f"{out} -> newton {alt[3]}")
        if isinstance(out, str):
            statuses.append(out)
        elif best is None or out[1] < best[1]:
            best = (*out, seg)
    if best is None:
        return _result(
            problem, y, polish, t0, tally, x=x_min, f=f_min, success=False, status=statuses[0],
            message=(f"the {polish} polish failed from every scanned minimum ({', '.join(statuses)}); the best "
                     "scanned point is not a verified best response"),
            multiplier=0.0, active_bound=None, interval=(seg_min.lo, seg_min.hi), edge=None,
        )
    return _verdict(problem, y, polish, t0, tally, best, f_min, x_min)


def _no_minimiser(problem, y, method, t0, tally, x, f, seg, side) -> BestResponseResult:
    name, other = ("p", "q") if problem.player == 1 else ("q", "p")
    return _result(
        problem, y, method, t0, tally, x=x, f=f, success=False, status="no_minimiser",
        message=(f"no best response: player {problem.player}'s objective keeps improving as rho -> 1 at the "
                 f"{side} edge {name} = {x:.10g} of the admissible set (against {other} = {y:g}); "
                 "there is no optimum"),
        multiplier=0.0, active_bound=None, interval=(seg.lo, seg.hi), edge=float(x),
    )


def _verdict(problem, y, method, t0, tally, best, f_min, x_min) -> BestResponseResult:
    """Accept the polished point unless the scan beats it or it sits on an edge of D."""
    x, f, lam, status, seg = best
    if f > f_min + SCAN_RTOL * max(1.0, abs(f)):
        return _result(
            problem, y, method, t0, tally, x=x, f=f, success=False, status="beaten_by_scan",
            message=(f"the polished answer f = {f:.12g} is worse than the scanned point x = {x_min:.10g} "
                     f"(f = {f_min:.12g}); not a global best response"),
            multiplier=lam, active_bound=None, interval=(seg.lo, seg.hi), edge=None,
        )
    tol_x = 1e-9 * max(seg.hi - seg.lo, 1e-12)
    on_hi, on_lo = x >= seg.hi - tol_x, x <= seg.lo + tol_x
    if (on_hi and seg.hi_edge) or (on_lo and seg.lo_edge):
        return _no_minimiser(problem, y, method, t0, tally, seg.hi if on_hi else seg.lo, f, seg,
                             "upper" if on_hi else "lower")
    active = "upper" if (on_hi and seg.hi == 1.0) else "lower" if (on_lo and seg.lo == 0.0) else None
    if active:
        # Interior-point iterates stop a hair inside an active bound; the minimiser is the bound.
        x = seg.hi if active == "upper" else seg.lo
        f0, g0, _ = problem.derivatives(x, y)
        f = float(f0)
        if lam == 0.0:
            lam = -float(g0)
    how = "scan + IPOPT" if method == "ipopt" else "scan + safeguarded Newton"
    return _result(
        problem, y, method, t0, tally, x=x, f=f, success=True, status=status,
        message=f"global best response on the admissible interval ({how})",
        multiplier=lam if active else 0.0, active_bound=active, interval=(seg.lo, seg.hi), edge=None,
    )


def _result(problem: PlayerProblem, y: float, method: str, t0: float, tally: _Tally, **kw) -> BestResponseResult:
    cm = problem.cm
    x = kw.pop("x")
    fval = kw.pop("f")
    rho = problem.rho(x, y) if math.isfinite(x) else math.nan
    return BestResponseResult(
        player=problem.player, against=y, x=float(x), J=float(problem.own_cost(fval)) if rho < 1.0 else math.nan,
        rho=float(rho), method=method, sigma=cm.sigma, truncation=cm.truncation,
        nit=tally.nit, nfev=tally.nfev, ngev=tally.ngev, wall_time_s=time.perf_counter() - t0, **kw,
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
    problem: PlayerProblem, y: float, x0: float, eta: float, kappa: float, max_iter: int, t0: float
) -> BestResponseResult:
    """Algorithm 1 on the player's own objective, with the verdict on its end point."""
    df = problem.df
    x, k, status = projected_gradient(lambda v: float(df(v, y)), x0, eta, kappa, max_iter)
    tally = _Tally(nit=k, nfev=1, ngev=k)
    none = {"multiplier": 0.0, "active_bound": None, "interval": None, "edge": None}
    if status == "non_finite":
        return _result(problem, y, "pgd", t0, tally, x=x, f=math.nan, success=False, status="non_finite",
                       message=f"the gradient is not finite at x = {x:g}", **none)
    if not problem.rho(x, y) < 1.0:
        return _result(problem, y, "pgd", t0, tally, x=x, f=math.nan, success=False, status="left_admissible_set",
                       message=f"the iterate x = {x:g} left the admissible set (rho >= 1); the cost graph means "
                               "nothing there", **none)
    if status == "max_iter":
        return _result(problem, y, "pgd", t0, tally, x=x, f=float(problem.f(x, y)), success=False,
                       status="max_iter", message=f"no convergence in {max_iter} projected-gradient steps", **none)
    active = "upper" if x == 1.0 else "lower" if x == 0.0 else None
    # At an active bound the multiplier is the derivative pushing against it (CasADi's sign).
    mult = -float(df(x, y)) if active else 0.0
    return _result(
        problem, y, "pgd", t0, tally, x=x, f=float(problem.f(x, y)), success=True, status="converged",
        message=f"|x_new - x| <= kappa = {kappa:g} after {k} steps (Algorithm 1; a stationary point "
                "to the accuracy eta*|gradient| <= kappa, not a verified global best response)",
        multiplier=mult, active_bound=active, interval=None, edge=None,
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
    method : {"ipopt", "newton", "pgd"}
        Global scan + IPOPT (default), global scan + safeguarded Newton (the
        certificates' choice), or the paper's Algorithm 1.
    sigma : {"exact", "truncated"}
        Σ∞ backend; ``truncation`` is its ``t_p`` (default 400).
    scan : int
        Points of the coarse scan per admissible interval (``"ipopt"``, ``"newton"``).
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
    problem = player_problem(game, sigma, truncation, player, ipopt_options_key(ipopt_options))
    if method in ("ipopt", "newton"):
        return global_best_response(problem, y, method, check_int("scan", scan, 3), t0)
    x0 = check_probability("x0", x0)
    eta, kappa = check_positive("eta", eta), check_positive("kappa", kappa)
    return _pgd_best_response(problem, y, x0, eta, kappa, check_int("max_iter", max_iter), t0)
