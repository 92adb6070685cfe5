"""``best_response``: validate the request, then the global method or the paper's Algorithm 1."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from model import Game, OptionError
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_probability

from .problem import player_problem
from .registry import BR_METHODS, DEFAULT_BR_METHOD, make_best_response_method
from .results import BestResponseResult

__all__ = ["BR_METHODS", "best_response", "check_player"]


def check_player(player: Any) -> int:
    """``player`` as 1 or 2.

    Parameters
    ----------
    player : object
        The value given.

    Returns
    -------
    int
        1 or 2.

    Raises
    ------
    OptionError
        Anything but 1 or 2.
    """
    if isinstance(player, (bool, np.bool_)) or player not in (1, 2):
        raise OptionError(f"player must be 1 or 2, got {player!r}")
    return int(player)


def best_response(
    game: Game,
    player: int,
    opponent: float,
    method: str = DEFAULT_BR_METHOD,
    sigma: str | None = None,
    truncation: int | None = None,
    *,
    options: Mapping[str, Any] | None = None,
) -> BestResponseResult:
    """Best response of ``player`` to the opponent's fixed probability.

    Parameters
    ----------
    game : Game
        The game.
    player : {1, 2}
        1 chooses ``p`` (minimises ``J1``), 2 chooses ``q`` (maximises ``J2``).
    opponent : float
        The opponent's probability of not transmitting, in ``[0, 1]``.
    method : {"ipopt", "newton", "pgd"}
        Global scan + IPOPT (default), global scan + safeguarded Newton (the
        certificates' choice), or the paper's Algorithm 1
        (:data:`~nash.best_response.registry.BR_METHODS`).
    sigma : {"auto", "exact", "exact-symbolic", "structured", "truncated"}, optional
        Σ∞ backend; default ``"auto"`` (by the game's size), except ``"truncated"`` for ``pgd``
        (the paper's setting) up to :data:`~nash.names.PGD_SERIES_MAX_N` states.  The result names the one used.
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).
    options : dict, optional
        The method's own options: ``"ipopt"``: ``scan`` (points of the
        coarse scan per admissible interval), ``ipopt_options`` (a dict
        merged over :data:`nash.kkt.IPOPT_DEFAULTS`; a solver is built once
        per distinct set); ``"newton"``: ``scan``; ``"pgd"``: ``x0``, ``eta``,
        ``kappa``, ``max_iter``.  Each method's class declares them with their
        defaults (``make_best_response_method(name).options``); the solvers page
        of the documentation lists them.

    Returns
    -------
    BestResponseResult
        The minimiser (or why there is none) and the solver statistics.

    Raises
    ------
    OptionError
        Unknown player, method, backend or option, or a bad value.
    ProbabilityError
        ``opponent`` (or ``x0``) not a number in ``[0, 1]``.

    Examples
    --------
    >>> from model import load_game
    >>> br = best_response(load_game("examples/scalar.toml"), 1, 0.5)
    >>> print(br.success, f"{br.x:.4f}")
    True 0.3907
    """
    t0 = time.perf_counter()
    player = check_player(player)
    y = check_probability("opponent", opponent)
    m = make_best_response_method(method, options)
    if sigma is None:
        sigma = m.default_sigma(game)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    return m.run(player_problem(game, sigma, truncation, player, m.ipopt_options()), y, t0)
