"""What every figure shares: a headless canvas, the axes to draw into, the file writer, the resolution.

Figures are drawn on an Agg canvas without pyplot, so no window ever opens;
every plot function draws into the axes it is given or into a new figure
(:func:`figure_axes`) and returns the figure; every file is written through
:func:`save_figure`, whose failures are :class:`nash.output.OutputError`
naming the path.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from model import OptionError

from ..output import OutputError, check_output_path

__all__ = ["ERROR_FLOOR", "FIGURE_DPI", "figure_axes", "new_figure", "save_figure"]

#: Errors below this (zero for the reference's own row) are drawn at it on log axes.
ERROR_FLOOR = 1e-16
#: Resolution of every written figure (sizes are in inches, chosen for a page).
FIGURE_DPI = 110


def new_figure(width: float, height: float) -> Any:
    """A matplotlib ``Figure`` of ``width`` × ``height`` inches on an Agg canvas, constrained layout.

    The figure is not registered with ``pyplot``: nothing keeps it alive but
    the caller, and no display backend is needed.

    Parameters
    ----------
    width, height : float
        Its size in inches.

    Returns
    -------
    matplotlib.figure.Figure
        An empty figure, ready for ``add_subplot`` and :func:`save_figure`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_axes(
    ax: Any, nrows: int, ncols: int, width: float, height: float, **subplots: Any
) -> tuple[Any, list[Any], bool]:
    """The figure and the ``nrows × ncols`` axes a plot draws into.

    Parameters
    ----------
    ax : Axes, sequence of Axes or None
        The axes given to the plot function: one ``matplotlib.axes.Axes``
        when the figure has one panel, else as many as it has panels (in
        reading order); ``None`` for a new figure.
    nrows, ncols : int
        The panels of a new figure.
    width, height : float
        Its size in inches.
    **subplots
        Passed to ``Figure.subplots`` for a new figure (``sharex``, ``subplot_kw``).

    Returns
    -------
    (Figure, list of Axes, bool)
        The figure, its axes in reading order, and whether the figure is new.

    Raises
    ------
    OptionError
        ``ax`` holds another number of axes than the figure has panels.
    """
    count = nrows * ncols
    if ax is None:
        fig = new_figure(width, height)
        axes = (
            np.asarray(fig.subplots(nrows, ncols, squeeze=False, **subplots), dtype=object).ravel().tolist()
        )
        return fig, axes, True
    axes = np.asarray(ax, dtype=object).ravel().tolist()
    if len(axes) != count or not all(hasattr(a, "figure") and hasattr(a, "plot") for a in axes):
        raise OptionError(
            f"ax must be {'one matplotlib Axes' if count == 1 else f'{count} matplotlib Axes'} for "
            f"this figure, got {ax!r}"
        )
    return axes[0].figure, axes, False


def save_figure(fig: Any, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, default PNG) and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to write, at :data:`FIGURE_DPI` dots per inch.
    path : str or os.PathLike
        The file; checked first by :func:`nash.output.check_output_path`.

    Returns
    -------
    pathlib.Path
        ``path``, as written.

    Raises
    ------
    OutputError
        Unsupported file type, or the file cannot be written (the message names the path).
    """
    path = check_output_path(path, "plot file", plot=True)
    try:
        fig.savefig(path, dpi=FIGURE_DPI)
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise OutputError(f"cannot write the plot file {str(path)!r}: {reason}") from None
    return path
