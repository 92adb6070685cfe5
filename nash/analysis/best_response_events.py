"""Where a best response jumps or starts or stops existing, and why (:func:`nash.analysis.no_equilibrium`).

Both players' best-response curves (:func:`nash.best_response.best_response_curve`:
the global best response on a grid of the opponent's probability, and its
kind) are compared between neighbouring grid points; where the answers differ
by more than a grid step, or the kind changes, bisection on the opponent's
probability locates the event (:func:`locate_events`).  A best response fails
to exist when nothing is admissible against the opponent, or when the
objective keeps improving towards an edge of ``D``; there the objective is
probed along a geometric approach to the edge (1e-2 … 1e-8 of the interval,
:func:`nash.best_response.objective_unbounded`) to tell a *bounded* supremum
that is not attained from an *unbounded* objective (Σ∞ grows like
``1/(1 − ρ)``, so the improvement per decade grows instead of shrinking).
Changes closer than :data:`MERGE_TOL` are told as one (:func:`merge_events`).
"""

from __future__ import annotations

from model import Game

from ..best_response import best_response
from ..best_response.curves import BestResponseCurve, best_response_kind
from .results import BestResponseEvent

__all__ = ["MERGE_TOL", "locate_events", "merge_events"]

#: Bisection steps that locate a jump of a best response.
BISECTION_STEPS = 30


def _state(game: Game, player: int, y: float, sigma: str, truncation: int | None) -> tuple[str, float]:
    br = best_response(game, player, float(y), "newton", sigma, truncation)
    return best_response_kind(game, br, sigma, truncation), br.x


_WHY = {
    "exists": "a best response exists",
    "unbounded": "the objective grows without bound towards the edge of D (Sigma_inf ~ 1/(1 - rho)): no best "
    "response",
    "not_attained": "the objective improves up to the edge of D without reaching its supremum: no best response",
    "none_admissible": "no probability is admissible against this opponent",
    "failed": "the best response could not be verified",
}


_NO_BR = {"unbounded", "not_attained"}


def _same(a: str, b: str) -> bool:
    return a == b or {a, b} <= _NO_BR


def _differs(s_a: str, x_a: float, s_b: str, x_b: float, step: float) -> bool:
    """Whether two best-response states differ: in existence, or (both existing) by a jump."""
    if s_a == s_b == "exists":
        return abs(x_b - x_a) > max(3 * step, 0.02)
    return not _same(s_a, s_b)


#: Events located within one grid cell at most (each bisection finds the first change in what is left): a
#: sliver where the opponent's best response sits within rounding of the edge of D can hold several.
MAX_EVENTS_PER_CELL = 16


def locate_events(
    game: Game, curve: BestResponseCurve, sigma: str, truncation: int | None
) -> list[BestResponseEvent]:
    """Jumps and changes of existence between neighbouring grid points of a curve, located by bisection.

    Unbounded and merely not attained count as the same state (no best response either way; next to
    where nothing is admissible the interval is too narrow for the probe to tell them apart).  A
    cell can hold several changes: after the first is located, the rest of the cell is searched again
    (up to :data:`MAX_EVENTS_PER_CELL`).

    Parameters
    ----------
    game : Game
        The game.
    curve : BestResponseCurve
        One player's best responses on a grid of the opponent's probability.
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.

    Returns
    -------
    list of BestResponseEvent
        In order along the opponent's axis, close changes merged (:func:`merge_events`).
    """
    ys, xs, kinds = curve.against, curve.x, curve.kind
    step = float(ys[1] - ys[0]) if len(ys) > 1 else 1.0
    out = []
    for k in range(len(ys) - 1):
        if not _differs(kinds[k], float(xs[k]), kinds[k + 1], float(xs[k + 1]), step):
            continue
        left, s_left, x_left = float(ys[k]), kinds[k], float(xs[k])
        right, s_right, x_right = float(ys[k + 1]), kinds[k + 1], float(xs[k + 1])
        for _ in range(MAX_EVENTS_PER_CELL):
            lo, s_lo, x_lo = left, s_left, x_left
            hi, s_hi, x_hi = right, s_right, x_right
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                s, x = _state(game, curve.player, mid, sigma, truncation)
                same_as_lo = _same(s, s_lo) and (s != "exists" or abs(x - x_lo) <= abs(x - x_hi))
                if same_as_lo:
                    lo, x_lo = mid, x
                else:
                    hi, s_hi, x_hi = mid, s, x
            if not (
                s_lo == s_hi == "exists"
                and abs(x_hi - x_lo) <= 1e-4
                or _same(s_lo, s_hi)
                and s_lo != "exists"
            ):
                kind = "jump" if s_lo == s_hi == "exists" else "existence"
                why = (
                    f"the best of two local optima of its objective switches, from {x_lo:.6g} to {x_hi:.6g}"
                    if kind == "jump"
                    else f"{_WHY[s_lo]} below, {_WHY[s_hi]} above"
                )
                out.append(
                    BestResponseEvent(
                        player=curve.player,
                        at=0.5 * (lo + hi),
                        width=hi - lo,
                        before=s_lo,
                        after=s_hi,
                        x_before=x_lo,
                        x_after=x_hi,
                        kind=kind,
                        reason=why,
                    )
                )
            left, s_left, x_left = hi, s_hi, x_hi
            if not _differs(s_left, x_left, s_right, x_right, step) or right - left <= 1e-12:
                break
        else:
            # More changes in one cell than are located: say where the rest lie rather than drop them.
            out.append(
                BestResponseEvent(
                    player=curve.player,
                    at=0.5 * (left + right),
                    width=right - left,
                    before=s_left,
                    after=s_right,
                    x_before=x_left,
                    x_after=x_right,
                    kind="existence",
                    reason=f"more than {MAX_EVENTS_PER_CELL} changes in one "
                    "grid cell: the rest are somewhere in this interval, not located",
                )
            )
    return merge_events(out)


#: Events of one player closer than this are one: a sliver of states, told as one change.
MERGE_TOL = 1e-7


_SHORT = {
    "exists": "exists",
    "unbounded": "unbounded",
    "not_attained": "not attained",
    "none_admissible": "nothing admissible",
    "failed": "unverified",
}


def merge_events(events: list[BestResponseEvent]) -> list[BestResponseEvent]:
    """Changes of one player within :data:`MERGE_TOL` of each other, told as one event with every state between.

    Parameters
    ----------
    events : list of BestResponseEvent
        Located events, in order along the opponent's axis, player by player.

    Returns
    -------
    list of BestResponseEvent
        The same, each run of close events of one player merged into one
        ``"existence"`` event whose ``states`` lists every state seen.
    """
    out: list[BestResponseEvent] = []
    for e in events:
        last = out[-1] if out else None
        if last is not None and last.player == e.player and abs(e.at - last.at) <= MERGE_TOL:
            lo = min(last.at - last.width / 2, e.at - e.width / 2)
            hi = max(last.at + last.width / 2, e.at + e.width / 2)
            states = (last.states or ((last.before, last.x_before), (last.after, last.x_after))) + (
                (e.after, e.x_after),
            )
            out[-1] = BestResponseEvent(
                player=e.player,
                at=0.5 * (lo + hi),
                width=hi - lo,
                before=last.before,
                after=e.after,
                x_before=last.x_before,
                x_after=e.x_after,
                kind="existence",
                reason=_sliver_reason(e.player, states, hi - lo),
                states=states,
            )
        else:
            out.append(e)
    return out


def _sliver_reason(player: int, states: tuple[tuple[str, float], ...], width: float) -> str:
    own = "p" if player == 1 else "q"
    seq = " -> ".join(f"{_SHORT[k]} ({own} = {x:.6g})" if k == "exists" else _SHORT[k] for k, x in states)
    kinds = {k for k, _ in states}
    notes = [
        f"{_SHORT[k]}: {_WHY[k]}"
        for k in ("unbounded", "not_attained", "none_admissible", "failed")
        if k in kinds
    ]
    return (
        f"{len(states) - 1} changes within {width:.1g}, told as one with every state the bisection saw, in "
        f"order: {seq} (" + "; ".join(notes) + ")"
    )
