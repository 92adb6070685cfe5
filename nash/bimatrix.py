"""Mixed equilibria of finite restrictions of the game: a strategically zero-sum bimatrix game.

On any finite sets of strategies (probabilities on a grid, periods and offsets)
``J1 − J2 = c(λ11 + λ21) r1 + c(λ12 + λ22) r2`` is the communication bill alone
(the estimation part ``E`` of both costs is the same), a part of player 1's
strategy plus a part of player 2's.  Terms that depend only on the opponent's
strategy move no best response, so the bimatrix game ``(−J1, J2)`` has the
equilibria of the zero-sum game whose payoff to player 1 is

    Z = −E − c λ11 r1 + c λ22 r2,

a linear program (``nashpy``'s ``linear_program``).  :func:`zero_sum_mixed`
solves it from the two cost matrices and the rates of each strategy, and
checks the answer on the bimatrix game itself.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["BimatrixSolution", "zero_sum_mixed"]


@dataclass(frozen=True, eq=False)
class BimatrixSolution:
    """A mixed equilibrium of a strategically zero-sum bimatrix game, with its checks.

    Attributes
    ----------
    x, y : ndarray
        The players' mixed strategies over their rows and columns.
    J1, J2 : float
        Expected costs.
    gap : float
        The largest gain of a pure deviation in the bimatrix game itself (zero to rounding).
    lower, upper : float
        The pure max-min and min-max of the strategic part ``V = −Z`` (player 1 minimises it,
        player 2 maximises it): ``upper > lower`` certifies that the finite game has no pure equilibrium.
    """

    x: np.ndarray
    y: np.ndarray
    J1: float
    J2: float
    gap: float
    lower: float
    upper: float


def zero_sum_mixed(
    E: np.ndarray, own1: np.ndarray, own2: np.ndarray, J1: np.ndarray, J2: np.ndarray
) -> BimatrixSolution:
    """The mixed equilibrium of the bimatrix game ``(−J1, J2)`` (see the module docstring).

    Parameters
    ----------
    E : ndarray
        The estimation part both costs share, rows player 1's strategies, columns player 2's.
    own1 : ndarray
        ``c λ11 r1`` of each row: player 1's own bill.
    own2 : ndarray
        ``c λ22 r2`` of each column: player 2's own bill.
    J1, J2 : ndarray
        The players' costs (``E`` plus the bills), every entry finite: the equilibrium is checked on them.

    Returns
    -------
    BimatrixSolution

    Examples
    --------
    Matching pennies, written as an estimation part with no bills:

    >>> import numpy as np
    >>> E = np.array([[1.0, -1.0], [-1.0, 1.0]])
    >>> s = zero_sum_mixed(E, np.zeros(2), np.zeros(2), E, E)
    >>> s.x.round(6).tolist(), s.y.round(6).tolist(), round(s.gap, 12)
    ([0.5, 0.5], [0.5, 0.5], 0.0)
    """
    import nashpy

    Z = (
        -np.asarray(E, dtype=float)
        - np.asarray(own1, dtype=float)[:, None]
        + np.asarray(own2, dtype=float)[None, :]
    )
    scale = max(1.0, float(np.max(np.abs(Z))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x, y = nashpy.Game(Z / scale).linear_program()
    x = np.clip(np.asarray(x, dtype=float), 0.0, None)
    y = np.clip(np.asarray(y, dtype=float), 0.0, None)
    x, y = x / x.sum(), y / y.sum()
    # The bimatrix game's own deviation gains at (x, y), on the payoffs -J1, J2 themselves.
    u1 = -J1 @ y
    u2 = x @ J2
    gap = max(float(np.max(u1) - x @ u1), float(np.max(u2) - u2 @ y))
    lower = float(np.max(np.min(-Z, axis=0)))  # player 2's guaranteed value of V, pure strategies
    upper = float(np.min(np.max(-Z, axis=1)))
    return BimatrixSolution(
        x=x, y=y, J1=float(x @ J1 @ y), J2=float(x @ J2 @ y), gap=gap, lower=lower, upper=upper
    )
