"""A solver comparison (:func:`nash.compare_solvers`) as a figure: accuracy against time, one marker per row."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from model.formatting import backend_label

from ..compare import COMPARE_METHODS
from .base import ERROR_FLOOR, figure_axes

if TYPE_CHECKING:
    from ..compare import CompareResult

__all__ = ["plot_comparison"]


def _short(sigma: str, truncation: int | None) -> str:
    """A row's backend in its point label: ``t_p`` for the truncated series, the backend's initials otherwise."""
    if truncation is not None:
        return f"t{truncation}"
    return "".join(part[0] for part in sigma.split("-"))


def plot_comparison(result: CompareResult, ax: Any = None, floor: float = ERROR_FLOOR) -> Any:
    """Accuracy against time of a solver comparison (:func:`nash.compare_solvers`).

    ``error`` (log) over median ``wall_time_s`` (log), one labelled marker
    per row: colour by method, marker by backend, hollow when the point is
    not certified.  An error below ``floor`` (zero for the reference's own
    row) is drawn at ``floor``.  The rows left out (no point, no error or no
    time) are listed under the axes.

    Parameters
    ----------
    result : CompareResult
    ax : matplotlib Axes, optional
        Drawn into; a new figure (9 × 6 in) if not given.
    floor : float

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax,), _ = figure_axes(ax, 1, 1, 9.0, 6.0)
    markers: dict[str, str] = {}
    colours = {m: f"C{k}" for k, m in enumerate(COMPARE_METHODS)}
    used: dict[str, str] = {}
    left_out = []
    for r in result.rows:
        if not (math.isfinite(r.error) and math.isfinite(r.wall_time_s) and r.wall_time_s > 0):
            left_out.append(f"{r.method} ({r.backend})")
            continue
        label = backend_label(r.sigma, r.truncation)
        mk = markers.setdefault(label, "osD^vP*X"[len(markers) % 8])
        colour = used.setdefault(r.method, colours.get(r.method, "k"))
        y = max(r.error, floor)
        ax.scatter(
            r.wall_time_s, y, marker=mk, s=45, edgecolors=colour, facecolors=colour if r.certified else "none"
        )
        ax.annotate(
            f"{r.method}/{_short(r.sigma, r.truncation)}",
            (r.wall_time_s, y),
            textcoords="offset points",
            xytext=(4, 3),
            fontsize=6,
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"median wall time over {result.repeat} repeat(s) [s] (build excluded)")
    ax.set_ylabel(f"error: max-norm distance to the reference (floor {floor:g})")
    title = "accuracy against time"
    if result.game:
        title += f": {Path(result.game).name}"
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker="o", color=c, label=m) for m, c in used.items()]
    handles += [Line2D([], [], ls="", marker=mk, color="k", label=b) for b, mk in markers.items()]
    if handles:
        ax.legend(
            handles=handles,
            title="method / Sigma backend\nhollow: not certified",
            fontsize=6,
            title_fontsize=6,
            loc="best",
            ncols=2,
        )
    if left_out:
        ax.annotate(
            "not shown (no point or no time): " + ", ".join(left_out),
            xy=(0.0, 0.0),
            xycoords="axes fraction",
            xytext=(0, -32),
            textcoords="offset points",
            fontsize=7,
            va="top",
        )
    return fig
