"""Saddle-point controllers of the zero-sum game (paper Thm 1).

The generalised algebraic Riccati equation (GARE)

    A'P + PA + Q − P (B1 R1⁻¹ B1' − B2 R2⁻¹ B2') P = 0

is an ordinary CARE with ``B = [B1 B2]`` and the indefinite weight
``R = diag(R1, −R2)``; python-control's ``care`` solves it.  Because that call
can return a huge, meaningless matrix without complaint when the game has no
saddle point (python-control without slycot falls back to scipy and
returns ``X ≈ 3.5e16`` for the scalar example with ``R2 = 0.01``), every solution is verified here: residual,
symmetry, ``P ⪰ 0`` and a Hurwitz closed loop.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla

from .errors import GameError
from .game import Game

__all__ = ["GARE_RTOL", "HURWITZ_TOL", "SaddlePoint", "gare_residual", "saddle_point", "weight_difference"]

# Relative GARE residual accepted as a solution (relative to the size of the terms).
GARE_RTOL = 1e-8
# Largest real part of an eigenvalue accepted as "stable" (relative to |A|).
HURWITZ_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class SaddlePoint:
    """Saddle-point solution of the continuous-communication game.

    Attributes
    ----------
    P : ndarray
        Minimal PSD, stabilising solution of the GARE.
    Lambda1, Lambda2 : ndarray
        ``Λ_i = P B_i R_i⁻¹ B_i' P``.
    K1, K2 : ndarray
        Gains ``K_i = R_i⁻¹ B_i' P``; the controls are ``u_i = (−1)^i K_i x̂_i``.
    A_tilde : ndarray
        ``Ã = A − P⁻¹Λ1 + P⁻¹Λ2``, the estimators' drift between transmissions.
    J_star : float
        Game value with continuous communication, ``tr(P G G')``.
    gare_residual : float
        ``‖GARE(P)‖_F`` relative to the size of its terms.
    """

    P: np.ndarray
    Lambda1: np.ndarray
    Lambda2: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    A_tilde: np.ndarray
    J_star: float
    gare_residual: float

    @property
    def P_inv(self) -> np.ndarray:
        return np.linalg.inv(self.P)


def weight_difference(game: Game) -> np.ndarray:
    """``S = B1 R1⁻¹ B1' − B2 R2⁻¹ B2'``, the quadratic term of the GARE."""
    return game.B1 @ np.linalg.solve(game.R1, game.B1.T) - game.B2 @ np.linalg.solve(game.R2, game.B2.T)


def gare_residual(game: Game, P: np.ndarray) -> tuple[np.ndarray, float]:
    """The GARE residual at ``P`` and its Frobenius norm relative to the size of its terms."""
    S = weight_difference(game)
    terms = [game.A.T @ P, P @ game.A, game.Q, P @ S @ P]
    res = terms[0] + terms[1] + terms[2] - terms[3]
    scale = max(1.0, max(float(np.linalg.norm(t)) for t in terms))
    return res, float(np.linalg.norm(res)) / scale


def _solve_gare(game: Game) -> np.ndarray:
    import control

    B = np.hstack([game.B1, game.B2])
    R = sla.block_diag(game.R1, -game.R2)
    no_saddle = (
        "the zero-sum game has no saddle point with these weights: the GARE "
        "A'P + PA + Q - P(B1 R1^-1 B1' - B2 R2^-1 B2')P = 0 has no stabilising "
        "positive semidefinite solution"
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P, _, _ = control.care(game.A, B, game.Q, R)
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
        # slycot raises SlycotArithmeticError (an ArithmeticError), scipy LinAlgError or ValueError.
        raise GameError(f"{no_saddle} (Riccati solver: {type(exc).__name__}: {exc})") from None
    P = np.asarray(P, dtype=float)
    if not np.all(np.isfinite(P)):
        raise GameError(f"{no_saddle} (Riccati solver returned non-finite values)")
    P = 0.5 * (P + P.T)
    _, rel = gare_residual(game, P)
    if rel > GARE_RTOL:
        raise GameError(f"{no_saddle} (relative GARE residual {rel:.3g} > {GARE_RTOL:g})")
    eig_p = np.linalg.eigvalsh(P)
    if eig_p.min() < -1e-9 * max(1.0, eig_p.max()):
        raise GameError(f"{no_saddle} (solution has eigenvalue {eig_p.min():.6g} < 0)")
    closed = game.A - weight_difference(game) @ P
    if np.max(np.linalg.eigvals(closed).real) >= -HURWITZ_TOL * max(1.0, np.linalg.norm(game.A)):
        raise GameError(f"{no_saddle} (the closed loop A - (B1R1^-1B1' - B2R2^-1B2')P is not Hurwitz)")
    return P


@lru_cache(maxsize=64)
def saddle_point(game: Game) -> SaddlePoint:
    """Solve the GARE and return the saddle-point controllers.

    Parameters
    ----------
    game : Game

    Returns
    -------
    SaddlePoint

    Raises
    ------
    GameError
        If the GARE has no stabilising PSD solution (the zero-sum game has no
        saddle point with these weights) or the solution is singular
        (``P⁻¹`` is needed by the estimators).

    Examples
    --------
    >>> from model import Game
    >>> g = Game(A=1.5, B1=1, B2=0.5, G=4, Q=4, R1=1, R2=0.5,
    ...          lambda11=25, lambda12=17, lambda21=25, lambda22=15, h=0.01)
    >>> round(float(saddle_point(g).P[0, 0]), 4)  # 3 + sqrt(17)
    7.1231
    """
    P = _solve_gare(game)
    cond = np.linalg.cond(P)
    if not np.isfinite(cond) or cond > 1e12:
        raise GameError(
            f"the GARE solution P is singular (condition number {cond:.3g}); "
            "P^-1 is needed by the estimators, so (A, Q^1/2) must be observable"
        )
    K1 = np.linalg.solve(game.R1, game.B1.T @ P)
    K2 = np.linalg.solve(game.R2, game.B2.T @ P)
    L1 = P @ game.B1 @ K1
    L2 = P @ game.B2 @ K2
    L1, L2 = 0.5 * (L1 + L1.T), 0.5 * (L2 + L2.T)
    Pinv = np.linalg.inv(P)
    A_tilde = game.A - Pinv @ L1 + Pinv @ L2
    _, rel = gare_residual(game, P)
    out = SaddlePoint(
        P=P, Lambda1=L1, Lambda2=L2, K1=K1, K2=K2, A_tilde=A_tilde,
        J_star=float(np.trace(P @ game.G @ game.G.T)), gare_residual=rel,
    )
    for arr in (P, L1, L2, K1, K2, A_tilde):
        arr.setflags(write=False)
    return out
