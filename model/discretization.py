"""Exact discretisation of the estimation-error model.

Between transmissions the errors ``e = [x − x̂1; x − x̂2]`` obey
``de = Ā e dt + Ḡ dW``.  Over one step ``h`` this gives ``Φ = e^{Āh}``, the
noise covariance ``W``, the averaged weight ``Λ̃ = Λ̄(h)/h`` and the constant
``φ(h)/h``, all computed here from block-matrix exponentials (Van Loan, 1978),
so no quadrature is involved.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla

from .game import Game
from .riccati import SaddlePoint, saddle_point

__all__ = ["ErrorModel", "discretize", "error_drift"]


@dataclass(frozen=True, eq=False)
class ErrorModel:
    """The discretised error model of one game.

    Attributes
    ----------
    A_bar, G_bar : ndarray
        Continuous error dynamics ``de = Ā e dt + Ḡ dW`` (2n×2n, 2n×n_w).
    Phi : ndarray
        ``Φ = e^{Āh}``.
    W : ndarray
        ``W = ∫_0^h e^{Ās} Ḡ Ḡ' e^{Ā's} ds``; the paper's ``G̃1, G̃2, G̃3`` are the
        blocks ``W11, W12, W22``.
    Lambda : ndarray
        ``Λ = diag(Λ1, −Λ2)``.
    Lambda_bar, Lambda_tilde : ndarray
        ``Λ̄(h) = ∫_0^h e^{Ā's} Λ e^{Ās} ds`` and ``Λ̃ = Λ̄(h)/h``.
    phi_over_h : float
        ``φ(h)/h`` with ``φ(h) = ∫_0^h tr(Λ W(t)) dt``.
    J_star, J_tilde_star : float
        ``J* = tr(PGG')`` and ``J̃* = J* + φ(h)/h``.
    """

    n: int
    h: float
    method: str
    A_bar: np.ndarray
    G_bar: np.ndarray
    Phi: np.ndarray
    W: np.ndarray
    Lambda: np.ndarray
    Lambda_bar: np.ndarray
    Lambda_tilde: np.ndarray
    phi: float
    phi_over_h: float
    J_star: float
    J_tilde_star: float

    @property
    def W11(self) -> np.ndarray:
        return self.W[: self.n, : self.n]

    @property
    def W12(self) -> np.ndarray:
        return self.W[: self.n, self.n :]

    @property
    def W22(self) -> np.ndarray:
        return self.W[self.n :, self.n :]

    def Phi_block(self, i: int, j: int) -> np.ndarray:
        """Block ``Φ_ij`` (i, j in {1, 2})."""
        n = self.n
        return self.Phi[(i - 1) * n : i * n, (j - 1) * n : j * n]


def error_drift(game: Game, saddle: SaddlePoint | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(Ā, Ḡ, Λ)`` of the continuous error model."""
    s = saddle or saddle_point(game)
    Pinv = s.P_inv
    A = game.A
    A_bar = np.block([[A + Pinv @ s.Lambda2, -Pinv @ s.Lambda2],
                      [Pinv @ s.Lambda1, A - Pinv @ s.Lambda1]])
    G_bar = np.vstack([game.G, game.G])
    Lam = sla.block_diag(s.Lambda1, -s.Lambda2)
    return A_bar, G_bar, Lam


def _van_loan_gramian(F: np.ndarray, V: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{Fh}, ∫_0^h e^{Fs} V e^{F's} ds)`` from one block exponential."""
    N = F.shape[0]
    C = np.block([[-F, V], [np.zeros((N, N)), F.T]])
    E = sla.expm(C * h)
    expF = E[N:, N:].T
    return expF, expF @ E[:N, N:]


def _phi_integral(A_bar: np.ndarray, GG: np.ndarray, Lam: np.ndarray, h: float) -> float:
    """``φ(h) = ∫_0^h tr(Λ W(t)) dt`` exactly.

    ``W(t)`` solves the linear ODE ``W' = ĀW + WĀ' + ḠḠ'`` with ``W(0) = 0``;
    appending the integrator ``φ' = tr(ΛW)`` and a constant state gives one
    linear system whose exponential at ``h`` contains ``φ(h)``.
    """
    N = A_bar.shape[0]
    I = np.eye(N)
    K = np.kron(A_bar, I) + np.kron(I, A_bar)  # row-major vec of ĀW + WĀ'
    dim = N * N + 2
    C = np.zeros((dim, dim))
    C[: N * N, : N * N] = K
    C[: N * N, -1] = GG.ravel()
    C[N * N, : N * N] = Lam.T.ravel()  # tr(ΛW) = vec(Λ')·vec(W)
    z = sla.expm(C * h)[:, -1]
    return float(z[N * N])


@lru_cache(maxsize=64)
def discretize(game: Game) -> ErrorModel:
    """Discretise the error model of ``game`` with step ``game.h``.

    With ``game.discretization == "euler"``: ``Φ ≈ I + hĀ``, ``W ≈ hḠḠ'``,
    ``Λ̃ ≈ Λ`` and ``φ(h)/h ≈ h tr(ΛḠḠ')/2`` (the leading term of the exact
    value; it vanishes as h → 0).

    Returns
    -------
    ErrorModel

    Raises
    ------
    GameError
        If the game has no saddle point (see :func:`saddle_point`).
    """
    s = saddle_point(game)
    A_bar, G_bar, Lam = error_drift(game, s)
    h = game.h
    N = A_bar.shape[0]
    GG = G_bar @ G_bar.T
    if game.discretization == "exact":
        Phi, W = _van_loan_gramian(A_bar, GG, h)
        _, Lam_bar = _van_loan_gramian(A_bar.T, Lam, h)
        phi = _phi_integral(A_bar, GG, Lam, h)
    else:
        Phi = np.eye(N) + h * A_bar
        W = h * GG
        Lam_bar = h * Lam
        phi = 0.5 * h * h * float(np.trace(Lam @ GG))
    W = 0.5 * (W + W.T)
    Lam_bar = 0.5 * (Lam_bar + Lam_bar.T)
    model = ErrorModel(
        n=game.n, h=h, method=game.discretization, A_bar=A_bar, G_bar=G_bar,
        Phi=Phi, W=W, Lambda=Lam, Lambda_bar=Lam_bar, Lambda_tilde=Lam_bar / h,
        phi=phi, phi_over_h=phi / h, J_star=s.J_star, J_tilde_star=s.J_star + phi / h,
    )
    for arr in (A_bar, G_bar, Phi, W, Lam, Lam_bar, model.Lambda_tilde):
        arr.setflags(write=False)
    return model
