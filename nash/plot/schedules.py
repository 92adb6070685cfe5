"""The scheduling classes' trade-off (:func:`nash.schedules.tradeoff`) as a figure: one panel per player."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .base import figure_axes

if TYPE_CHECKING:
    from ..schedules.tradeoff import Tradeoff

__all__ = ["plot_tradeoff"]

_MARKERS = {"Bernoulli equilibrium": ("o", "gold"), "periodic": ("s", "tomato")}


def plot_tradeoff(result: Tradeoff, ax: Any = None) -> Any:
    """Each player's estimation part ``E`` against its own transmission rate, for each class.

    The Bernoulli class is a curve (every probability), the periodic class a point per period, the
    threshold class (when the result has it) a simulated curve over its grid of thresholds; the
    other player is held at its Bernoulli equilibrium policy.  The equilibria are marked, and each
    panel's title says which class the player prefers.  The vertical range is the one the periodic
    points and the marks span, widened by at most that span towards the Bernoulli curve at the same
    rates (``E`` grows without bound towards the edge of ``D``, where the curve leaves the panel).

    Parameters
    ----------
    result : Tradeoff
    ax : sequence of two matplotlib Axes, optional
        Drawn into (player 1's, player 2's); a new figure (11 × 5.6 in) if not given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes, _ = figure_axes(ax, 1, 2, 11.0, 5.6)
    for a, pt in zip(axes, result.players):
        ok = np.isfinite(pt.bernoulli_E)
        a.plot(pt.bernoulli_rates[ok], pt.bernoulli_E[ok], color="C0", lw=1.6, label="Bernoulli: rate 1 - p")
        okp = np.isfinite(pt.periodic_E)
        a.plot(
            pt.periodic_rates[okp], pt.periodic_E[okp], "D", color="C3", ms=4, label="periodic: rate 1/period"
        )
        okt = None
        if pt.threshold_rates is not None:
            okt = np.isfinite(pt.threshold_E)
            a.plot(
                pt.threshold_rates[okt],
                pt.threshold_E[okt],
                ".-",
                color="C2",
                lw=1.2,
                ms=4,
                label="threshold: rate estimated (Monte Carlo)",
            )
        # The first periods are labelled (an equilibrium mark's legend names its period too).
        for k, r, e in zip(pt.periods[okp][:8], pt.periodic_rates[okp][:8], pt.periodic_E[okp][:8]):
            a.annotate(str(int(k)), (r, e), textcoords="offset points", xytext=(3, 3), fontsize=6, color="C3")
        for name, pol, rate, E in pt.equilibria:
            marker, colour = (
                _MARKERS["Bernoulli equilibrium"] if pol.kind == "bernoulli" else _MARKERS["periodic"]
            )
            if pol.kind == "bernoulli":
                a.plot(rate, E, marker, ms=9, mfc=colour, mec="k", zorder=5, label=f"{name}: {pol.label()}")
            else:
                # Hollow, so that the periodic point of the same period shows through it.
                a.plot(
                    rate,
                    E,
                    marker,
                    ms=10,
                    mfc="none",
                    mec=colour,
                    mew=1.8,
                    zorder=5,
                    label=f"{name}: {pol.label()}",
                )
        # E grows without bound towards the edge of D: the range is the one the periodic points and the
        # marks span, widened by at most that span to show the Bernoulli curve at the same rates.
        shown = np.concatenate([pt.periodic_E[okp], [E for *_, E in pt.equilibria]])
        if okt is not None:
            inside = okt & (pt.threshold_rates >= np.min(pt.periodic_rates[okp]))
            shown = np.concatenate([shown, pt.threshold_E[inside]])
        lo, hi = float(np.min(shown)), float(np.max(shown))
        span = (hi - lo) or 0.1 * abs(hi) or 1.0
        near = ok & (pt.bernoulli_rates >= np.min(pt.periodic_rates[okp]))
        if np.any(near):
            lo = max(min(lo, float(np.min(pt.bernoulli_E[near]))), lo - span)
            hi = min(max(hi, float(np.max(pt.bernoulli_E[near]))), hi + span)
        pad = 0.08 * (hi - lo) or 1.0
        a.set_ylim(lo - pad, hi + pad)
        wants = "lower" if pt.player == 1 else "higher"
        a.set_xlabel(f"player {pt.player}'s transmissions per step")
        a.set_ylabel("estimation part E of both costs")
        a.set_title(
            f"player {pt.player} (wants E {wants}): prefers {pt.prefers}\n"
            f"player {3 - pt.player} held at {pt.opponent.label()}",
            fontsize=9,
        )
        a.grid(True, alpha=0.3)
        # Below the panel: inside, the legend covers the curve or the points at some rate.
        a.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), frameon=False)
    return fig
