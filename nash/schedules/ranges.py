"""The ranges of periods of the game of scheduling policies, and the work of enumerating them.

A periodic player's range defaults to :data:`DEFAULT_INTERVALS` times its expected interval
between transmissions at the Bernoulli game's certified equilibrium, cut to what
:data:`DEFAULT_GAME_WORK` enumerates; :func:`game_work` estimates the enumeration's work from
:func:`model.periodic.schedule_work` and :func:`check_range` refuses a range past
:data:`MAX_GAME_WORK` (:func:`nash.schedules.solve_schedules` uses them).
"""

from __future__ import annotations

import math

from model import Game
from model.errors import PolicyError
from model.periodic import schedule_work
from model.sigma.base import MAX_FLOPS

__all__ = [
    "DEFAULT_GAME_WORK",
    "DEFAULT_INTERVALS",
    "EXACT_GCD_SUM_MAX",
    "FALLBACK_MAX_PERIOD",
    "MAX_GAME_WORK",
    "MIN_MAX_PERIOD",
    "PROBABILITY_SCAN",
    "check_range",
    "default_max_periods",
    "game_work",
]

#: A periodic player's range of periods, in expected intervals between its transmissions at the Bernoulli equilibrium.
DEFAULT_INTERVALS = 4
#: The shortest range of periods a player is given.
MIN_MAX_PERIOD = 4
#: The range when the Bernoulli game has no certified equilibrium to take the intervals from.
FALLBACK_MAX_PERIOD = 20
#: Largest estimated work of the enumeration (floating-point operations).
MAX_GAME_WORK = 5 * MAX_FLOPS
#: Largest estimated work of the default ranges (a few seconds at small n); ``--max-period`` may
#: ask up to :data:`MAX_GAME_WORK`.
DEFAULT_GAME_WORK = MAX_FLOPS
#: Above this many period pairs the estimate bounds the sum of their gcds from below instead of forming it.
EXACT_GCD_SUM_MAX = 10**6
#: Points of the scan of a Bernoulli player's admissible interval.
PROBABILITY_SCAN = 41


def game_work(n: int, K1: int | None, K2: int | None) -> float:
    """Estimated floating-point operations of the enumeration over the given ranges.

    Parameters
    ----------
    n : int
        Dimension of the plant state.
    K1, K2 : int or None
        Each periodic player's range (``None`` for a Bernoulli player, whose search costs about
        :data:`PROBABILITY_SCAN` + 100 evaluations a period of the other).

    Returns
    -------
    float
    """
    # schedule_work is affine in the period, alpha L + beta; sums of it have closed forms, so that an
    # absurd range is refused at once instead of estimated for as long as it would run.
    alpha = schedule_work(n, 2) - schedule_work(n, 1)
    beta = schedule_work(n, 1) - alpha
    if K1 is not None and K2 is not None:
        # A pair (a, b) is gcd(a, b) relative phases of period lcm(a, b), and gcd * lcm = a * b.
        gcds = (
            sum(math.gcd(a, b) for a in range(1, K1 + 1) for b in range(1, K2 + 1))
            if K1 * K2 <= EXACT_GCD_SUM_MAX
            else K1 * K2  # a lower bound: every gcd is at least 1
        )
        return alpha * (K1 * (K1 + 1) / 2) * (K2 * (K2 + 1) / 2) + beta * gcds
    K = K1 if K1 is not None else K2
    assert K is not None
    return (PROBABILITY_SCAN + 100 + K) * (alpha * K * (K + 1) / 2 + beta * K)


def default_max_periods(game: Game, classes: tuple[str, str], bernoulli: list[dict[str, float]]):
    """Each periodic player's range from the Bernoulli equilibrium's rates, and a note saying how it was chosen.

    A player that never transmits at the Bernoulli equilibrium (rate 0: no expected interval) gets
    :data:`FALLBACK_MAX_PERIOD`.  A player that transmits rarely would get a range whose enumeration
    exceeds :data:`DEFAULT_GAME_WORK`: the longest ranges are then cut to the longest that fits, and the
    note says so (a range at its cut whose best deviation is at its end is flagged as usual).  Where
    even period 1 does not fit, the range is cut to 1 and :data:`MAX_GAME_WORK` decides: past it the
    game is refused, in one line.
    """
    ks: list[int | None] = [None, None]
    why: list[str] = ["", ""]
    for i, kind in enumerate(classes):
        if kind != "periodic":
            continue
        rate = bernoulli[0][f"rate{i + 1}"] if bernoulli else None
        if rate is None:
            ks[i], why[i] = FALLBACK_MAX_PERIOD, "the Bernoulli game has no certified equilibrium"
        elif rate > 0.0:
            ks[i] = max(MIN_MAX_PERIOD, math.ceil(DEFAULT_INTERVALS / rate))
            why[i] = (
                f"{DEFAULT_INTERVALS} x its expected interval {1 / rate:.3g} at the Bernoulli equilibrium"
            )
        else:
            ks[i], why[i] = FALLBACK_MAX_PERIOD, "it never transmits at the Bernoulli equilibrium"
    cap = _work_cap(game.n, ks)
    cut = [None if k is None or cap is None else min(k, cap) for k in ks]
    fitted = cap is not None and game_work(game.n, *cut) <= DEFAULT_GAME_WORK
    for i, k in enumerate(ks):
        if k is not None and cap is not None and k > cap:
            ks[i] = cap
            why[i] += (
                f", cut from {k} to fit {DEFAULT_GAME_WORK:.2g} flops (--max-period sets it)"
                if fitted
                else f", cut from {k} to the shortest range (even it is above {DEFAULT_GAME_WORK:.2g} flops)"
            )
    parts = [f"player {i + 1}: periods 1..{ks[i]} ({why[i]})" for i in range(2) if ks[i] is not None]
    return ks, "; ".join(parts)


def _work_cap(n: int, ks: list[int | None]) -> int | None:
    """The longest period ``C`` such that the ranges cut to ``min(k, C)`` fit :data:`DEFAULT_GAME_WORK`
    (``None`` where they fit uncut; 1 where even that does not fit, and
    :data:`MAX_GAME_WORK` decides whether it runs)."""

    def fits(c: int) -> bool:
        return game_work(n, *(None if k is None else min(k, c) for k in ks)) <= DEFAULT_GAME_WORK

    top = max((k for k in ks if k is not None), default=0)
    if not top or fits(top):
        return None
    if not fits(1):
        return 1
    lo, hi = 1, top  # fits(lo), not fits(hi): the work grows with the cut
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def check_range(game: Game, ks: list[int | None]) -> None:
    """Refuse ranges whose enumeration would exceed :data:`MAX_GAME_WORK`, in one line.

    Parameters
    ----------
    game : Game
        The game.
    ks : list of (int or None)
        Each player's range (``None`` for a Bernoulli player).

    Returns
    -------
    None

    Raises
    ------
    PolicyError
        The work is past the limit.
    """
    work = game_work(game.n, ks[0], ks[1])
    if work > MAX_GAME_WORK and all(k in (None, 1) for k in ks):
        raise PolicyError(
            f"even period 1 would need about {work:.2g} floating-point operations at n = {game.n} (limit "
            f"{MAX_GAME_WORK:.2g}): the periodic game of this size is out of reach (the Bernoulli game, "
            "without --policy, is not)"
        )
    if work > MAX_GAME_WORK:
        raise PolicyError(
            f"periods up to {', '.join(str(k) for k in ks if k)} would need about {work:.2g} floating-point "
            f"operations at n = {game.n} (limit {MAX_GAME_WORK:.2g}); choose a smaller --max-period"
        )
