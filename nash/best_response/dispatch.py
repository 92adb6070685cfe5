"""``best_response``: validate the request, then the global method or the paper's Algorithm 1."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from model import Game, OptionError
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_choice, check_int, check_positive, check_probability

from ..names import BR_METHODS
from .pgd import pgd_best_response
from .problem import ipopt_options_key, player_problem
from .results import BestResponseResult
from .scan import DEFAULT_SCAN, global_best_response

__all__ = ["BR_METHODS", "best_response", "check_player"]


def check_player(player: Any) -> int:
    """Return ``player`` as 1 or 2, else raise :class:`OptionError`."""
    if isinstance(player, (bool, np.bool_)) or player not in (1, 2):
        raise OptionError(f"player must be 1 or 2, got {player!r}")
    return int(player)


def best_response(
    game: Game,
    player: int,
    opponent: float,
    method: str = "ipopt",
    sigma: str = "auto",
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
    sigma : {"auto", "exact", "structured", "truncated"}
        Σ∞ backend (default ``"auto"``: by the game's size); ``truncation``
        is its ``t_p`` (default 400).  The result names the one used.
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
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    problem = player_problem(game, sigma, truncation, player, ipopt_options_key(ipopt_options))
    if method in ("ipopt", "newton"):
        return global_best_response(problem, y, method, check_int("scan", scan, 3), t0)
    x0 = check_probability("x0", x0)
    eta, kappa = check_positive("eta", eta), check_positive("kappa", kappa)
    return pgd_best_response(problem, y, x0, eta, kappa, check_int("max_iter", max_iter), t0)
