"""The derivatives of the costs from the fixed-point equations of ∂Σ∞, solved densely in numpy.

No CasADi graph is involved: it is one of the independent sources of
:func:`nash.inspect_gradients` (docs/model.md §6).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from model import Game, ProblemSizeError, discretize
from model.stein import mask

from .checks import admissible_point, checked
from .results import SourceDerivatives

__all__ = ["SYLVESTER_MAX_N", "sylvester_derivatives", "sylvester_refusal"]

#: Largest n of the dense source: its vec system has (2n)² unknowns, a (2n)⁴-entry matrix
#: (n = 20: 1600 unknowns, 20 MB, about 3e9 flops to factor; the work grows as n⁶).
SYLVESTER_MAX_N = 20


def sylvester_refusal(n: int) -> str | None:
    """Why the dense source does not run for a game of size ``n`` (above :data:`SYLVESTER_MAX_N`), or ``None``.

    Parameters
    ----------
    n : int
        Dimension of the plant state.

    Returns
    -------
    str or None
        One line naming the size and the limit, or ``None`` when it runs.
    """
    if n <= SYLVESTER_MAX_N:
        return None
    return (
        f"n = {n} is too large for the dense Sylvester source: its vec system has (2n)^2 = {(2 * n) ** 2} "
        f"unknowns (it runs up to n = {SYLVESTER_MAX_N})"
    )


def sylvester_derivatives(game: Game, p: float, q: float) -> SourceDerivatives:
    """Derivatives from the fixed-point equations of ``∂Σ∞`` (paper App. III), in numpy.

    Parameters
    ----------
    game : Game
        The game.
    p, q : float
        A point of the admissible set.

    Returns
    -------
    SourceDerivatives

    Raises
    ------
    ProbabilityError, InadmissibleError
        ``(p, q)`` outside ``[0, 1]²`` or with ``ρ(p, q) ≥ 1``.
    ProblemSizeError
        ``n`` above :data:`SYLVESTER_MAX_N`.
    NumericalRangeError
        A derivative overflows double precision.

    Notes
    -----
    With ``L(X) = M ∘ (Φ X Φ')`` and ``B = Φ Σ∞ Φ' + W``, differentiating
    ``Σ∞ = M ∘ (Φ Σ∞ Φ' + W)`` gives, since ``M`` is bilinear in ``(p, q)``
    (``M_pp = M_qq = 0``),

    .. math::

        Σ_p &= L(Σ_p) + M_p ∘ B, \\qquad Σ_q = L(Σ_q) + M_q ∘ B, \\\\
        Σ_{pp} &= L(Σ_{pp}) + 2 M_p ∘ (Φ Σ_p Φ'), \\qquad
        Σ_{qq} = L(Σ_{qq}) + 2 M_q ∘ (Φ Σ_q Φ'), \\\\
        Σ_{pq} &= L(Σ_{pq}) + M_p ∘ (Φ Σ_q Φ') + M_q ∘ (Φ Σ_p Φ') + M_{pq} ∘ B,

    with ``M_p = [[1, q], [q, 0]]``, ``M_q = [[0, p], [p, 1]]``,
    ``M_pq = [[0, 1], [1, 0]]`` (blocks of ones).  Every equation has the
    same operator ``I − L``, whose matrix in row-major ``vec`` is
    ``I − diag(vec M)(Φ ⊗ Φ)``: it is LU-factored once.  Then, with
    ``c`` the cost scale,

    .. math::

        ∂J_1/∂p = tr(Λ̃ Σ_p) − c λ_{11}, \\quad ∂J_1/∂q = tr(Λ̃ Σ_q) − c λ_{12}, \\\\
        ∂J_2/∂p = tr(Λ̃ Σ_p) + c λ_{21}, \\quad ∂J_2/∂q = tr(Λ̃ Σ_q) + c λ_{22},

    and both Hessians equal ``[[tr Λ̃Σ_pp, tr Λ̃Σ_pq], [tr Λ̃Σ_pq, tr Λ̃Σ_qq]]``
    (the transmission terms are affine in ``(p, q)``).
    """
    why = sylvester_refusal(game.n)
    if why is not None:
        raise ProblemSizeError(why)
    p, q, rho = admissible_point(game, p, q)
    em = discretize(game)
    n, N = game.n, 2 * game.n
    Phi, W, Lt = em.Phi, em.W, em.Lambda_tilde
    one, zero = np.ones((n, n)), np.zeros((n, n))
    M = mask(p, q, n)
    M_p = np.block([[one, q * one], [q * one, zero]])
    M_q = np.block([[zero, p * one], [p * one, one]])
    M_pq = np.block([[zero, one], [one, zero]])
    # Row-major vec: vec(Φ X Φ') = (Φ ⊗ Φ) vec X.
    with np.errstate(all="ignore"):
        # 0 * Φ⊗Φ must stay 0 where the mask vanishes, even when Φ⊗Φ is huge.
        L = np.where(M.reshape(-1)[:, None] == 0.0, 0.0, M.reshape(-1)[:, None] * np.kron(Phi, Phi))
        lu = sla.lu_factor(np.eye(N * N) - L, check_finite=False)

    def solve(rhs: np.ndarray) -> np.ndarray:
        X = sla.lu_solve(lu, rhs.reshape(-1), check_finite=False).reshape(N, N)
        return 0.5 * (X + X.T)

    def F(X: np.ndarray) -> np.ndarray:
        return Phi @ X @ Phi.T

    def tr(X: np.ndarray) -> float:
        return float(np.sum(Lt * X))

    c = game.cost_scale
    with np.errstate(all="ignore"):
        S = solve(M * W)
        B = F(S) + W
        S_p, S_q = solve(M_p * B), solve(M_q * B)
        FS_p, FS_q = F(S_p), F(S_q)
        S_pp = solve(2.0 * M_p * FS_p)
        S_qq = solve(2.0 * M_q * FS_q)
        S_pq = solve(M_p * FS_q + M_q * FS_p + M_pq * B)
        t_p, t_q = tr(S_p), tr(S_q)
        H = np.array([[tr(S_pp), tr(S_pq)], [tr(S_pq), tr(S_qq)]])
    d = SourceDerivatives(
        source="sylvester",
        label="sylvester [dense numpy]",
        dJ1_dp=t_p - c * game.lambda11,
        dJ1_dq=t_q - c * game.lambda12,
        dJ2_dp=t_p + c * game.lambda21,
        dJ2_dq=t_q + c * game.lambda22,
        hess_J1=H,
        hess_J2=H.copy(),
    )
    return checked(game, p, q, rho, d)
