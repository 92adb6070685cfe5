"""The cost landscape: both costs over the box, the admissible set and the certified equilibria.

:func:`cost_landscape` is :func:`nash.analysis.grid.cost_grid` on a uniform grid
of ``[0, 1]²`` together with the certified equilibria of :func:`nash.solve`:
what the landscape figure (:func:`nash.plot.plot_landscape`) draws.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game
from model.sigma import resolve_sigma, resolve_truncation

from ..equilibrium import solve
from .grid import CostGrid, check_grid, cost_grid
from .results import finite_or_none

__all__ = ["DEFAULT_LANDSCAPE_POINTS", "CostLandscape", "cost_landscape"]

#: Points per axis of a landscape, by default.
DEFAULT_LANDSCAPE_POINTS = 101


@dataclass(frozen=True, eq=False)
class CostLandscape:
    """``J1``, ``J2`` and ``ρ`` on a grid of the box, the admissible set and the certified equilibria.

    Attributes
    ----------
    grid : CostGrid
        ``p``, ``q`` (the axes), ``J1``, ``J2``, ``rho`` and ``admissible``, arrays indexed
        ``[i, j]`` for ``(p[i], q[j])``; the costs are NaN outside the admissible set, ``rho``
        NaN everywhere above ``n = 8``.
    equilibria : tuple of (p, q, J1, J2)
    sigma : str
    truncation : int or None
    wall_time_s : float
    """

    grid: CostGrid
    equilibria: tuple[tuple[float, float, float, float], ...]
    sigma: str
    truncation: int | None
    wall_time_s: float

    @property
    def p(self) -> np.ndarray:
        return self.grid.p

    @property
    def q(self) -> np.ndarray:
        return self.grid.q

    @property
    def J1(self) -> np.ndarray:
        return self.grid.J1

    @property
    def J2(self) -> np.ndarray:
        return self.grid.J2

    @property
    def rho(self) -> np.ndarray:
        return self.grid.rho

    @property
    def admissible(self) -> np.ndarray:
        return self.grid.admissible

    def to_dict(self) -> dict[str, Any]:
        """The landscape as plain values (JSON-ready).

        Returns
        -------
        dict
            ``p``, ``q`` (the axes), ``J1``, ``J2`` (rows over ``p``, ``None``
            outside ``D``), ``rho`` (``None`` when not computed),
            ``admissible``, ``equilibria`` (``{p, q, J1, J2}`` each),
            ``sigma``, ``truncation`` and ``wall_time_s``.
        """

        def rows(a: np.ndarray) -> list[list[float | None]]:
            return [[finite_or_none(v) for v in row] for row in a]

        rho = rows(self.rho) if np.isfinite(self.rho).any() else None
        return {
            "p": self.p.tolist(),
            "q": self.q.tolist(),
            "J1": rows(self.J1),
            "J2": rows(self.J2),
            "rho": rho,
            "admissible": self.admissible.tolist(),
            "equilibria": [{"p": p, "q": q, "J1": a, "J2": b} for p, q, a, b in self.equilibria],
            "sigma": self.sigma,
            "truncation": self.truncation,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """The grid, the range of both costs over the admissible points, and the equilibria.

        Parameters
        ----------
        game_name : str, optional
            A first line ``game: NAME`` (the file the game came from).

        Returns
        -------
        str
        """
        lines = [] if game_name is None else [f"game: {game_name}"]
        ok = self.admissible & np.isfinite(self.J1) & np.isfinite(self.J2)
        k = len(self.p)
        lines.append(
            f"cost landscape on a {k}x{len(self.q)} grid of [0, 1]^2: {int(self.admissible.sum())} points "
            "admissible"
        )
        if ok.any():
            for name, J in (("J1", self.J1), ("J2", self.J2)):
                lines.append(
                    f"  {name} from {np.min(J[ok]):.8g} to {np.max(J[ok]):.8g} over the admissible points"
                )
        for p, q, J1, J2 in self.equilibria:
            lines.append(f"  certified equilibrium p = {p:.6f}  q = {q:.6f}   J1 = {J1:.8g}  J2 = {J2:.8g}")
        if not self.equilibria:
            lines.append("  no certified equilibrium")
        lines.append(f"  wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)


def cost_landscape(
    game: Game, points: int = DEFAULT_LANDSCAPE_POINTS, sigma: str = "auto", truncation: int | None = None
) -> CostLandscape:
    """Both costs on ``points × points`` uniform points of ``[0, 1]²``, with the certified equilibria.

    Parameters
    ----------
    game : Game
    points : int
        Points per axis (in ``[MIN_GRID, MAX_GRID]`` of :mod:`nash.analysis.grid`).
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.

    Returns
    -------
    CostLandscape

    Raises
    ------
    OptionError
        A grid too fine or too coarse, or a bad backend.

    Examples
    --------
    >>> from model import load_game
    >>> land = cost_landscape(load_game("examples/scalar.toml"), 21)     # doctest: +SKIP
    >>> land.J1.shape, len(land.equilibria)                              # doctest: +SKIP
    """
    t0 = time.perf_counter()
    k = check_grid("points", points)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    g = cost_grid(game, k, sigma, truncation)
    eqs = tuple(
        (e.p, e.q, e.J1, e.J2)
        for e in solve(game, sigma=sigma, truncation=truncation).equilibria
        if e.certified
    )
    return CostLandscape(
        grid=g, equilibria=eqs, sigma=sigma, truncation=truncation, wall_time_s=time.perf_counter() - t0
    )
