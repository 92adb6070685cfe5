"""A sweep's equilibrium over its parameters (:class:`nash.sweeps.SweepSurface`) as a figure."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from model import OptionError

from ..names import SURFACE_STYLES
from .base import figure_axes

if TYPE_CHECKING:
    from ..sweeps import SweepSurface

__all__ = ["SURFACE_STYLES", "plot_surface"]


def plot_surface(
    surface: SweepSurface, ax: Any = None, style: str = "surface", title: str | None = None
) -> Any:
    """``p*`` and ``q*`` over the swept parameters of a sweep (:func:`nash.sweeps.read_surface`), as in the paper.

    Two swept parameters give two surfaces (or heat maps) over their grid; one
    gives two curves on one axes.  Each point shows its first equilibrium (the
    smallest ``p*``); points with more than one equilibrium are marked, and
    points with none or that failed are left blank.

    Parameters
    ----------
    surface : SweepSurface
    ax : matplotlib Axes (one parameter) or a sequence of two (two parameters), optional
        For ``style="surface"`` the two must be 3D axes (``projection="3d"``).  A new figure
        (10 × 4.3 in) if not given.
    style : {"surface", "heatmap"}
        Two parameters: surfaces or heat maps.
    title : str, optional
        The new figure's title (default: the parameters and the file).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    OptionError
        An unknown ``style``, or axes that do not fit the figure.
    """
    if style not in SURFACE_STYLES:
        raise OptionError(f"style must be one of {list(SURFACE_STYLES)}, got {style!r}")
    names = surface.names
    title = title or f"equilibrium over {' and '.join(names)}: {Path(surface.source).name}"
    if len(names) == 1:
        fig, (ax,), new = figure_axes(ax, 1, 1, 10.0, 4.3)
        x = surface.axes[0]
        for values, label in (
            (surface.p, "p* (player 1 does not transmit)"),
            (surface.q, "q* (player 2 does not transmit)"),
        ):
            ax.plot(x, values, marker=".", label=label)
        multi = surface.multiple
        if multi.any():
            ax.plot(x[multi], surface.p[multi], "kx", label="more than one equilibrium")
        ax.set_xlabel(names[0])
        ax.set_ylabel("probability of not transmitting")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        if new:
            fig.suptitle(title, fontsize=10)
        return fig
    three_d = style == "surface"
    fig, axes, new = figure_axes(ax, 1, 2, 10.0, 4.3, subplot_kw={"projection": "3d"} if three_d else {})
    if three_d and not all(hasattr(a, "plot_surface") for a in axes):
        raise OptionError(
            "style 'surface' draws into 3D axes: give axes made with projection='3d', or style='heatmap'"
        )
    X, Y = np.meshgrid(*surface.axes)
    multi = surface.multiple
    for a, Z, label in ((axes[0], surface.p, "p*"), (axes[1], surface.q, "q*")):
        if three_d:
            a.plot_surface(
                X, Y, np.ma.masked_invalid(Z), cmap="viridis", linewidth=0.2, edgecolor="k", antialiased=True
            )
            a.set_zlabel(label)
            a.view_init(elev=25, azim=-130)
        else:
            mesh = a.pcolormesh(X, Y, Z, cmap="viridis", shading="nearest")
            fig.colorbar(mesh, ax=a, label=label)
            if multi.any():
                a.plot(X[multi], Y[multi], "kx", ms=3, label="more than one equilibrium")
                a.legend(fontsize=7)
        a.set_xlabel(names[0])
        a.set_ylabel(names[1])
        a.set_title(label, fontsize=10)
    if new:
        fig.suptitle(title, fontsize=10)
    return fig
