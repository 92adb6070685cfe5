"""What every figure shares: a headless canvas, the file writer, the resolution, the error floor.

Figures are drawn on an Agg canvas without pyplot, so no window ever opens;
every file is written through :func:`save_figure`, whose failures are
:class:`nash.output.OutputError` naming the path.
"""

from __future__ import annotations

import os
from typing import Any

from ..output import OutputError

__all__ = ["ERROR_FLOOR", "FIGURE_DPI", "new_figure", "save_figure"]

#: Errors below this (zero for the reference's own row) are drawn at it on log axes.
ERROR_FLOOR = 1e-16
#: Resolution of every written figure (sizes are in inches, chosen for a page).
FIGURE_DPI = 110


def new_figure(width: float, height: float) -> Any:
    """A matplotlib ``Figure`` of ``width`` × ``height`` inches on an Agg canvas, constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Any, path: str | os.PathLike) -> None:
    """``fig.savefig(path)``, with failures as :class:`OutputError` naming the path."""
    try:
        fig.savefig(path, dpi=FIGURE_DPI)
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise OutputError(f"cannot write the plot file {str(path)!r}: {reason}") from None

