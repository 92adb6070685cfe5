"""``"exhaustive"``: the paper's Algorithm 2, best-response curves on a grid.

Player 1's best response ``p = BR1(q)`` is computed on a grid of ``q`` of
step ``ε``; where it meets player 2's best response, within the tolerance
``σ`` or by a change of sign between grid neighbours, there is a candidate.
Each candidate is then finished to an exact equilibrium by the Newton method
of :mod:`.newton`.  It finds every equilibrium whose basin the grid resolves,
at the price of two global best responses per grid point.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from model import Game, InadmissibleError
from model.pace import Pace

from ..best_response import best_response, player_problem
from ..kkt import KKTSystem
from ..options import integer_option
from .base import EquilibriumMethod, MethodRuns, SolveContext
from .newton import fischer_burmeister, run_newton
from .results import Run

__all__ = ["ExhaustiveMethod", "crossing_candidates", "run_exhaustive"]

#: Grid points per axis of ``"exhaustive"`` (the paper's step ``ε = 1/(grid − 1)``).
EXHAUSTIVE_GRID = 51


def crossing_candidates(
    game: Game, sigma: str, truncation: int | None, grid: int, sigma_tol: float
) -> tuple[Run, list[tuple[float, float]]]:
    """Best-response curves on a grid; candidates where they cross.

    Player 1's curve ``p = BR1(q)`` is computed on a grid of ``q`` (step
    ``ε = 1/(grid − 1)``); player 2's curve is evaluated exactly at each point of
    it, ``d(q) = BR2(BR1(q)) − q``.  The curves cross where ``d`` changes sign
    between grid neighbours or ``|d| ≤ σ`` (Algorithm 2's tolerance) — this
    includes crossings on the edges of the box, which an interpolated second
    curve misses.

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    grid : int
        Grid points of ``q``.
    sigma_tol : float
        Algorithm 2's tolerance ``σ`` on ``|d|``.

    Returns
    -------
    grid_run : Run
        The grid's work (best responses, evaluations, time), its start and
        end NaN; ``success`` when there is a candidate.
    candidates : list of (float, float)
        The crossing points, interpolated between neighbours at a change of sign.

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    t0 = time.perf_counter()
    xs = np.linspace(0.0, 1.0, grid)
    nfev = ngev = n_br = 0
    d: list[tuple[float, float, float] | None] = []  # (q_j, BR1(q_j), BR2(BR1(q_j)) - q_j)
    pace = Pace(f"the exhaustive method's {grid}-point grid", grid, advice="a smaller grid (--option grid=N)")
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
        pace.tick(len(d))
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
    run = Run(
        (math.nan, math.nan),
        math.nan,
        math.nan,
        bool(candidates),
        "grid",
        f"{n_br} best responses: BR1 on a {grid}-point grid of q ({n_curve} with BR2 defined), "
        f"{len(candidates)} crossing candidate(s)",
        n_br,
        nfev,
        ngev,
        time.perf_counter() - t0,
    )
    return run, candidates


def run_exhaustive(game: Game, sigma: str, truncation: int | None, system: KKTSystem, grid: int) -> list[Run]:
    """The grid run, then one Newton run from each crossing candidate.

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    system : KKTSystem
        The first-order map the Newton runs solve.
    grid : int
        Grid points per axis.

    Returns
    -------
    list of Run
        The grid run first.
    """
    grid_run, candidates = crossing_candidates(game, sigma, truncation, grid, 1.0 / (grid - 1))
    return [grid_run] + [run_newton(system, c) for c in candidates]


class ExhaustiveMethod(EquilibriumMethod):
    """``"exhaustive"``: the paper's Algorithm 2; takes no starts (the grid is its search).

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.
    """

    name = "exhaustive"
    summary = "the paper's Algorithm 2: best-response curves on a grid, crossings polished by Newton"
    options = (
        integer_option("grid", EXHAUSTIVE_GRID, 3, "grid points per axis (the paper's step 1/(grid - 1))"),
    )

    def prepare(self, context: SolveContext) -> None:
        fischer_burmeister(context.system.cm.graphs)
        for player in (1, 2):
            player_problem(context.game, context.sigma, context.truncation, player).graphs.solver()

    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        return run_newton(context.system, start)

    def runs(self, context: SolveContext) -> MethodRuns:
        grid = self.settings["grid"]
        runs = run_exhaustive(context.game, context.sigma, context.truncation, context.system, grid)
        return MethodRuns(runs, {"seed": context.seed, "grid": grid, "crossing_tol": 1.0 / (grid - 1)})
