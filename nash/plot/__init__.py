"""Figures, drawn with matplotlib on an Agg canvas (no window ever opens); all of the package's matplotlib.

* :mod:`.base` — :func:`save_figure` (failures are :class:`nash.output.OutputError`
  naming the path), :func:`new_figure`, :data:`FIGURE_DPI`, :data:`ERROR_FLOOR`;
* :mod:`.comparison` — a solver comparison: :func:`draw_comparison`, :func:`plot_comparison`;
* :mod:`.paper` — the paper's figures: :func:`plot_best_responses` (with
  :func:`best_response_curves`), :func:`plot_landscape`, :func:`plot_trajectories`;
* :mod:`.surface` — a sweep's ``p*``, ``q*`` over its parameters: :func:`plot_surface`, :data:`SURFACE_STYLES`;
* :mod:`.analysis` — the analyses' figures: :func:`plot_efficiency`,
  :func:`plot_no_equilibrium`, :func:`plot_design`.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "ERROR_FLOOR",
    "FIGURE_DPI",
    "SURFACE_STYLES",
    "best_response_curves",
    "draw_comparison",
    "new_figure",
    "plot_best_responses",
    "plot_comparison",
    "plot_design",
    "plot_efficiency",
    "plot_landscape",
    "plot_no_equilibrium",
    "plot_surface",
    "plot_trajectories",
    "save_figure",
]

__getattr__, __dir__ = attach(__name__, {
    ".analysis": ["plot_design", "plot_efficiency", "plot_no_equilibrium"],
    ".base": ["ERROR_FLOOR", "FIGURE_DPI", "new_figure", "save_figure"],
    ".comparison": ["draw_comparison", "plot_comparison"],
    ".paper": ["best_response_curves", "plot_best_responses", "plot_landscape", "plot_trajectories"],
    ".surface": ["SURFACE_STYLES", "plot_surface"],
})

if TYPE_CHECKING:
    from .analysis import plot_design, plot_efficiency, plot_no_equilibrium
    from .base import ERROR_FLOOR, FIGURE_DPI, new_figure, save_figure
    from .comparison import draw_comparison, plot_comparison
    from .paper import best_response_curves, plot_best_responses, plot_landscape, plot_trajectories
    from .surface import SURFACE_STYLES, plot_surface
