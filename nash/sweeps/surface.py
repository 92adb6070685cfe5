"""A sweep's equilibrium over its parameters: the CSV of :func:`nash.sweep` read into grids of ``p*`` and ``q*``.

:func:`read_surface` reads the rows (:func:`nash.sweeps.read_rows`), keeps each
point's first equilibrium (the smallest ``p*``, ``k = 0``) and lays ``p*``,
``q*`` and the number of equilibria out on the grid of the one or two swept
parameters: what the surface figure (:func:`nash.plot.plot_surface`) draws.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from model import OptionError

from .store import SweepFileError, read_rows

__all__ = ["SweepSurface", "read_surface"]


def _finite_rows(a: np.ndarray) -> list:
    if a.ndim == 1:
        return [float(v) if math.isfinite(v) else None for v in a]
    return [_finite_rows(row) for row in a]


@dataclass(frozen=True, eq=False)
class SweepSurface:
    """``p*``, ``q*`` and the number of equilibria on the grid of a sweep's one or two parameters.

    Attributes
    ----------
    source : str
        The CSV read.
    names : tuple of str
        The swept parameters, one or two.
    axes : tuple of ndarray
        Each parameter's values, sorted.
    p, q, n_equilibria : ndarray
        Indexed ``[i]`` (one parameter) or ``[j, i]`` (two: ``j`` along the second parameter, ``i``
        along the first, as ``numpy.meshgrid`` lays them out): the first equilibrium of each point
        (``k = 0``); ``p``, ``q`` NaN where the point has none or failed, all three NaN where the
        CSV has no row for the point (a sweep not finished).
    """

    source: str
    names: tuple[str, ...]
    axes: tuple[np.ndarray, ...]
    p: np.ndarray
    q: np.ndarray
    n_equilibria: np.ndarray

    @property
    def multiple(self) -> np.ndarray:
        """Where a point has more than one equilibrium."""
        with np.errstate(invalid="ignore"):
            return self.n_equilibria > 1

    def to_dict(self) -> dict[str, Any]:
        """The surface as plain values (JSON-ready).

        Returns
        -------
        dict
            ``source``, ``names``, ``axes`` (lists), and ``p``, ``q``,
            ``n_equilibria`` as nested lists laid out as the arrays, ``None``
            where they are NaN.
        """
        return {
            "source": self.source,
            "names": list(self.names),
            "axes": [a.tolist() for a in self.axes],
            "p": _finite_rows(self.p),
            "q": _finite_rows(self.q),
            "n_equilibria": _finite_rows(self.n_equilibria),
        }

    def format(self) -> str:
        """The grid, how many points have a certified equilibrium, and the range of ``p*`` and ``q*``.

        Returns
        -------
        str
        """
        grid = " x ".join(f"{n} ({len(a)})" for n, a in zip(self.names, self.axes))
        ok = np.isfinite(self.p)
        lines = [
            f"sweep {self.source}: {grid} = {self.p.size} points, {int(ok.sum())} with a certified equilibrium"
        ]
        if ok.any():
            lines.append(
                f"  p* from {np.nanmin(self.p):.6g} to {np.nanmax(self.p):.6g}, q* from "
                f"{np.nanmin(self.q):.6g} to {np.nanmax(self.q):.6g}; more than one equilibrium at "
                f"{int(self.multiple.sum())} points"
            )
        return "\n".join(lines)


def read_surface(sweep_csv: str | os.PathLike) -> SweepSurface:
    """``p*``, ``q*`` over the swept parameters of a sweep CSV (:func:`nash.sweep`).

    Parameters
    ----------
    sweep_csv : str or path
        A CSV written by :func:`nash.sweep` (``ccgame sweep``).

    Returns
    -------
    SweepSurface

    Raises
    ------
    SweepFileError
        Not a sweep CSV, or no point with an equilibrium.
    OptionError
        Three or more swept parameters.

    Examples
    --------
    >>> s = read_surface("s.csv")          # doctest: +SKIP
    >>> s.names, s.p.shape                 # doctest: +SKIP
    """
    names, rows = read_rows(sweep_csv)
    if len(names) not in (1, 2):
        raise OptionError(
            f"a surface needs one or two swept parameters; {sweep_csv} sweeps {len(names)} "
            f"({', '.join(names)})"
        )
    first = [r for r in rows if r["k"] == 0]
    if not any(math.isfinite(r["p"]) for r in first):
        raise SweepFileError(f"{sweep_csv} has no point with a certified equilibrium to draw")
    axes = tuple(np.array(sorted({r[n] for r in first})) for n in names)
    shape = tuple(len(a) for a in reversed(axes))
    grids = {key: np.full(shape, np.nan) for key in ("p", "q", "n_equilibria")}
    at = [{v: i for i, v in enumerate(a)} for a in axes]
    for r in first:
        idx = tuple(at[d][r[names[d]]] for d in reversed(range(len(names))))
        for key, values in grids.items():
            values[idx] = r[key]
    return SweepSurface(
        source=str(Path(sweep_csv)),
        names=tuple(names),
        axes=axes,
        p=grids["p"],
        q=grids["q"],
        n_equilibria=grids["n_equilibria"],
    )
