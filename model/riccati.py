"""Saddle-point controllers of the zero-sum game (paper Thm 1).

The generalised algebraic Riccati equation (GARE)

    A'P + PA + Q − P (B1 R1⁻¹ B1' − B2 R2⁻¹ B2') P = 0

is an ordinary CARE with ``B = [B1 B2]`` and the indefinite weight
``R = diag(R1, −R2)``; python-control's ``care`` solves it.  Because that call
can return a huge, meaningless matrix without complaint when the game has no
saddle point (python-control without slycot falls back to scipy, which does
so for the scalar example with ``R2 = 0.01``), every solution is verified: residual,
symmetry, ``P ⪰ 0`` and a Hurwitz closed loop.

The equation is handed to the solver in a rescaled form whose coefficients
are all of order one (:func:`_scaled_problem`), so weights spanning hundreds
of orders of magnitude are solved too; a quantity that does not fit in double
precision raises :class:`~model.errors.NumericalRangeError` naming it.

From :data:`SIGN_MIN_N` states on, the first attempt is the matrix sign function of the
Hamiltonian (:func:`sign_function_care`): a few inversions of a 2n×2n matrix, where the
QZ algorithm of ``care`` on the (2n + m)-dimensional pencil costs about ten times more
(35 s against 3 s at n = 700).  Its answer is verified like every other.  Where it passes,
python-control is not imported at all, which saves a whole process 1.4–2.3 s (the import's
time on the 2-core test machine; the solve itself takes 0.01–0.2 s at n = 50–100 either way).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from .cache import CACHE
from .errors import GameError, NumericalRangeError
from .game import Game

__all__ = [
    "GARE_RTOL",
    "HURWITZ_TOL",
    "ArrayRecord",
    "SaddlePoint",
    "fields_from_arrays",
    "gare_residual",
    "saddle_point",
    "scaled_norm",
    "sign_function_care",
    "weight_difference",
]

#: Relative GARE residual accepted as a solution (relative to the size of the terms).
GARE_RTOL = 1e-8
#: Largest real part of an eigenvalue accepted as "stable" (relative to ``|A|``).
HURWITZ_TOL = 1e-9
#: Smallest eigenvalue of ``P`` accepted as rounding of a PSD matrix (relative to the largest).
PSD_RTOL = 1e-9
#: Largest condition number of ``P`` accepted: the estimators need ``P⁻¹``.
P_COND_MAX = 1e12
#: From this many states on, the GARE is first solved by the matrix sign function (below, the
#: QZ solvers come first: they have no trouble with eigenvalues near the imaginary axis).
SIGN_MIN_N = 20
#: Largest number of Newton steps of the sign iteration (it converges in about 10; with
#: eigenvalues on or near the imaginary axis it does not converge at all).
SIGN_MAX_ITER = 40
#: After this many steps an iteration whose relative change is still above 1e-6 has stalled.
SIGN_STALL_ITER = 20
#: Relative change of the iterate at which the sign iteration has converged.
SIGN_RTOL = 1e-12
#: Largest n at which the QZ solvers are tried after the sign function failed: above it they
#: would take minutes (their cost grows like (2n + m)³), and the sign function's failure is
#: the answer (with its reason).
QZ_MAX_N = 400


class ArrayRecord:
    """A frozen dataclass of arrays and scalars that the disk cache stores field by field
    (:mod:`model.persistent`): :class:`SaddlePoint`, :class:`model.ErrorModel`."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fields as arrays, for the disk cache.

        Returns
        -------
        dict of str to numpy.ndarray
        """
        return {name: np.asarray(value) for name, value in self.__dict__.items()}

    @classmethod
    def from_arrays(cls, values: dict[str, np.ndarray]) -> Any:
        """The record :meth:`to_arrays` wrote, its arrays read-only (:func:`fields_from_arrays`).

        Parameters
        ----------
        values : dict of str to numpy.ndarray
            The arrays by field name.

        Returns
        -------
        ArrayRecord
            An instance of the class it is called on.
        """
        return cls(**fields_from_arrays(values))


@dataclass(frozen=True, eq=False)
class SaddlePoint(ArrayRecord):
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
        """``P⁻¹`` (computed on each access)."""
        return np.linalg.inv(self.P)


def weight_difference(game: Game) -> np.ndarray:
    """``S = B1 R1⁻¹ B1' − B2 R2⁻¹ B2'``, the quadratic term of the GARE.

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    numpy.ndarray
        ``S``, n×n, symmetric up to rounding.
    """
    return game.B1 @ np.linalg.solve(game.R1, game.B1.T) - game.B2 @ np.linalg.solve(game.R2, game.B2.T)


def gare_residual(game: Game, P: np.ndarray) -> tuple[np.ndarray, float]:
    """The GARE residual at ``P`` and its Frobenius norm relative to the size of its terms.

    Parameters
    ----------
    game : Game
        The game.
    P : numpy.ndarray
        A candidate solution, n×n.

    Returns
    -------
    residual : numpy.ndarray
        ``A'P + PA + Q − P S P``.
    relative : float
        ``‖residual‖_F`` divided by the largest norm of the four terms.
    """
    S = weight_difference(game)
    terms = [game.A.T @ P, P @ game.A, game.Q, P @ S @ P]
    res = terms[0] + terms[1] + terms[2] - terms[3]
    scale = max(scaled_norm(t) for t in terms) or 1.0
    return res, scaled_norm(res) / scale


_NO_SADDLE = (
    "the zero-sum game has no saddle point with these weights: the GARE "
    "A'P + PA + Q - P(B1 R1^-1 B1' - B2 R2^-1 B2')P = 0 has no stabilising "
    "positive semidefinite solution"
)


def _finite_weight_difference(game: Game) -> np.ndarray:
    """:func:`weight_difference`, or :class:`NumericalRangeError` naming the term that overflows."""
    with np.errstate(all="ignore"):
        terms = {
            "B1 R1^-1 B1'": game.B1 @ np.linalg.solve(game.R1, game.B1.T),
            "B2 R2^-1 B2'": game.B2 @ np.linalg.solve(game.R2, game.B2.T),
        }
    for name, term in terms.items():
        if not np.all(np.isfinite(term)):
            i = name[1]
            raise NumericalRangeError(
                f"{name} is not finite: the entries of B{i} (largest |B{i}| = "
                f"{float(np.max(np.abs(getattr(game, 'B' + i)))):.3g}) are too large, or R{i} too small, for "
                "double precision; rescale the controls"
            )
    S = terms["B1 R1^-1 B1'"] - terms["B2 R2^-1 B2'"]
    return 0.5 * (S + S.T)


def _scaled_problem(
    game: Game, S: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A well-scaled CARE equivalent to the GARE: ``(c, A/a, B̂, Q σ/a², R̂)`` with ``P = c X``.

    With ``S = V diag(d) V'``, ``σ = max |d|``, ``B̂ = V |d/σ|^½`` and
    ``R̂ = diag(sign d)``, the GARE multiplied by ``σ/a²`` and written for
    ``X = (σ/a) P`` is ``(A/a)'X + X(A/a) + Qσ/a² − X (S/σ) X = 0``.  Choosing
    ``a = max(‖A‖, (‖Q‖σ)^½)`` (the scale of the Hamiltonian's eigenvalues)
    makes every coefficient at most 1 and ``R̂`` perfectly conditioned, so
    weights spanning hundreds of orders of magnitude (``R1 = 1e-150``,
    ``Q = 4e150``) are solved as accurately as the paper's examples; the
    unscaled call fails on them (scipy: "numerically singular", or a
    residual of 100 %).
    """
    d, V = np.linalg.eigh(S)
    keep = d != 0.0
    sigma = float(np.max(np.abs(d)))
    # In logarithms: |Q| itself may be near the largest double.
    log_a = max(_log_norm(game.A), 0.5 * (_log_norm(game.Q) + math.log(sigma)))
    if log_a == -math.inf:  # A = 0 and Q = 0: any scale will do (P = 0 is then checked and refused)
        log_a = 0.0
    a = math.exp(log_a)
    # P ~ (a/σ) X with X of order one, and the GARE's terms ~ a²/σ: both must be doubles.
    log_P = log_a - math.log(sigma)
    log_terms = 2.0 * log_a - math.log(sigma)
    if not (log_P < _LOG_MAX_FLOAT and log_terms < _LOG_MAX_FLOAT - 2.0):
        raise NumericalRangeError(
            f"the GARE does not fit in double precision: its solution P is of order |A|/|S| or (|Q|/|S|)^1/2 "
            f"= e^{log_P:.4g} and its terms A'P, P S P of order e^{log_terms:.4g} (largest |A| = "
            f"{float(np.max(np.abs(game.A))):.3g}, |Q| = {float(np.max(np.abs(game.Q))):.3g}, "
            f"|S| = {sigma:.3g}, S = B1R1^-1B1' - B2R2^-1B2'); the largest double is about "
            f"e^{_LOG_MAX_FLOAT:.1f}; rescale A, B1, B2, Q, R1, R2"
        )
    with np.errstate(under="ignore"):
        B_hat = V[:, keep] * np.sqrt(np.abs(d[keep]) / sigma)
        Q_hat = game.Q * (sigma / a) / a
    R_hat = np.diag(np.sign(d[keep]))
    return a / sigma, game.A / a, B_hat, Q_hat, R_hat


_LOG_MAX_FLOAT = math.log(np.finfo(float).max)


def _log_norm(M: np.ndarray) -> float:
    """``log ‖M‖_F`` without overflow (``−inf`` for a zero matrix)."""
    m = float(np.max(np.abs(M)))
    return -math.inf if m == 0.0 else math.log(m) + math.log(float(np.linalg.norm(M / m)))


def scaled_norm(M: np.ndarray) -> float:
    """Frobenius norm without overflow (or underflow) for entries near the limits of double precision.

    Parameters
    ----------
    M : numpy.ndarray
        Any finite array.

    Returns
    -------
    float
        ``‖M‖_F``, computed as ``m ‖M/m‖_F`` with ``m = max |M|``.
    """
    m = float(np.max(np.abs(M)))
    return 0.0 if m == 0.0 else m * float(np.linalg.norm(M / m))


def _verify(game: Game, S: np.ndarray, P: np.ndarray) -> str | None:
    """``None`` if ``P`` is the stabilising PSD solution, else why not."""
    if not np.all(np.isfinite(P)):
        return "Riccati solver returned non-finite values"
    with np.errstate(all="ignore"):
        _, rel = gare_residual(game, P)
    if not rel <= GARE_RTOL:
        return f"relative GARE residual {rel:.3g} > {GARE_RTOL:g}"
    eig_p = np.linalg.eigvalsh(P)
    if eig_p.min() < -PSD_RTOL * max(abs(eig_p.max()), np.finfo(float).tiny):
        return f"solution has eigenvalue {eig_p.min():.6g} < 0"
    closed = game.A - S @ P
    scale = max(scaled_norm(game.A), scaled_norm(S @ P))
    if np.max(np.linalg.eigvals(closed).real) >= -HURWITZ_TOL * scale:
        return "the closed loop A - (B1R1^-1B1' - B2R2^-1B2')P is not Hurwitz"
    return None


def sign_function_care(A: np.ndarray, S: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The stabilising solution of ``A'X + XA + Q − X S X = 0`` from the sign of its Hamiltonian.

    Parameters
    ----------
    A, S, Q : numpy.ndarray
        ``n × n``; ``S`` and ``Q`` symmetric, of any inertia.

    Returns
    -------
    numpy.ndarray
        ``X``, symmetric, with ``A − SX`` stable if the Hamiltonian has no eigenvalue on the
        imaginary axis; not verified (the caller checks the residual and what else it needs).

    Raises
    ------
    ArithmeticError
        The iteration broke down or did not converge (eigenvalues on or near the axis).
    numpy.linalg.LinAlgError
        An iterate, or the final Lyapunov equation, is singular.

    Notes
    -----
    ``Z = sign(H)``, ``H = [[A, −S], [−Q, −A']]``, by Newton's iteration
    ``Z ← (μZ + (μZ)⁻¹)/2`` with the norm scaling ``μ = (‖Z⁻¹‖_F/‖Z‖_F)^½`` while it helps;
    the stable invariant subspace of ``H`` is the null space of ``Z + I``, so
    ``[Z12; Z22 + I] X = −[Z11 + I; Z21]`` (solved in least squares), followed by one
    Newton step of the Riccati equation itself (a Lyapunov solve on the closed loop
    ``A − SX``), which brings the residual to rounding level.  The caller verifies the
    result; an ``H`` with eigenvalues on the imaginary axis (no stabilising solution) makes
    the iteration stall, reported as :class:`ArithmeticError`.
    """
    n = A.shape[0]
    Z = np.block([[A, -S], [-Q, -A.T]])
    scaling = True
    for step in range(1, SIGN_MAX_ITER + 1):
        Zi = sla.inv(Z, check_finite=False)
        with np.errstate(all="ignore"):
            mu = math.sqrt(float(np.linalg.norm(Zi)) / float(np.linalg.norm(Z))) if scaling else 1.0
            Z_next = 0.5 * (mu * Z + Zi / mu)
            size = float(np.linalg.norm(Z_next, 1))
            change = float(np.linalg.norm(Z_next - Z, 1)) / size if size > 0.0 else math.inf
        Z = Z_next
        if not (math.isfinite(change) and math.isfinite(mu) and mu > 0.0):
            raise ArithmeticError(
                "the sign iteration of the Hamiltonian broke down (eigenvalues on the imaginary axis)"
            )
        scaling = change > 1e-2
        if change <= SIGN_RTOL:
            break
        if step >= SIGN_STALL_ITER and change > 1e-6:
            raise ArithmeticError(
                f"the sign iteration of the Hamiltonian stalled (relative change {change:.3g} after {step} "
                "steps): eigenvalues on or near the imaginary axis"
            )
    else:
        raise ArithmeticError(
            f"the sign iteration of the Hamiltonian did not converge in {SIGN_MAX_ITER} steps "
            f"(relative change {change:.3g}): eigenvalues on or near the imaginary axis"
        )
    eye = np.eye(n)
    lhs = np.vstack([Z[:n, n:], Z[n:, n:] + eye])
    rhs = -np.vstack([Z[:n, :n] + eye, Z[n:, :n]])
    X = sla.lstsq(lhs, rhs, lapack_driver="gelsy", check_finite=False)[0]
    X = 0.5 * (X + X.T)
    residual = A.T @ X + X @ A + Q - X @ S @ X
    step = sla.solve_continuous_lyapunov((A - S @ X).T, -0.5 * (residual + residual.T))
    X = X + 0.5 * (step + step.T)
    return X


def _control_care(*args: np.ndarray) -> tuple[np.ndarray, ...]:
    """``control.care(*args)``; python-control is imported only when it is called."""
    import control

    return control.care(*args)


def _solve_gare(game: Game) -> np.ndarray:
    """The stabilising PSD solution of the GARE, verified; else :class:`GameError`.

    Tried in turn, on the well-scaled problem of :func:`_scaled_problem`:
    ``control.care`` (slycot, or scipy with balancing) and scipy's solver
    without balancing (balancing fails when ``Q`` is tiny against ``A``, e.g.
    ``Q = 4e-150`` or ``A = 1.5e150`` in the scalar example).  The first
    candidate that passes :func:`_verify` is returned; every candidate is
    verified, because a solver can return a meaningless matrix without an
    error (see the module docstring).  From :data:`SIGN_MIN_N` states on,
    :func:`sign_function_care` is tried first, and above :data:`QZ_MAX_N` it is
    the only solver.
    """
    S = _finite_weight_difference(game)
    if not np.any(S):
        # No quadratic term: A'P + PA + Q = 0 has a stabilising solution iff A is Hurwitz.
        attempts = [
            lambda: _control_care(
                game.A, np.hstack([game.B1, game.B2]), game.Q, sla.block_diag(game.R1, -game.R2)
            )[0]
        ]
        c = 1.0
    else:
        c, A_s, B_s, Q_s, R_s = _scaled_problem(game, S)
        attempts = [
            lambda: _control_care(A_s, B_s, Q_s, R_s)[0],
            lambda: sla.solve_continuous_are(A_s, B_s, Q_s, R_s, balanced=False),
        ]
        if game.n >= SIGN_MIN_N:
            sign = [lambda: sign_function_care(A_s, (B_s * np.diag(R_s)) @ B_s.T, Q_s)]
            attempts = sign + attempts if game.n <= QZ_MAX_N else sign
    reasons = []
    for attempt in attempts:
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                X = np.asarray(attempt(), dtype=float)
        except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            # slycot raises SlycotArithmeticError (an ArithmeticError), scipy LinAlgError or ValueError.
            reasons.append(f"Riccati solver: {type(exc).__name__}: {exc}")
            continue
        with np.errstate(all="ignore"):
            P = c * X
        P = 0.5 * (P + P.T)
        why = _verify(game, S, P)
        if why is None:
            return P
        reasons.append(why)
    raise GameError(f"{_NO_SADDLE} ({reasons[0]})")


def saddle_point(game: Game) -> SaddlePoint:
    """Solve the GARE and return the saddle-point controllers.

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    SaddlePoint

    Raises
    ------
    GameError
        If the GARE has no stabilising PSD solution (the zero-sum game has no
        saddle point with these weights) or the solution is singular
        (``P⁻¹`` is needed by the estimators).
    NumericalRangeError
        If a quantity (``S = B1R1⁻¹B1' − B2R2⁻¹B2'``, the gains, ``Λ_i``,
        ``Ã``, ``J*``) overflows double precision; the message names it and
        the inputs to rescale.  Weights of very different sizes are otherwise
        fine: the GARE is solved in a rescaled form (see :func:`_scaled_problem`).

    Examples
    --------
    >>> from model import Game
    >>> g = Game(A=1.5, B1=1, B2=0.5, G=4, Q=4, R1=1, R2=0.5,
    ...          lambda11=25, lambda12=17, lambda21=25, lambda22=15, h=0.01)
    >>> round(float(saddle_point(g).P[0, 0]), 4)  # 3 + sqrt(17)
    7.1231
    """
    key = game.structure_key
    return CACHE.saddle_point(
        key, lambda: CACHE.arrays("saddle_point", key, lambda: _saddle_point(game), SaddlePoint.from_arrays)
    )


def fields_from_arrays(values: dict[str, np.ndarray]) -> dict[str, object]:
    """Dataclass fields from the arrays a ``to_arrays()`` wrote for the disk cache.

    A 0-d array becomes its scalar, a string stays one, every other array becomes a read-only
    float array.

    Parameters
    ----------
    values : dict of str to numpy.ndarray
        The arrays by field name.

    Returns
    -------
    dict of str to object
    """
    out: dict[str, object] = {}
    for name, value in values.items():
        if isinstance(value, str):
            out[name] = value
        elif value.ndim == 0:
            out[name] = value.item()
        else:
            arr = np.array(value, dtype=float)
            arr.setflags(write=False)
            out[name] = arr
    return out


def _saddle_point(game: Game) -> SaddlePoint:
    P = _solve_gare(game)
    cond = np.linalg.cond(P)
    if not np.isfinite(cond) or cond > P_COND_MAX:
        raise GameError(
            f"the GARE solution P is singular (condition number {cond:.3g}); "
            "P^-1 is needed by the estimators, so (A, Q^1/2) must be observable"
        )
    with np.errstate(all="ignore"):
        K1 = np.linalg.solve(game.R1, game.B1.T @ P)
        K2 = np.linalg.solve(game.R2, game.B2.T @ P)
        L1 = P @ game.B1 @ K1
        L2 = P @ game.B2 @ K2
        L1, L2 = 0.5 * (L1 + L1.T), 0.5 * (L2 + L2.T)
        Pinv = np.linalg.inv(P)
        A_tilde = game.A - Pinv @ L1 + Pinv @ L2
        J_star = float(np.trace(P @ game.G @ game.G.T))
    values = {
        "K1 = R1^-1 B1' P": K1,
        "K2 = R2^-1 B2' P": K2,
        "Lambda1 = P B1 R1^-1 B1' P": L1,
        "Lambda2 = P B2 R2^-1 B2' P": L2,
        "A~ = A - P^-1 Lambda1 + P^-1 Lambda2": A_tilde,
    }
    for name, value in values.items():
        if not np.all(np.isfinite(value)):
            raise NumericalRangeError(
                f"{name} is not finite (largest |P| = {float(np.max(np.abs(P))):.3g}): it overflows double "
                "precision; the entries of A, B1, B2, Q, R1, R2 span too many orders of magnitude, rescale them"
            )
    if not math.isfinite(J_star):
        raise NumericalRangeError(
            f"J* = tr(P G G') is not finite (largest |G| = {float(np.max(np.abs(game.G))):.3g}, largest "
            f"|P| = {float(np.max(np.abs(P))):.3g}): it overflows double precision; rescale G"
        )
    _, rel = gare_residual(game, P)
    out = SaddlePoint(
        P=P,
        Lambda1=L1,
        Lambda2=L2,
        K1=K1,
        K2=K2,
        A_tilde=A_tilde,
        J_star=J_star,
        gare_residual=rel,
    )
    for arr in (P, L1, L2, K1, K2, A_tilde):
        arr.setflags(write=False)
    return out
