"""Figures, drawn with matplotlib on an Agg canvas (no window ever opens); all of the package's matplotlib.

Every plot function draws a result it is given and computes nothing: it has
the form ``plot_x(result, ax=None, ...) -> Figure`` (python-control's
``*_plot(data, ax=...)``): it draws into ``ax`` — one matplotlib Axes, or a
sequence of them for a figure with several panels — or into a new figure, and
returns the figure; :func:`save_figure` writes it.

* :mod:`.base` — :func:`save_figure` (failures are :class:`nash.output.OutputError`
  naming the path), :func:`new_figure`, :func:`figure_axes`, :data:`FIGURE_DPI`, :data:`ERROR_FLOOR`;
* :mod:`.comparison` — a solver comparison: :func:`plot_comparison`;
* :mod:`.paper` — the paper's figures: :func:`plot_best_responses` (of
  :func:`nash.best_response.best_response_curves`), :func:`plot_landscape` (of
  :func:`nash.analysis.cost_landscape`), :func:`plot_trajectories` (of
  ``model.simulate(..., keep_trajectories=True)``, :func:`trajectory_thin`);
* :mod:`.surface` — a sweep's ``p*``, ``q*`` over its parameters (of
  :func:`nash.sweeps.read_surface`): :func:`plot_surface`, :data:`SURFACE_STYLES`;
* :mod:`.analysis` — the analyses' figures: :func:`plot_efficiency`,
  :func:`plot_no_equilibrium`, :func:`plot_design`.

Examples
--------
>>> from model import load_game                                      # doctest: +SKIP
>>> from nash.best_response import best_response_curves               # doctest: +SKIP
>>> curves = best_response_curves(load_game("examples/scalar.toml"))  # doctest: +SKIP
>>> save_figure(plot_best_responses(curves), "br.png")                # doctest: +SKIP

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "ERROR_FLOOR",
    "FIGURE_DPI",
    "SURFACE_STYLES",
    "TRAJECTORY_POINTS",
    "draw_edge",
    "figure_axes",
    "new_figure",
    "plot_best_responses",
    "plot_comparison",
    "plot_design",
    "plot_efficiency",
    "plot_landscape",
    "plot_no_equilibrium",
    "plot_surface",
    "plot_tradeoff",
    "plot_trajectories",
    "save_figure",
    "trajectory_thin",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".analysis": ["plot_design", "plot_efficiency", "plot_no_equilibrium"],
        ".base": ["ERROR_FLOOR", "FIGURE_DPI", "figure_axes", "new_figure", "save_figure"],
        ".comparison": ["plot_comparison"],
        ".paper": [
            "TRAJECTORY_POINTS",
            "draw_edge",
            "plot_best_responses",
            "plot_landscape",
            "plot_trajectories",
            "trajectory_thin",
        ],
        ".schedules": ["plot_tradeoff"],
        ".surface": ["SURFACE_STYLES", "plot_surface"],
    },
)

if TYPE_CHECKING:
    from .analysis import plot_design, plot_efficiency, plot_no_equilibrium
    from .base import ERROR_FLOOR, FIGURE_DPI, figure_axes, new_figure, save_figure
    from .comparison import plot_comparison
    from .paper import (
        TRAJECTORY_POINTS,
        draw_edge,
        plot_best_responses,
        plot_landscape,
        plot_trajectories,
        trajectory_thin,
    )
    from .schedules import plot_tradeoff
    from .surface import SURFACE_STYLES, plot_surface
