"""``"pgd"``: the paper's own procedure, as the baseline.

Algorithm 3 (alternating best responses, :mod:`.iterative`) with Algorithm 1
best responses (projected gradient, :func:`nash.best_response` with
``method="pgd"``), by default on the truncated series with the paper's
settings ``t_p = 400``, ``η = ε = κ = 1e-4`` and 10 seeded random starts.
With ``η = κ`` Algorithm 1 stops as soon as ``|∂J/∂x| ≤ 1``, so each best
response stops short of the minimiser on the side of its start (by about
``1/H``, ``H`` the curvature of the player's cost) and the end points form a
band of that width: approximate equilibria by construction.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from model import Game

from ..best_response import best_response
from ..names import PGD_SERIES_MAX_N
from ..options import integer_option, positive_option
from .base import EquilibriumMethod, MethodRuns, SolveContext
from .iterative import iterate_best_responses
from .results import PGD_DEDUP_TOL, Run
from .screening import choose_starts, random_admissible

__all__ = ["PgdMethod", "run_pgd"]

#: The paper's step, inner and outer stopping tolerances.
PAPER_ETA = PAPER_KAPPA = PAPER_EPSILON = 1e-4
#: The paper's number of random starts.
PAPER_STARTS = 10
#: Rounds of Algorithm 3 of one run.
PGD_MAX_ITER = 10_000


def run_pgd(
    game: Game,
    sigma: str,
    truncation: int | None,
    start: tuple[float, float],
    epsilon: float,
    max_iter: int,
    eta: float,
    kappa: float,
) -> Run:
    """Algorithm 3 + Algorithm 1 from ``start``; each best response starts at the player's last value.

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    start : (float, float)
        The start ``(p, q)``.
    epsilon : float
        Algorithm 3's tolerance: both best responses moving at most this much ends the run.
    max_iter : int
        Rounds at most.
    eta, kappa : float
        Algorithm 1's step and stopping tolerance.

    Returns
    -------
    Run
    """

    def reply1(q: float, p: float):
        return best_response(
            game, 1, q, "pgd", sigma, truncation, options={"x0": p, "eta": eta, "kappa": kappa}
        )

    def reply2(p: float, q: float):
        return best_response(
            game, 2, p, "pgd", sigma, truncation, options={"x0": q, "eta": eta, "kappa": kappa}
        )

    return iterate_best_responses(reply1, reply2, start, epsilon, max_iter)


class PgdMethod(EquilibriumMethod):
    """``"pgd"``: the paper's Algorithm 3 with Algorithm 1 best responses, from seeded random starts.

    Its end points are approximate by construction: they are reported with
    their (usually failed) certificates, since reproducing the paper's numbers
    is the method's purpose.

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.
    """

    name = "pgd"
    summary = "the paper's Algorithm 3 with Algorithm 1 (projected gradient) best responses: the baseline"
    options = (
        positive_option("eta", PAPER_ETA, "Algorithm 1's step"),
        positive_option("kappa", PAPER_KAPPA, "Algorithm 1's stopping tolerance on the step"),
        positive_option("epsilon", PAPER_EPSILON, "Algorithm 3's stopping tolerance on both best responses"),
        integer_option("max_iter", PGD_MAX_ITER, 1, "rounds of Algorithm 3 per start"),
    )
    default_starts = PAPER_STARTS
    exact = False
    dedup_tol = PGD_DEDUP_TOL
    caveat = "approximate by construction (Alg. 1 stops once eta*|gradient| <= kappa)"

    @classmethod
    def default_sigma(cls, game: Game) -> str | None:
        """The paper's truncated series up to :data:`~nash.names.PGD_SERIES_MAX_N` states; else the automatic choice.

        Parameters
        ----------
        game : Game
            The game.

        Returns
        -------
        str or None
            ``"truncated"``, or ``None`` for ``sigma="auto"``.
        """
        return "truncated" if game.n <= PGD_SERIES_MAX_N else None

    def start_points(self, context: SolveContext) -> list[tuple[float, float]]:
        starts = context.starts
        if starts is None or (isinstance(starts, (int, np.integer)) and not isinstance(starts, bool)):
            return random_admissible(
                context.system.cm.error_model, int(starts or self.default_starts), context.seed
            )
        return choose_starts(context.system, starts, context.seed, self.default_starts, context.screen)

    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        o = self.settings
        return run_pgd(
            context.game,
            context.sigma,
            context.truncation,
            start,
            o["epsilon"],
            o["max_iter"],
            o["eta"],
            o["kappa"],
        )

    def runs(self, context: SolveContext) -> MethodRuns:
        t0 = time.perf_counter()
        starts = self.start_points(context)
        screen = time.perf_counter() - t0
        options = {"seed": context.seed, **self.settings, "starts": [list(s) for s in starts]}
        return MethodRuns(self.run_each(context, starts, []), options, screen)
