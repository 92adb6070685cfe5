"""How much the equilibrium costs the players: the Pareto frontier, dominance, bargaining.

Player 1 minimises ``J1``, player 2 maximises ``J2``; both share the
estimation part ``E = J̃* + tr(Λ̃ Σ∞)``, so

    J1 − J2 = c ((λ11 + λ21)(1 − p) + (λ12 + λ22)(1 − q)) =: B(p, q)

is the communication bill alone, linear in the transmission rates.  A point
*dominates* the equilibrium ``(J1*, J2*)`` when ``J1 ≤ J1*`` and ``J2 ≥ J2*``:
each player's gain ``g1 = J1* − J1``, ``g2 = J2 − J2*`` is non-negative, and
their sum is the communication bill saved, ``g1 + g2 = B* − B``.

What is computed (every optimisation by IPOPT over ``(p, q)`` with
``diag Σ∞ ≥ 0`` as the constraint that keeps it inside the admissible set, as
in :mod:`nash.equilibrium.mcp`, the problems of :mod:`.efficiency_problems`;
every answer started from the best point of a grid, checked to lie in ``D``
and checked against that grid):

* the **Pareto frontier** of ``(J1, −J2)`` by the ε-constraint scalarisation
  ``min J1 s.t. J2 ≥ t``, traced by continuation in the level ``t`` (each
  solve starts from the previous one and from the grid's best feasible
  point).  Its multiplier is the weight ``α`` of the weighted sum
  ``min J1 − α J2`` that has the same point, i.e. the slope ``dJ1/dJ2`` of the
  frontier.  The weighted sum itself is not used: ``E`` may diverge to ``+∞``
  at one edge of ``D`` and to ``−∞`` at another, which makes ``J1 − α J2``
  unbounded below for every ``α ≠ 1``, and it misses non-convex parts of the
  frontier; ``J1`` subject to ``J2 ≥ t`` is bounded below by ``t + min B``.
  Each frontier point is checked: no grid point dominates it.
* the **egalitarian point** of the dominating set, ``max min(g1, g2)``: the
  largest gain both players get at once (``dominating`` in the results);
* the **utilitarian point**, ``max g1 + g2 = min B`` over the dominating set:
  the smallest communication bill that leaves neither player worse off;
* the **Nash bargaining point** with the equilibrium as disagreement point,
  ``max log g1 + log g2`` over the dominating set;
* the **overpayment ratio** ``B* / min B`` (a price of anarchy): how many
  times the communication bill the players pay at the equilibrium exceeds the
  smallest bill that gives each of them at least its equilibrium payoff.  A
  ratio of the costs themselves would mean nothing here — ``J1`` and ``J2``
  are one player's loss and the other's payoff, their estimation parts cancel
  in any sum, and the bill is the only part both pay — so the ratio is of the
  bills; it is 1 exactly when no dominating point saves communication
  (``inf`` if a dominating point needs no communication at all).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from model import Game, cost_model, with_parameters
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_int, check_positive

from ..certificate import certify
from ..equilibrium import Equilibrium, solve
from ..kkt import kkt_system
from ..names import DEFAULT_CHECK_GRID, DEFAULT_FRONTIER_POINTS, DEFAULT_SWEEP_FACTORS
from .efficiency_problems import EfficiencyNLP, efficiency_nlp
from .grid import CostGrid, check_grid, cost_grid
from .results import (
    AnalysisError,
    EfficiencyResult,
    EfficiencySweep,
    FrontierPoint,
    NoEquilibriumError,
    TradePoint,
)

__all__ = [
    "DEFAULT_FRONTIER_POINTS",
    "DEFAULT_SWEEP_FACTORS",
    "EfficiencyNLP",
    "certified_equilibrium",
    "efficiency",
    "efficiency_nlp",
    "efficiency_sweep",
]

#: A grid point dominates a frontier point only if it is better by more than this, relative to the costs.
DOMINANCE_RTOL = 1e-7


def certified_equilibrium(game: Game, equilibrium: Any, sigma: str, truncation: int | None) -> Equilibrium:
    """``equilibrium`` re-certified on ``game``, or the best certified one :func:`nash.solve` finds.

    Parameters
    ----------
    game : Game
        The game.
    equilibrium : Equilibrium or (float, float) or None
        The point to re-certify; ``None`` solves the game.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.

    Returns
    -------
    Equilibrium
        With its certificate on ``game``.

    Raises
    ------
    AnalysisError
        The point given is not a certified equilibrium of ``game``.
    NoEquilibriumError
        None given, and :func:`nash.solve` finds no certified equilibrium.
    """
    if equilibrium is None:
        res = solve(game, sigma=sigma, truncation=truncation)
        eqs = [e for e in res.equilibria if e.certified]
        if not eqs:
            raise NoEquilibriumError(
                "the game has no certified equilibrium to analyse (ccgame analyse no-equilibrium "
                f"explains why): {res.message}"
            )
        return eqs[res.best if res.best is not None and res.best < len(eqs) else 0]
    if isinstance(equilibrium, Equilibrium):
        p, q = equilibrium.p, equilibrium.q
    else:
        try:
            p, q = (float(v) for v in equilibrium)
        except (TypeError, ValueError):
            raise AnalysisError(
                f"equilibrium must be an Equilibrium or a pair (p, q), got {equilibrium!r}"
            ) from None
    cert = certify(game, p, q, sigma, truncation)
    if not cert.certified:
        raise AnalysisError(
            f"equilibrium (p, q) = ({p:.10g}, {q:.10g}) is not a certified equilibrium of this "
            f"game: {cert.reason}"
        )
    return Equilibrium(p=cert.p, q=cert.q, J1=cert.J1, J2=cert.J2, certificate=cert, found_by=0)


class _Context:
    """One game's efficiency problems: the NLPs, the grid, the disagreement point, the counts."""

    def __init__(
        self, game: Game, eq: Equilibrium, grid: CostGrid, sigma: str, truncation: int | None
    ) -> None:
        self.cm = cost_model(game, sigma, truncation)
        self.system = kkt_system(self.cm)
        self.nlp = efficiency_nlp(self.cm.graphs)
        self.grid = grid
        self.zoom: CostGrid | None = None
        self.eq = eq
        self.scale = max(1.0, abs(eq.J1), abs(eq.J2))
        self.nit = 0
        self.solves = 0

    def params(self, t: float = 0.0) -> list[float]:
        return [*self.cm.theta, t, self.eq.J1, self.eq.J2, self.scale]

    def costs(self, p: float, q: float) -> tuple[float, float, float] | None:
        """``(J1, J2, ρ)`` at an admissible point, else ``None``."""
        rho = self.system.rho(p, q)
        if not rho < 1.0:
            return None
        pt = self.system.at(p, q)
        if not (math.isfinite(pt.J1) and math.isfinite(pt.J2)):
            return None
        return pt.J1, pt.J2, rho

    def run(self, name: str, x0: Sequence[float], t: float = 0.0) -> tuple[np.ndarray, float, bool, float]:
        """One IPOPT solve: ``(x, objective, success, multiplier of the first constraint)``."""
        solver = self.nlp.solver(name)
        lbx, ubx, lbg, ubg = self.nlp.bounds(name)
        sol = solver(x0=list(x0), p=self.params(t), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        st = solver.stats()
        self.nit += int(st.get("iter_count", 0))
        self.solves += 1
        x = np.array(sol["x"]).ravel()
        return x, float(sol["f"]), bool(st["success"]), float(np.array(sol["lam_g"]).ravel()[0])


def _grid_best(values: np.ndarray, feasible: np.ndarray, grid: CostGrid) -> tuple[float, float] | None:
    v = np.where(feasible & np.isfinite(values), values, np.inf)
    if not np.isfinite(v).any():
        return None
    i, j = np.unravel_index(int(np.argmin(v)), v.shape)
    return float(grid.p[i]), float(grid.q[j])


def _trade(
    ctx: _Context, name: str, label: str, found: Sequence[TradePoint | None] = ()
) -> TradePoint | None:
    """The point of the dominating set best in the sense ``name``, started from the grid's best.

    Also started from the points of the other senses ``found`` already: on a coarse grid, or where the
    dominating set is a sliver, no grid point may lie strictly inside it.
    """
    g = ctx.grid
    eq = ctx.eq
    with np.errstate(invalid="ignore"):
        g1, g2 = eq.J1 - g.J1, g.J2 - eq.J2
        dom = g.admissible & (g1 >= 0) & (g2 >= 0)
        score = {
            "utilitarian": -(g1 + g2),
            "egalitarian": -np.minimum(g1, g2),
            "bargaining": -(np.log(np.maximum(g1, 1e-300)) + np.log(np.maximum(g2, 1e-300))),
        }[name]
    starts = []
    best_grid = _grid_best(score, dom & ((g1 > 0) & (g2 > 0) if name == "bargaining" else dom), g)
    if best_grid is not None:
        starts.append(best_grid)
    starts += [(t.p, t.q) for t in found if t is not None]
    starts.append((eq.p, eq.q))
    best: TradePoint | None = None
    for p0, q0 in starts:
        c0 = ctx.costs(p0, q0)
        if c0 is None:
            continue
        if name == "bargaining" and not (eq.J1 - c0[0] > 0 and c0[1] - eq.J2 > 0):
            continue
        x0 = [p0, q0] + ([min(eq.J1 - c0[0], c0[1] - eq.J2) / ctx.scale] if name == "egalitarian" else [])
        x, _, ok, _ = ctx.run(name, x0)
        for cand in ((float(x[0]), float(x[1])), (p0, q0)):
            c = ctx.costs(*cand)
            if c is None:
                continue
            gain1, gain2 = eq.J1 - c[0], c[1] - eq.J2
            tol = 1e-10 * ctx.scale
            if gain1 < -tol or gain2 < -tol:
                continue
            value = {
                "utilitarian": gain1 + gain2,
                "egalitarian": min(gain1, gain2),
                "bargaining": (math.log(gain1) + math.log(gain2)) if gain1 > 0 and gain2 > 0 else -math.inf,
            }[name]
            if best is None or value > best.value:
                # A gain of 1e-7 on costs of 1e2 is the solver's tolerance on an active bound: zero.
                zero = 1e-6 * ctx.scale
                best = TradePoint(
                    sense=label,
                    p=cand[0],
                    q=cand[1],
                    J1=c[0],
                    J2=c[1],
                    gain1=gain1 if gain1 > zero else 0.0,
                    gain2=gain2 if gain2 > zero else 0.0,
                    value=value,
                    rho=c[2],
                    polished=cand != (p0, q0) and ok,
                )
    return best


def _dominated_on_grid(ctx: _Context, J1: float, J2: float) -> int:
    """Points of the check grids (the uniform one and the zoom) that dominate ``(J1, J2)``."""
    tol = DOMINANCE_RTOL * max(1.0, abs(J1), abs(J2))
    n = 0
    for g in (ctx.grid, ctx.zoom):
        if g is None:
            continue
        with np.errstate(invalid="ignore"):
            better = (
                g.admissible
                & (g.J1 <= J1 + tol)
                & (g.J2 >= J2 - tol)
                & ((g.J1 < J1 - tol) | (g.J2 > J2 + tol))
            )
        n += int(better.sum())
    return n


def _zoom_box(points: Sequence[tuple[float, float]], margin: float) -> tuple[float, float, float, float]:
    """``(p0, p1, q0, q1)``: the bounding box of ``points`` widened by ``margin`` on each side, inside ``[0, 1]²``."""
    ps, qs = [a for a, _ in points], [b for _, b in points]
    return (
        max(0.0, min(ps) - margin),
        min(1.0, max(ps) + margin),
        max(0.0, min(qs) - margin),
        min(1.0, max(qs) + margin),
    )


def _frontier(ctx: _Context, levels: np.ndarray) -> list[FrontierPoint]:
    """``min J1 s.t. J2 ≥ t`` for each level, by continuation (and from each check grid's best feasible point)."""
    g = ctx.grid
    out: list[FrontierPoint] = []
    prev: tuple[float, float] | None = None
    for t in levels:
        starts = [prev]
        for grid in (g, ctx.zoom):
            if grid is not None:
                with np.errstate(invalid="ignore"):
                    starts.append(_grid_best(grid.J1, grid.admissible & (grid.J2 >= t), grid))
        starts = [s for s in starts if s is not None]
        best = None
        for x0 in starts:
            x, _, ok, lam = ctx.run("frontier", x0, float(t))
            for cand, polished in (((float(x[0]), float(x[1])), ok), (x0, False)):
                c = ctx.costs(*cand)
                if c is None or c[1] < t - 1e-9 * ctx.scale:
                    continue
                if best is None or c[0] < best[2] - 1e-12 * ctx.scale:
                    # IPOPT's multiplier of J2/s >= t/s is minus the weight alpha (its sign convention).
                    best = (cand[0], cand[1], c[0], c[1], c[2], -lam if polished else math.nan, polished)
        if best is None:
            continue
        prev = (best[0], best[1])
        n_dom = _dominated_on_grid(ctx, best[2], best[3])
        out.append(
            FrontierPoint(
                level=float(t),
                p=best[0],
                q=best[1],
                J1=best[2],
                J2=best[3],
                rho=best[4],
                weight=best[5],
                polished=best[6],
                dominated_by_grid=n_dom,
            )
        )
    # Two levels can give the same point (a kink); keep it once.
    unique: list[FrontierPoint] = []
    for f in out:
        if not unique or max(abs(f.p - unique[-1].p), abs(f.q - unique[-1].q)) > 1e-9:
            unique.append(f)
    return unique


def efficiency(
    game: Game,
    equilibrium: Any = None,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    grid: int = DEFAULT_CHECK_GRID,
    frontier_points: int = DEFAULT_FRONTIER_POINTS,
) -> EfficiencyResult:
    """The equilibrium's efficiency: the Pareto frontier, dominance, gains, bargaining, overpayment.

    Parameters
    ----------
    game : Game
        The game.
    equilibrium : Equilibrium or (float, float), optional
        The disagreement point; it is re-certified on ``game``.  Default: the
        best certified equilibrium :func:`nash.solve` finds.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.
    grid : int
        Points per axis of the grid every answer starts from and is checked on
        (at most :data:`~nash.analysis.grid.MAX_GRID`).
    frontier_points : int
        Levels of the traced frontier (0: no frontier).

    Returns
    -------
    EfficiencyResult
        The dominating points, the overpayment, the frontier and the checks.

    Raises
    ------
    AnalysisError
        The point given is not a certified equilibrium.
    NoEquilibriumError
        None given and the game has no certified equilibrium.
    OptionError
        A grid too fine (or too coarse), a bad backend or count.

    Notes
    -----
    See the module docstring for the definitions.  A frontier point is solved
    by IPOPT; its ``dominated_by_grid`` counts the grid points that dominate it
    by more than :data:`DOMINANCE_RTOL` (zero when the point is on the frontier
    as far as the grid can tell).

    Examples
    --------
    >>> from model import load_game
    >>> r = efficiency(load_game("examples/scalar.toml"))      # doctest: +SKIP
    >>> r.dominated, round(r.dominating.gain1, 4), round(r.dominating.gain2, 4)    # doctest: +SKIP
    (True, 19.0241, 19.0241)
    """
    t0 = time.perf_counter()
    k = check_grid("grid", grid)
    n_front = check_int("frontier_points", frontier_points, 0)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    eq = certified_equilibrium(game, equilibrium, sigma, truncation)
    t_eq = time.perf_counter() - t0
    cg = cost_grid(game, k, sigma, truncation)
    ctx = _Context(game, eq, cg, sigma, truncation)
    with np.errstate(invalid="ignore"):
        dom_grid = cg.admissible & (cg.J1 <= eq.J1) & (cg.J2 >= eq.J2)
    egal = _trade(ctx, "egalitarian", "largest gain both players get, max min(g1, g2)")
    util = _trade(
        ctx, "utilitarian", "largest total gain g1 + g2 (smallest communication bill J1 - J2)", [egal]
    )
    barg = _trade(
        ctx, "bargaining", "Nash bargaining, max g1 g2, the equilibrium as disagreement point", [egal, util]
    )
    tol = 1e-9 * ctx.scale
    dominated = (
        egal is not None
        and (egal.gain1 > tol or egal.gain2 > tol)
        or (util is not None and util.gain1 + util.gain2 > tol)
    )
    # The uniform grid can miss a dominating set narrower than its spacing (at a tiny h the set can lie
    # between the grid's last two columns, next to p = 1).  A second grid of as many points covers the
    # equilibrium, the points found and two spacings of the uniform grid around them.
    found = [(eq.p, eq.q)] + ([(t.p, t.q) for t in (egal, util, barg) if t is not None] if dominated else [])
    zoom = _zoom_box(found, 2.0 / (k - 1))
    zg = cost_grid(
        game,
        sigma=sigma,
        truncation=truncation,
        p=np.linspace(zoom[0], zoom[1], k),
        q=np.linspace(zoom[2], zoom[3], k),
    )
    ctx.zoom = zg
    with np.errstate(invalid="ignore"):
        dom_zoom = zg.admissible & (zg.J1 <= eq.J1) & (zg.J2 >= eq.J2)
    bill_eq = eq.J1 - eq.J2
    bill_min = util.J1 - util.J2 if util is not None else bill_eq
    ratio = bill_eq / bill_min if bill_min > 0 else math.inf
    frontier: list[FrontierPoint] = []
    if n_front:
        # Levels of J2 over the dominating range and as far again on each side, for context.
        hi = max(eq.J2, egal.J2 if egal else eq.J2, util.J2 if util else eq.J2, barg.J2 if barg else eq.J2)
        best2 = _trade_max_J2(ctx)
        if best2 is not None:
            hi = max(hi, best2)
        width = hi - eq.J2 if hi - eq.J2 > 1e-9 * ctx.scale else 0.1 * ctx.scale
        levels = np.linspace(eq.J2 - 0.5 * width, eq.J2 + 1.5 * width, n_front)
        frontier = _frontier(ctx, levels)
    return EfficiencyResult(
        p=eq.p,
        q=eq.q,
        J1=eq.J1,
        J2=eq.J2,
        dominated=bool(dominated),
        dominating=egal if dominated else None,
        utilitarian=util if dominated else None,
        bargaining=barg if dominated else None,
        bill=bill_eq,
        min_bill=bill_min,
        overpayment=ratio,
        frontier=tuple(frontier),
        grid=k,
        grid_dominating=int(dom_grid.sum()),
        zoom=zoom,
        zoom_dominating=int(dom_zoom.sum()),
        ipopt_solves=ctx.solves,
        ipopt_iterations=ctx.nit,
        equilibrium_time_s=t_eq,
        wall_time_s=time.perf_counter() - t0,
        grid_costs=cg,
        zoom_costs=zg,
    )


def _trade_max_J2(ctx: _Context) -> float | None:
    """The largest ``J2`` on the grid with ``J1 ≤ J1*``: where the dominating set ends for player 1."""
    g = ctx.grid
    with np.errstate(invalid="ignore"):
        ok = g.admissible & (g.J1 <= ctx.eq.J1)
    return float(np.max(g.J2[ok])) if ok.any() else None


def efficiency_sweep(
    game: Game,
    factors: Sequence[float] = DEFAULT_SWEEP_FACTORS,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    grid: int = DEFAULT_CHECK_GRID,
) -> EfficiencySweep:
    """:func:`efficiency` (without the frontier) of ``game`` with all four prices multiplied by each factor.

    A game without a certified equilibrium at some factor gives a row that says so.

    Parameters
    ----------
    game : Game
        The game at factor 1.
    factors : sequence of float
        Positive factors on ``λ11, λ12, λ21, λ22`` together.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.
    grid : int
        Points per axis of each analysis' check grid.

    Returns
    -------
    EfficiencySweep
        One :class:`EfficiencyResult` (or the reason there is none) per factor.

    Raises
    ------
    OptionError
        A factor that is not a positive number; a bad grid.
    AnalysisError
        No factor given.
    """
    fs = [check_positive("factor", f) for f in factors]
    if not fs:
        raise AnalysisError("factors must name at least one factor on the prices")
    rows = []
    for f in fs:
        scaled = with_parameters(
            game, {n: f * getattr(game, n) for n in ("lambda11", "lambda12", "lambda21", "lambda22")}
        )
        try:
            rows.append((f, efficiency(scaled, None, sigma, truncation, grid=grid, frontier_points=0)))
        except AnalysisError as exc:
            rows.append((f, str(exc)))
    return EfficiencySweep(factors=tuple(fs), results=tuple(r for _, r in rows))
