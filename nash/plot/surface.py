"""A sweep's CSV (:func:`nash.sweep`) as a figure: ``p*`` and ``q*`` over the swept parameters."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from model import OptionError

from ..output import check_output_path
from ..sweeps import SweepFileError, read_rows
from .base import new_figure, save_figure

__all__ = ["SURFACE_STYLES", "plot_surface"]

SURFACE_STYLES = ("surface", "heatmap")


def plot_surface(sweep_csv: str | os.PathLike, path: str | os.PathLike, style: str = "surface") -> Path:
    """``p*`` and ``q*`` over the swept parameters of a sweep CSV (:func:`nash.sweep`), as in the paper.

    Two swept parameters give two surfaces (or heat maps) over their grid;
    one gives two curves.  Each point shows its first equilibrium (the
    smallest ``p*``, ``k = 0``); points with more than one equilibrium are
    marked, and points with none or that failed are left blank.

    Raises
    ------
    SweepFileError
        Not a sweep CSV, or no point with an equilibrium.
    OptionError
        Three or more swept parameters, or an unknown ``style``.
    OutputError
        The image cannot be written.
    """
    if style not in SURFACE_STYLES:
        raise OptionError(f"style must be one of {list(SURFACE_STYLES)}, got {style!r}")
    path = check_output_path(path, "plot file", plot=True)
    names, rows = read_rows(sweep_csv)
    if len(names) not in (1, 2):
        raise OptionError(f"a surface needs one or two swept parameters; {sweep_csv} sweeps {len(names)} "
                          f"({', '.join(names)})")
    first = [r for r in rows if r["k"] == 0]
    if not any(math.isfinite(r["p"]) for r in first):
        raise SweepFileError(f"{sweep_csv} has no point with a certified equilibrium to draw")
    axes_values = [sorted({r[n] for r in first}) for n in names]
    title = f"equilibrium over {' and '.join(names)}: {Path(sweep_csv).name}"
    fig = new_figure(10.0, 4.3)
    if len(names) == 1:
        x = np.array(axes_values[0])
        by = {r[names[0]]: r for r in first}
        ax = fig.add_subplot()
        for key, label in (("p", "p* (player 1 does not transmit)"), ("q", "q* (player 2 does not transmit)")):
            ax.plot(x, [by[v][key] for v in x], marker=".", label=label)
        multi = [v for v in x if by[v]["n_equilibria"] > 1]
        if multi:
            ax.plot(multi, [by[v]["p"] for v in multi], "kx", label="more than one equilibrium")
        ax.set_xlabel(names[0])
        ax.set_ylabel("probability of not transmitting")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        fig.suptitle(title, fontsize=10)
        save_figure(fig, path)
        return path
    xs, ys = (np.array(v) for v in axes_values)
    grids = {key: np.full((len(ys), len(xs)), np.nan) for key in ("p", "q", "n")}
    ix, iy = {v: i for i, v in enumerate(xs)}, {v: i for i, v in enumerate(ys)}
    for r in first:
        i, j = iy[r[names[1]]], ix[r[names[0]]]
        grids["p"][i, j], grids["q"][i, j], grids["n"][i, j] = r["p"], r["q"], r["n_equilibria"]
    X, Y = np.meshgrid(xs, ys)
    for k, (key, label) in enumerate((("p", "p*"), ("q", "q*"))):
        Z = grids[key]
        if style == "surface":
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            ax.plot_surface(X, Y, np.ma.masked_invalid(Z), cmap="viridis", linewidth=0.2, edgecolor="k",
                            antialiased=True)
            ax.set_zlabel(label)
            ax.view_init(elev=25, azim=-130)
        else:
            ax = fig.add_subplot(1, 2, k + 1)
            mesh = ax.pcolormesh(X, Y, Z, cmap="viridis", shading="nearest")
            fig.colorbar(mesh, ax=ax, label=label)
            multi = grids["n"] > 1
            if multi.any():
                ax.plot(X[multi], Y[multi], "kx", ms=3, label="more than one equilibrium")
                ax.legend(fontsize=7)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_title(label, fontsize=10)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return path
