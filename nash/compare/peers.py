"""Outside references for a solver comparison.

``"scipy-br"``
    Best-response iteration (:func:`nash.equilibrium.iterative.iterate_best_responses`)
    in which every best response is scipy's bounded scalar minimiser
    ``minimize_scalar(method="bounded")`` on the player's admissible
    interval(s) for the fixed opponent, until both move less than ``1e-10``.
    It shares only the cost graphs with the package, evaluated as plain
    numbers.
``"nashopt"``
    NashOpt (PyPI ``nashopt``, optional extra ``peers``): its general Nash
    solver ``GNEP.solve`` (Fischer–Burmeister KKT system, scipy ``root``) on
    the same game, with the objectives written in ``jax.numpy`` and the exact
    Σ∞ as a dense solve of the vech system ``(I − diag(vech M) T) vech Σ =
    vech(M ∘ W)`` (:func:`model.stein.stein_reduced`).  When it cannot be imported
    the comparison shows its row as skipped, with the reason.

Each returns an :class:`nash.compare.results.Outcome` (what the untimed run
found) and the times of the timed repeats; the runner measures them.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from model import CostModel, Game, InadmissibleError, admissible_intervals, cost_model, spectral_radius
from model.stein import stein_reduced

from ..equilibrium.iterative import iterate_best_responses
from .results import Outcome, Reference

__all__ = [
    "NASHOPT_RESIDUAL_TOL",
    "NASHOPT_SKIP_NOTE",
    "SCIPY_BR_MAX_ITER",
    "SCIPY_BR_TOL",
    "SCIPY_XATOL",
    "ScipyReply",
    "import_nashopt",
    "jax_objectives",
    "nashopt_outcome",
    "scipy_best_response",
    "scipy_outcome",
]

#: scipy-br stops when both best responses move less than this.
SCIPY_BR_TOL = 1e-10
#: scipy-br's cap on rounds of best responses.
SCIPY_BR_MAX_ITER = 200
#: ``xatol`` of the bounded minimiser, below SCIPY_BR_TOL so that the stopping
#: rule, not the minimiser, limits the iteration.
SCIPY_XATOL = 1e-12
#: NashOpt's answer counts as converged when its KKT residual norm is below this
#: (NashOpt itself warns only above 1e-4).
NASHOPT_RESIDUAL_TOL = 1e-8
#: A NashOpt point within this of the box counts as inside it (then clipped).
NASHOPT_BOX_TOL = 1e-9
#: Iterations of one bounded scalar minimisation at most.
SCIPY_MAXITER = 500
#: A minimiser within this of an end of ``[0, 1]`` is compared with the end itself, which the
#: bounded method never evaluates.
SCIPY_END_TOL = 1e-8
#: A minimiser within this fraction of its interval of an edge of D means no minimiser exists.
SCIPY_EDGE_RTOL = 1e-6
#: The note of NashOpt's row when it cannot be imported.
NASHOPT_SKIP_NOTE = "skipped: nashopt not installed (pip install -e '.[peers]')"


# ----------------------------------------------------------------- scipy-br


@dataclass(frozen=True)
class ScipyReply:
    """One scipy best response, in the shape :func:`iterate_best_responses` reads.

    Attributes
    ----------
    x : float
        The minimiser (NaN when every interval failed).
    success : bool
        Whether it is a best response.
    status, message : str
        ``"converged"``, ``"no_minimiser"`` or ``"failed"``, and why.
    nit, nfev, ngev : int
        scipy's iterations and evaluations (no derivatives: ``ngev = 0``).
    """

    x: float
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    ngev: int = 0


def scipy_best_response(cm: CostModel, player: int, y: float, centre: float) -> ScipyReply:
    """Global minimiser of the player's objective over its admissible interval(s).

    Brent's tolerance has a relative
    part ``sqrt(eps)·|x|`` (about 1e-8 for ``x`` of order one); minimising over the offset
    ``u = x − centre`` from the previous iterate removes it, so successive
    answers settle to the 1e-10 stopping rule.  The bounded method never
    evaluates the ends, so an end of ``[0, 1]`` is taken when it is no worse.

    Parameters
    ----------
    cm : CostModel
        The cost model (its graphs evaluated as plain numbers).
    player : {1, 2}
        The player.
    y : float
        The opponent's probability.
    centre : float
        The player's previous answer, the origin of the offset.

    Returns
    -------
    ScipyReply

    Raises
    ------
    InadmissibleError
        No probability of the player is admissible against ``y``.
    """
    em = cm.error_model
    other = "q" if player == 1 else "p"
    intervals = admissible_intervals(em, player, y)
    if not intervals:
        raise InadmissibleError(f"no admissible probability of player {player} against {other} = {y:g}")
    nit = nfev = 0

    def f(x: float) -> float:
        return float(cm.J1(x, y, cm.theta)) if player == 1 else -float(cm.J2(y, x, cm.theta))

    best: tuple[float, float, tuple[float, float]] | None = None
    for lo, hi in intervals:
        if not hi > lo:
            cand = (lo, f(lo), (lo, hi))
            nfev += 1
        else:
            c = min(hi, max(lo, centre))
            r = minimize_scalar(
                lambda u, c=c: f(c + u),
                bounds=(lo - c, hi - c),
                method="bounded",
                options={"xatol": SCIPY_XATOL, "maxiter": SCIPY_MAXITER},
            )
            nit, nfev = nit + int(r.nit), nfev + int(r.nfev)
            if not r.success:
                continue
            x, fx = c + float(r.x), float(r.fun)
            for end in (lo, hi):
                if end in (0.0, 1.0) and abs(x - end) <= SCIPY_END_TOL:
                    fe = f(end)
                    nfev += 1
                    if fe <= fx:
                        x, fx = end, fe
            cand = (x, fx, (lo, hi))
        if best is None or cand[1] < best[1]:
            best = cand
    if best is None:
        return ScipyReply(
            math.nan, False, "failed", "the bounded minimiser failed on every admissible interval", nit, nfev
        )
    x, _, (lo, hi) = best
    edge_tol = SCIPY_EDGE_RTOL * max(hi - lo, 1e-12)
    for end in (lo, hi):
        if end not in (0.0, 1.0) and abs(x - end) <= edge_tol:
            return ScipyReply(
                x,
                False,
                "no_minimiser",
                f"no best response of player {player} against {other} = {y:.10g}: the objective "
                f"improves up to the edge {end:.10g} of the admissible set",
                nit,
                nfev,
            )
    return ScipyReply(x, True, "converged", "bounded scalar minimiser", nit, nfev)


def scipy_outcome(
    game: Game, sigma: str, truncation: int | None, repeat: int, start: tuple[float, float]
) -> tuple[Outcome, list[float]]:
    """scipy-br from ``start``: one untimed run, then ``repeat`` timed ones.

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    repeat : int
        Timed repeats.
    start : (float, float)
        The start (the reference's first screened start).

    Returns
    -------
    outcome : Outcome
        What the untimed run found.
    times : list of float
        Wall times of the timed repeats.
    """
    t0 = time.perf_counter()
    cm = cost_model(game, sigma, truncation)
    setup = time.perf_counter() - t0

    def run():
        return iterate_best_responses(
            lambda q, p: scipy_best_response(cm, 1, q, p),
            lambda p, q: scipy_best_response(cm, 2, p, q),
            start,
            SCIPY_BR_TOL,
            SCIPY_BR_MAX_ITER,
        )

    warm = run()
    times = [run().wall_time_s for _ in range(repeat)]
    admissible = (
        math.isfinite(warm.p)
        and math.isfinite(warm.q)
        and spectral_radius(cm.error_model, warm.p, warm.q) < 1.0
    )
    notes = (f"{warm.message} (from the reference's first screened start ({start[0]:.4g}, {start[1]:.4g}))",)
    outcome = Outcome(
        points=((warm.p, warm.q),) if admissible else (),
        certificates=(None,) if admissible else (),
        success=warm.success and admissible,
        setup_time_s=setup,
        nit=warm.nit,
        nfev=warm.nfev,
        ngev=0,
        notes=notes,
    )
    return outcome, times


# ----------------------------------------------------------------- NashOpt


def import_nashopt() -> tuple[Any | None, str | None]:
    """NashOpt's module, or ``None`` and the reason it cannot be used.

    Returns
    -------
    module : module or None
        ``nashopt``, if it imports.
    why : str or None
        The skip note when it does not.
    """
    try:
        return importlib.import_module("nashopt"), None
    except ModuleNotFoundError as exc:
        if exc.name == "nashopt":
            return None, NASHOPT_SKIP_NOTE
        return None, (
            f"skipped: nashopt is installed but cannot be imported ({exc}); pip install -e '.[peers]'"
        )
    except ImportError as exc:
        return None, f"skipped: nashopt cannot be imported ({exc}); pip install -e '.[peers]'"


def jax_objectives(game: Game):
    """Both players' objectives to minimise, ``(J1, −J2)`` of ``x = [p, q]``, in jax.numpy.

    Σ∞ is the exact steady state: the vech system
    ``(I − diag(vech M(p, q)) T) vech Σ = vech M ∘ vech W`` solved densely,
    and ``tr(Λ̃ Σ)`` is a weighted sum of the vech entries (off-diagonal ones
    count twice).

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    f1, f2 : callable
        ``x -> J1(x)`` and ``x -> −J2(x)`` on jax arrays ``x = [p, q]``.
    """
    import jax
    import jax.numpy as jnp

    # The costs need float64; NashOpt switches it on at import, this makes it explicit.
    jax.config.update("jax_enable_x64", True)
    em = cost_model(game).error_model
    n, N = em.n, 2 * em.n
    rows, cols = np.tril_indices(N)
    T = jnp.asarray(stein_reduced(em.Phi))
    w = jnp.asarray(em.W[rows, cols])
    L = em.Lambda_tilde
    weights = jnp.asarray(np.where(rows == cols, L[rows, cols], L[rows, cols] + L[cols, rows]))
    in_p = jnp.asarray(((rows < n) & (cols < n)).astype(float))
    in_q = jnp.asarray(((rows >= n) & (cols >= n)).astype(float))
    in_pq = 1.0 - in_p - in_q
    eye = jnp.eye(len(rows))
    base, c = float(em.J_tilde_star), float(game.cost_scale)
    l11, l12, l21, l22 = (float(v) for v in (game.lambda11, game.lambda12, game.lambda21, game.lambda22))

    def common(x):
        m = in_p * x[0] + in_q * x[1] + in_pq * x[0] * x[1]
        v = jnp.linalg.solve(eye - m[:, None] * T, m * w)
        return base + weights @ v

    def f1(x):
        return common(x) + c * (l11 * (1 - x[0]) + l12 * (1 - x[1]))

    def f2(x):
        return -(common(x) - c * (l21 * (1 - x[0]) + l22 * (1 - x[1])))

    return f1, f2


@dataclass(frozen=True)
class _NashOptRun:
    p: float
    q: float
    success: bool
    message: str
    nfev: int
    tried: int
    time_s: float
    jit_s: float


def _nashopt_run(gnep, em, starts) -> _NashOptRun:
    """NashOpt from each start in turn until one converges to an admissible point."""
    solve_s = jit_s = 0.0
    nfev = tried = 0
    p = q = math.nan
    message = "no start given"
    for s in starts:
        tried += 1
        try:
            sol = gnep.solve(x0=np.array(s, dtype=float), verbose=0)
        except (RuntimeError, ValueError, ArithmeticError) as exc:
            message = f"NashOpt raised {type(exc).__name__}: {exc}"
            continue
        st = sol.stats
        jit_s += float(st.jax_jit_time)
        solve_s += float(st.elapsed_time) - float(st.jax_jit_time)
        nfev += int(st.kkt_evals)
        x = np.asarray(sol.x, dtype=float)
        res = float(sol.norm_residual)
        p, q = float(x[0]), float(x[1])
        if not (np.all(np.isfinite(x)) and res <= NASHOPT_RESIDUAL_TOL):
            message = f"KKT residual {res:.2e} > {NASHOPT_RESIDUAL_TOL:g} at ({p:.6g}, {q:.6g})"
            continue
        if np.any(x < -NASHOPT_BOX_TOL) or np.any(x > 1 + NASHOPT_BOX_TOL):
            message = f"converged outside [0, 1]^2 at ({p:.6g}, {q:.6g})"
            continue
        p, q = (float(v) for v in np.clip(x, 0.0, 1.0))
        rho = spectral_radius(em, p, q)
        if not rho < 1.0:
            message = f"converged outside the admissible set (rho = {rho:.6g}) at ({p:.6g}, {q:.6g})"
            continue
        return _NashOptRun(p, q, True, f"KKT residual {res:.1e} ({st.solver})", nfev, tried, solve_s, jit_s)
    return _NashOptRun(p, q, False, message, nfev, tried, solve_s, jit_s)


def nashopt_outcome(game: Game, repeat: int, reference: Reference) -> tuple[Outcome | None, list[float], str]:
    """NashOpt from the reference's starts: (outcome, times, "") or (None, [], why it was skipped).

    Parameters
    ----------
    game : Game
        The game.
    repeat : int
        Timed repeats.
    reference : Reference
        Its start points are NashOpt's.

    Returns
    -------
    outcome : Outcome or None
        What the untimed run found; ``None`` when skipped.
    times : list of float
        Wall times of the timed repeats (JAX compilation excluded).
    why : str
        ``""``, or why the row is skipped.
    """
    module, why = import_nashopt()
    if module is None:
        return None, [], why
    t0 = time.perf_counter()
    try:
        f1, f2 = jax_objectives(game)
        gnep = module.GNEP([1, 1], f=[f1, f2], lb=np.zeros(2), ub=np.ones(2))
    except (ImportError, AttributeError, TypeError, ValueError) as exc:
        # A NashOpt release with another interface (or no JAX) must not sink the whole table.
        return None, [], f"skipped: NashOpt did not accept the game ({type(exc).__name__}: {exc})"
    build = time.perf_counter() - t0
    em = cost_model(game).error_model
    starts = reference.starts or ((0.5, 0.5),)
    warm = _nashopt_run(gnep, em, starts)
    runs = [_nashopt_run(gnep, em, starts) for _ in range(repeat)]
    version = getattr(module, "__version__", None) or _version("nashopt")
    notes = [
        (
            f"NashOpt {version} GNEP.solve from the reference's screened starts, {warm.tried} of "
            f"{len(starts)} tried: {warm.message}"
        ),
        f"JAX tracing and compilation on every call ({warm.jit_s:.2f} s here) counted as setup",
    ]
    outcome = Outcome(
        points=((warm.p, warm.q),) if warm.success else (),
        certificates=(None,) if warm.success else (),
        success=warm.success,
        setup_time_s=build + warm.jit_s,
        nit=None,
        nfev=warm.nfev,
        ngev=None,
        notes=tuple(notes),
    )
    return outcome, [r.time_s for r in runs], ""


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None
