"""Both costs on a uniform grid of the box, with the admissible set marked.

The analyses of :mod:`nash.analysis` check what an optimiser returns against
every point of a grid (no grid point may dominate a frontier point, no grid
point may beat the ε of an ε-equilibrium), and start their optimisers from the
grid's best point so that the answer is global.  One vectorised evaluation of
the cost graphs gives ``J1`` and ``J2`` at every admissible point, and the costs
are NaN elsewhere.  Up to ``n = 8`` (:data:`model.admissible.DENSE_MAX_N`) ``ρ``
is computed at every point and decides; above, ``ρ`` (Arnoldi, the work of
many solves a point) is not computed on grids: each row's admissible intervals
(:func:`model.admissible_intervals`, the exact definiteness test) decide, and
only the points inside them are evaluated (a point outside D costs the
structured solver far more than one inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model import Game, cost_model

from ..best_response.curves import admissible_grid
from ..kkt import kkt_system
from ..names import MAX_GRID, MIN_GRID
from ..options import GRID_LIMIT_REASON, check_grid

__all__ = ["GRID_LIMIT_REASON", "MAX_GRID", "MIN_GRID", "CostGrid", "check_grid", "cost_grid"]


@dataclass(frozen=True)
class CostGrid:
    """``J1``, ``J2`` and ``ρ`` on the grid ``p[i]``, ``q[j]`` (arrays indexed ``[i, j]``).

    ``J1`` and ``J2`` are NaN outside the admissible set (``admissible`` false).
    ``rho`` is NaN everywhere above ``n = 8``, where it is not computed on grids
    (see the module's notes); ``inside`` marks the admissible points always.

    Attributes
    ----------
    p, q : numpy.ndarray
        The axes.
    J1, J2 : numpy.ndarray
        The costs, ``len(p) × len(q)``.
    rho : numpy.ndarray
        ``ρ`` at each point (NaN above ``n = 8``).
    inside : numpy.ndarray
        Boolean: the point is admissible.
    """

    p: np.ndarray
    q: np.ndarray
    J1: np.ndarray
    J2: np.ndarray
    rho: np.ndarray
    inside: np.ndarray

    @property
    def admissible(self) -> np.ndarray:
        """The same as :attr:`inside`."""
        return self.inside

    @property
    def P(self) -> np.ndarray:
        """``p`` broadcast to the grid's shape (a read-only view)."""
        return np.broadcast_to(self.p[:, None], self.J1.shape)

    @property
    def Q(self) -> np.ndarray:
        """``q`` broadcast to the grid's shape (a read-only view)."""
        return np.broadcast_to(self.q[None, :], self.J1.shape)


def cost_grid(
    game: Game,
    points: int = 101,
    sigma: str = "exact",
    truncation: int | None = None,
    p: np.ndarray | None = None,
    q: np.ndarray | None = None,
) -> CostGrid:
    """The costs on ``points × points`` uniform points of ``[0, 1]²`` (or on the given ``p``, ``q`` axes).

    Parameters
    ----------
    game : Game
        The game.
    points : int
        Points per axis of the uniform grid.
    sigma : str
        Σ∞ backend.
    truncation : int, optional
        ``t_p`` of the truncated backend.
    p, q : numpy.ndarray, optional
        The axes themselves (both given: ``points`` is not used).

    Returns
    -------
    CostGrid

    Raises
    ------
    OptionError
        ``points`` outside ``[MIN_GRID, MAX_GRID]``.

    Examples
    --------
    >>> from model import load_game
    >>> from nash.analysis.grid import cost_grid
    >>> g = cost_grid(load_game("examples/scalar.toml"), points=11)
    >>> g.J1.shape, bool(g.inside[0, 0]), bool(g.inside[-1, -1])
    ((11, 11), True, False)
    """
    if p is None or q is None:
        k = check_grid("grid", points)
        p = np.linspace(0.0, 1.0, k) if p is None else p
        q = np.linspace(0.0, 1.0, k) if q is None else q
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    cm = cost_model(game, sigma, truncation)
    P, Q = np.meshgrid(p, q, indexing="ij")
    edge = admissible_grid(cm.error_model, p, q)
    rho, inside = edge.rho, edge.inside
    with np.errstate(all="ignore"):
        J1 = np.full(P.shape, np.nan)
        J2 = np.full(P.shape, np.nan)
        k = int(inside.sum())
        if k:
            values = kkt_system(cm).costs_at(
                P[inside],
                Q[inside],
                f"a cost grid of {len(p)} x {len(q)} points",
                "fewer points (--points, --grid)",
            )
            J1[inside], J2[inside] = values[:, 0], values[:, 1]
    bad = inside & ~(np.isfinite(J1) & np.isfinite(J2))
    J1[bad] = np.nan
    J2[bad] = np.nan
    return CostGrid(p=p, q=q, J1=J1, J2=J2, rho=rho, inside=inside)
