"""``"pgd"``: the paper's own procedure, as the baseline.

Algorithm 3 (alternating best responses, :mod:`.iterative`) with Algorithm 1
best responses (projected gradient, :func:`nash.best_response` with
``method="pgd"``), by default on the truncated series with the paper's
settings ``t_p = 400``, ``η = ε = κ = 1e-4`` and 10 seeded random starts.
With ``η = κ`` Algorithm 1 stops as soon as ``|∂J/∂x| ≤ 1``, so each best
response stops short of the minimiser on the side of its start and the end
points form a band of width ~1e-2: approximate equilibria by construction.
"""

from __future__ import annotations

from model import Game

from ..best_response import best_response
from .iterative import iterate_best_responses
from .results import Run

__all__ = ["run_pgd"]


def run_pgd(
    game: Game, sigma: str, truncation: int | None, start: tuple[float, float], epsilon: float,
    max_iter: int, eta: float, kappa: float,
) -> Run:
    """Algorithm 3 + Algorithm 1 from ``start``; each best response starts at the player's last value."""
    def reply1(q: float, p: float):
        return best_response(game, 1, q, "pgd", sigma, truncation, x0=p, eta=eta, kappa=kappa)

    def reply2(p: float, q: float):
        return best_response(game, 2, p, "pgd", sigma, truncation, x0=q, eta=eta, kappa=kappa)

    return iterate_best_responses(reply1, reply2, start, epsilon, max_iter)
