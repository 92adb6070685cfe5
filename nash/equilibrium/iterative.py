"""``"iterative"``: the paper's Algorithm 3, alternating best responses.

From ``(p, q)``: ``p ← BR1(q)``, then ``q ← BR2(p)``, until both move less
than ``tol``.  :func:`iterate_best_responses` is the iteration itself, for
any pair of best-response functions; it drives this method (global
best responses, scan + IPOPT), the paper-faithful ``"pgd"`` (Algorithm 1
best responses) and the scipy reference of :mod:`nash.compare.peers`.
Best-response iteration converges only where the composed best responses
contract; where they cycle it reports that it did not converge.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from model import Game, InadmissibleError
from model.pace import Pace

from ..best_response import best_response, player_problem
from ..options import integer_option, positive_option
from .base import EquilibriumMethod, SolveContext
from .results import Run

__all__ = ["IterativeMethod", "Reply", "iterate_best_responses", "run_iterative"]

#: Both best responses moving at most this much ends ``"iterative"``.
ITERATIVE_TOL = 1e-10
#: Rounds of best responses of one ``"iterative"`` run.
ITERATIVE_MAX_ITER = 200

#: A best response of one player: ``reply(opponent, own_previous)`` returning an
#: object with ``x, success, status, message, nit, nfev, ngev`` (as
#: :class:`nash.BestResponseResult`).
Reply = Callable[[float, float], Any]


def iterate_best_responses(
    reply1: Reply, reply2: Reply, start: tuple[float, float], tol: float, max_iter: int
) -> Run:
    """Alternate ``p ← reply1(q, p)`` and ``q ← reply2(p, q)`` until both move at most ``tol``.

    Parameters
    ----------
    reply1, reply2 : callable
        Each player's best response (see :data:`Reply`).
    start : (float, float)
        The start ``(p, q)``.
    tol : float
        Both best responses moving at most this much ends the run.
    max_iter : int
        Rounds at most.

    Returns
    -------
    Run

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    t0 = time.perf_counter()
    p, q = start
    nit = nfev = ngev = 0
    status, message = "max_iter", f"best responses still moving after {max_iter} rounds"
    # Under a command's clock (model.pace): refused when the next round would end past the limit.
    pace = Pace(
        "the best-response rounds",
        None,
        "round",
        "fewer --starts or a smaller max_iter (--option max_iter=N)",
    )
    k = 0
    try:
        for k in range(1, max_iter + 1):
            if k > 1:
                pace.tick(k - 1)
            b1 = reply1(q, p)
            nit, nfev, ngev = nit + b1.nit, nfev + b1.nfev, ngev + b1.ngev
            if not b1.success:
                status, message = b1.status, f"player 1's best response failed in round {k}: {b1.message}"
                break
            b2 = reply2(b1.x, q)
            nit, nfev, ngev = nit + b2.nit, nfev + b2.nfev, ngev + b2.ngev
            if not b2.success:
                status, message = b2.status, f"player 2's best response failed in round {k}: {b2.message}"
                p = b1.x
                break
            moved = max(abs(b1.x - p), abs(b2.x - q))
            p, q = b1.x, b2.x
            if moved <= tol:
                status, message = "converged", f"both best responses moved <= {tol:g} in round {k}"
                break
    except InadmissibleError as exc:
        status, message = "inadmissible", f"round {k}: {exc}"
    return Run(
        tuple(start),
        float(p),
        float(q),
        status == "converged",
        status,
        message,
        nit,
        nfev,
        ngev,
        time.perf_counter() - t0,
    )


def run_iterative(
    game: Game, sigma: str, truncation: int | None, start: tuple[float, float], tol: float, max_iter: int
) -> Run:
    """Algorithm 3 with global best responses (scan + IPOPT).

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
    tol : float
        Both best responses moving at most this much ends the run.
    max_iter : int
        Rounds at most.

    Returns
    -------
    Run
    """

    def reply1(q: float, _p: float):
        return best_response(game, 1, q, "ipopt", sigma, truncation)

    def reply2(p: float, _q: float):
        return best_response(game, 2, p, "ipopt", sigma, truncation)

    return iterate_best_responses(reply1, reply2, start, tol, max_iter)


class IterativeMethod(EquilibriumMethod):
    """``"iterative"``: the paper's Algorithm 3 with global best responses (scan + IPOPT).

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.
    """

    name = "iterative"
    summary = "the paper's Algorithm 3: alternating global best responses"
    options = (
        positive_option("tol", ITERATIVE_TOL, "both best responses moving at most this much ends a run"),
        integer_option("max_iter", ITERATIVE_MAX_ITER, 1, "rounds of best responses per start"),
    )

    def prepare(self, context: SolveContext) -> None:
        for player in (1, 2):
            player_problem(context.game, context.sigma, context.truncation, player).graphs.solver()

    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        return run_iterative(
            context.game,
            context.sigma,
            context.truncation,
            start,
            self.settings["tol"],
            self.settings["max_iter"],
        )
