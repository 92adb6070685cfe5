"""Exact discretisation of the estimation-error model.

Between transmissions the errors ``e = [x − x̂1; x − x̂2]`` obey
``de = Ā e dt + Ḡ dW``.  Over one step ``h`` this gives ``Φ = e^{Āh}``, the
noise covariance ``W``, the averaged weight ``Λ̃ = Λ̄(h)/h`` and the constant
``φ(h)/h``, all computed here from Taylor series summed to rounding on a short
step (N×N products only, where Van Loan's block exponentials would be of size
2N and 3N) and exact doubling formulas up to ``h``, so no quadrature is
involved and the values stay accurate for long steps.  Every quantity is
checked for finiteness here; one that overflows (a long step with an unstable
``A``, entries too large for double precision) raises
:class:`~model.errors.NumericalRangeError` naming the cause and the range of
``h`` that works.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .cache import CACHE
from .error_integrals import SERIES_STEP, exact_blocks, norm_bound
from .errors import NumericalRangeError
from .game import Game
from .riccati import ArrayRecord, SaddlePoint, saddle_point

__all__ = ["ErrorModel", "discretize", "error_drift"]


@dataclass(frozen=True, eq=False)
class ErrorModel(ArrayRecord):
    """The discretised error model of one game.

    Attributes
    ----------
    n : int
        Dimension of the plant state (the error state has ``N = 2n``).
    h : float
        The step.
    method : {"exact", "euler"}
        The discretisation (``Game.discretization``).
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
    phi, phi_over_h : float
        ``φ(h) = ∫_0^h tr(Λ W(t)) dt`` and ``φ(h)/h``.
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
        """Block (1, 1) of ``W`` (the paper's ``G̃1``)."""
        return self.W[: self.n, : self.n]

    @property
    def W12(self) -> np.ndarray:
        """Block (1, 2) of ``W`` (the paper's ``G̃2``)."""
        return self.W[: self.n, self.n :]

    @property
    def W22(self) -> np.ndarray:
        """Block (2, 2) of ``W`` (the paper's ``G̃3``)."""
        return self.W[self.n :, self.n :]

    def Phi_block(self, i: int, j: int) -> np.ndarray:
        """Block ``Φ_ij`` of ``Φ``.

        Parameters
        ----------
        i, j : {1, 2}
            Block row and column.

        Returns
        -------
        numpy.ndarray
            The ``n × n`` block (a read-only view).
        """
        n = self.n
        return self.Phi[(i - 1) * n : i * n, (j - 1) * n : j * n]


def error_drift(game: Game, saddle: SaddlePoint | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(Ā, Ḡ, Λ)`` of the continuous error model ``de = Ā e dt + Ḡ dW``.

    Parameters
    ----------
    game : Game
        The game.
    saddle : SaddlePoint, optional
        Its saddle point, if already computed.

    Returns
    -------
    A_bar : numpy.ndarray
        ``Ā``, 2n×2n: the errors of both estimators under the saddle-point gains.
    G_bar : numpy.ndarray
        ``Ḡ = [G; G]``.
    Lambda : numpy.ndarray
        ``Λ = diag(Λ1, −Λ2)``.

    Raises
    ------
    GameError
        The game has no saddle point (when ``saddle`` is not given).
    """
    s = saddle or saddle_point(game)
    Pinv = s.P_inv
    A = game.A
    A_bar = np.block([[A + Pinv @ s.Lambda2, -Pinv @ s.Lambda2], [Pinv @ s.Lambda1, A - Pinv @ s.Lambda1]])
    G_bar = np.vstack([game.G, game.G])
    Lam = sla.block_diag(s.Lambda1, -s.Lambda2)
    return A_bar, G_bar, Lam


#: Largest ``‖Ā‖₁ h`` at which a mode that neither decays nor explodes over one
#: step is trusted: ``e^{Āh}`` amplifies rounding by about ``‖Ā‖ h`` (its
#: condition number), so beyond this its relative error exceeds about ``1e7 · eps ≈ 2e-9``,
#: approaching the accuracy the GARE is solved to (``GARE_RTOL = 1e-8``).
MAX_STEP_NORM = 1e7

#: A mode with ``|Re λ| h`` beyond this grows or decays by ``e^50 ≈ 5e21`` over one step:
#: a decaying one does no harm to the conditioning of ``e^{Āh}``, a growing one overflows
#: before rounding matters.
SETTLED_EXPONENT = 50.0

#: An eigenvalue of ``Ā`` within this of the imaginary axis, relative to ``‖Ā‖₁``, is marginal
#: whatever its computed sign.
MARGINAL_RTOL = 1e-10

#: Beyond this many time constants (``‖Ā‖₁ h``) a stable model has settled, so growth of
#: ``W`` and ``φ`` with ``h`` is polynomial (a marginal mode), not the entries' size.
SETTLED_STEP_NORM = 1e3

#: Relative width to which :func:`_largest_finite_h` brackets the largest usable step.
H_LIMIT_RTOL = 0.01

#: ``log`` of the largest double (``≈ 709.78``): a quantity growing like
#: ``e^{x}`` overflows once ``x`` exceeds it.
LOG_MAX_FLOAT = float(np.log(np.finfo(float).max))


def _finite(x) -> bool:
    return bool(np.all(np.isfinite(x)))


def _blocks_finite(Phi: np.ndarray, W: np.ndarray, Lam_bar: np.ndarray, phi: float, h: float) -> bool:
    """Every quantity of the error model finite, including ``Φ ⊗ Φ`` (the Stein operator) and ``φ/h``."""
    if not (_finite(Phi) and _finite(W) and _finite(Lam_bar) and math.isfinite(phi)):
        return False
    big = float(np.max(np.abs(Phi)))
    # Entries of Φ ⊗ Φ are products of two entries of Φ; a row of T sums N² of them.
    return (
        big * big * Phi.shape[0] ** 2 < np.finfo(float).max
        and math.isfinite(phi / h)
        and _finite(Lam_bar / h)
    )


def _largest_finite_h(A_bar: np.ndarray, GG: np.ndarray, Lam: np.ndarray, h: float) -> float | None:
    """The largest step (to :data:`H_LIMIT_RTOL`) for which every quantity stays finite; ``None`` if none is."""
    beta = norm_bound(A_bar)
    lo = min(h, SERIES_STEP / max(beta, 1e-300)) * 2.0**-20
    if not _blocks_finite(*exact_blocks(A_bar, GG, Lam, lo, beta)[:4], lo):
        return None
    hi = h
    while hi / lo > 1.0 + H_LIMIT_RTOL:
        mid = math.sqrt(lo) * math.sqrt(hi)
        if _blocks_finite(*exact_blocks(A_bar, GG, Lam, mid, beta)[:4], mid):
            lo = mid
        else:
            hi = mid
    return lo


def _check_underflow(game: Game, values: dict[str, np.ndarray]) -> None:
    """Refuse a quantity whose every entry is subnormal: it has lost its significant digits.

    Below the smallest normal double (about 2.2e-308) numbers are spaced 4.9e-324
    apart, so a matrix at that scale carries only a few correct bits (``W`` at
    ``h = 1e-320``).  A matrix whose largest entry is normal is accurate
    norm-wise, whatever its small entries.
    """
    tiny = np.finfo(float).tiny
    for name, X in values.items():
        big = float(np.max(np.abs(X)))
        if 0.0 < big < tiny:
            raise NumericalRangeError(
                f"{name} underflows at h = {game.h:g}: its largest entry {big:.3g} is below the smallest normal "
                f"double ({tiny:.3g}) and has lost its significant digits; h (or G, Q, R1, R2) is too small "
                "for double precision"
            )


def _growth_rate(game: Game, saddle: SaddlePoint) -> float:
    """``max Re λ(Ā)`` from the eigenvalues of ``A`` and ``Ã``, two n×n problems instead of one 2n×2n.

    In the coordinates ``(e1, e1 − e2)`` the error drift is block upper
    triangular, ``[[A, P⁻¹Λ2], [0, Ã]]`` with ``Ã = A − P⁻¹Λ1 + P⁻¹Λ2``
    (``d(e1 − e2) = Ã (e1 − e2) dt``: the noise cancels), so the spectrum of
    ``Ā`` is that of ``A`` together with that of ``Ã``.  The n×n problems are
    also better conditioned: a mode of ``A`` beside estimator gains
    ``P⁻¹Λ_i ~ 1e75`` comes out exactly, not with an error of ``eps · 1e75``.
    """
    return max(float(np.max(np.linalg.eigvals(M).real)) for M in (game.A, saddle.A_tilde))


def _check_conditioning(A_bar: np.ndarray, mu: float, h: float) -> None:
    """Refuse a step at which ``e^{Āh}`` would be rounding noise (:func:`_conditioning_error`)."""
    error = _conditioning_error(A_bar, mu, h)
    if error is not None:
        raise error


def _conditioning_error(A_bar: np.ndarray, mu: float, h: float) -> NumericalRangeError | None:
    """The error for a step at which ``e^{Āh}`` would be rounding noise; ``None`` for any other step.

    A mode with ``|Re λ| h`` small keeps its size over the step, and the
    computed ``e^{Āh}`` carries a relative error of about ``eps ‖Ā‖ h``; for
    ``A = 0`` (pursuit-evasion) the zero eigenvalue of ``Ā`` is computed as
    ``±1e-16`` and ``e^{Āh}`` at ``h = 1e38`` comes out as ``1e190`` instead of
    ``O(1)``.  Modes that decay over the step (``Re λ h <`` −:data:`SETTLED_EXPONENT`) do no harm,
    and those that grow overflow first (:func:`_overflow_error`).  ``mu`` is
    ``max Re λ(Ā)`` (:func:`_growth_rate`).
    """
    norm = float(np.linalg.norm(A_bar, 1))
    if norm * h <= MAX_STEP_NORM:
        return None
    # An eigenvalue within rounding of the imaginary axis is marginal whatever its sign.
    if mu < -MARGINAL_RTOL * norm and mu * h < -SETTLED_EXPONENT:
        return None
    eps = float(np.finfo(float).eps)
    return NumericalRangeError(
        f"h = {h:g} is too long for this game to be computed reliably: e^(A_bar h) would carry a relative "
        f"error of about eps |A_bar| h = {eps * norm * h:.2g} (|A_bar| = {norm:.3g}), because A_bar has a mode "
        "that neither decays nor explodes over one step (A = 0, or a slow mode of A beside fast estimator "
        f"gains P^-1 Lambda_i); h up to about {MAX_STEP_NORM / norm:.3g} (|A_bar| h <= {MAX_STEP_NORM:g}) "
        "is computed to about 1e-8"
    )


def _overflow_error(
    game: Game, saddle: SaddlePoint, A_bar: np.ndarray, GG: np.ndarray, Lam: np.ndarray
) -> NumericalRangeError:
    """The error that says which input makes the error model overflow, and what range works."""
    h = game.h
    if game.discretization == "euler":
        return NumericalRangeError(
            f"h = {h:g} with the Euler discretisation: the error model (Phi = I + h A_bar, W = h G_bar G_bar', "
            "Lambda_bar = h Lambda) overflows double precision; h or the entries of A, G, Q, R1, R2 are too large"
        )
    mu = _growth_rate(game, saddle)
    h_max = _largest_finite_h(A_bar, GG, Lam, h)
    h_reliable = MAX_STEP_NORM / max(float(np.linalg.norm(A_bar, 1)), 1e-300)
    if h_max is not None and h_max > h_reliable:
        # Finite beyond the steps computed reliably: a slow mode beside fast gains (Q = 1e300
        # at h = 1e150) limits h, not the overflow.
        unreliable = _conditioning_error(A_bar, mu, h)
        if unreliable is not None:
            return unreliable
        h_max = h_reliable
    sizes = (
        f"largest |G G'| = {float(np.max(np.abs(GG))):.3g}, |Lambda| = {float(np.max(np.abs(Lam))):.3g}, "
        f"|A_bar| = {float(np.max(np.abs(A_bar))):.3g}"
    )
    exponential = h_max is not None and mu > 0 and 2.0 * h_max * mu > SETTLED_EXPONENT
    # Far beyond the slowest time constant a stable model has settled; growth there is
    # polynomial, from a marginal mode (A = 0 in pursuit-evasion: W ~ h, phi ~ h^2).
    polynomial = h_max is not None and h_max * float(np.linalg.norm(A_bar, 1)) > SETTLED_STEP_NORM
    if h_max is not None and not (exponential or polynomial):
        # Finite for short steps, and not because of an exponential growth: the sizes are to blame.
        return NumericalRangeError(
            f"the error model overflows double precision at h = {h:g} because the entries of the game are too "
            f"large ({sizes}); it is finite only for h up to about {h_max:.4g}; rescale A, G, Q, R1, R2"
        )
    if h_max is None:
        return NumericalRangeError(
            "the error model overflows double precision at every step h, so the entries of the game are too "
            f"large ({sizes}); rescale A, G, Q, R1, R2"
        )
    if exponential:
        why = (
            f"W = int_0^h e^(A_bar s) G_bar G_bar' e^(A_bar' s) ds, phi(h) and Phi (x) Phi grow like "
            f"e^(2 h mu) = e^{2 * h * mu:.6g}, mu = max Re eig(A_bar) = {mu:.6g} from an unstable mode of A; "
            f"the largest double is about e^{LOG_MAX_FLOAT:.1f}"
        )
    else:
        why = (
            "W and phi(h) grow with h, polynomially (a marginally stable mode, max Re eig(A_bar) = "
            f"{mu:.3g}), beyond the largest double"
        )
    return NumericalRangeError(
        f"h = {h:g} is too large for this game: the error model overflows double precision ({why}); "
        f"h up to about {h_max:.4g} works for this game"
    )


def discretize(game: Game) -> ErrorModel:
    """Discretise the error model of ``game`` with step ``game.h``.

    With ``game.discretization == "exact"`` every quantity is exact up to
    rounding at any ``h`` (see :func:`exact_blocks`: series on a short step,
    then doubling).  With ``"euler"``: ``Φ ≈ I + hĀ``, ``W ≈ hḠḠ'``,
    ``Λ̃ ≈ Λ`` and ``φ(h)/h ≈ h tr(ΛḠḠ')/2`` (the leading term of the exact
    value; it vanishes as h → 0).

    Parameters
    ----------
    game : Game
        The game; its ``h`` and ``discretization`` choose the step and the method.

    Returns
    -------
    ErrorModel

    Raises
    ------
    GameError
        If the game has no saddle point (see :func:`saddle_point`).
    NumericalRangeError
        If a quantity of the error model overflows double precision.  With an
        unstable ``A``, ``Φ = e^{Āh}`` grows like ``e^{μh}`` and ``W``, ``φ(h)``
        and ``Φ ⊗ Φ`` like ``e^{2μh}``, ``μ = max Re λ(Ā) > 0`` (an eigenvalue
        of ``A``; ``Ā``'s spectrum is that of ``A`` and ``Ã``), so ``h`` is
        limited to roughly ``709 / (2μ)`` (scalar example: ``μ = 1.5``,
        ``h ≲ 235``); the message gives the limit for the game.  Below it the
        values can be astronomically large and are still exact: at
        ``p = q = 0`` (both players always transmit) ``Σ∞ = 0`` and the costs
        are ``J̃* = J* + φ(h)/h`` plus the transmission costs.  Also raised
        when the entries themselves are too large (``G = 1e154``: ``W`` near
        ``1e308``; the message then blames the entries, not ``h``); when a mode
        that neither decays nor explodes over the step meets
        ``‖Ā‖₁ h >`` :data:`MAX_STEP_NORM` (``A = 0`` at ``h = 1e7``, or a stiff
        game such as ``Q = 4e150``), where ``e^{Āh}`` would be rounding noise;
        and when ``W`` or ``Λ̄`` is entirely subnormal (``h = 1e-320``).

    Notes
    -----
    Whether a value is finite is checked here, where it is computed, so that
    no ``inf`` or ``NaN`` reaches the costs.  The exact values are accurate
    to about ``eps ‖Ā‖ h`` relative: the conditioning of ``e^{Āh}`` itself,
    which the doubling keeps (each of its steps adds PSD terms).
    """
    key = game.structure_key
    return CACHE.error_model(
        key, lambda: CACHE.arrays("error_model", key, lambda: _discretize(game), ErrorModel.from_arrays)
    )


def _discretize(game: Game) -> ErrorModel:
    s = saddle_point(game)
    A_bar, G_bar, Lam = error_drift(game, s)
    h = game.h
    N = A_bar.shape[0]
    with np.errstate(over="ignore", invalid="ignore"):
        GG = G_bar @ G_bar.T
        if not (_finite(A_bar) and _finite(GG) and _finite(Lam)):
            raise NumericalRangeError(
                "the continuous error model (A_bar, G_bar G_bar', Lambda = diag(Lambda1, -Lambda2)) is not finite: "
                f"largest |G G'| = {float(np.nanmax(np.abs(GG))):.3g}, largest |P^-1 Lambda_i| up to "
                f"{float(np.nanmax(np.abs(A_bar))):.3g}; the entries of A, G, Q, R1, R2 are too large for "
                "double precision; rescale them"
            )
        exploding = False
        if game.discretization == "exact":
            beta = norm_bound(A_bar)
            long_step = float(np.linalg.norm(A_bar, 1)) * h > MAX_STEP_NORM
            # Every |λ(Ā)| ≤ ‖Ā‖₂ ≤ β: no mode grows by e^SETTLED_EXPONENT over a step with
            # β h below it, and _check_conditioning refuses long steps only, so the spectrum
            # is needed only beyond either.
            mu = _growth_rate(game, s) if long_step or beta * h > SETTLED_EXPONENT else None
            # A growing mode overflows first (and that is the message); any other is checked now.
            exploding = mu is not None and mu * h > SETTLED_EXPONENT
            if mu is not None and not exploding:
                _check_conditioning(A_bar, mu, h)
            Phi, W, Lam_bar, phi, Lam_tilde, phi_over_h = exact_blocks(A_bar, GG, Lam, h, beta)
        else:
            Phi = np.eye(N) + h * A_bar
            W = h * GG
            Lam_bar = h * Lam
            phi = 0.5 * h * h * float(np.trace(Lam @ GG))
            Lam_tilde = Lam.copy()
            phi_over_h = 0.5 * h * float(np.trace(Lam @ GG))
        W = 0.5 * (W + W.T)
        Lam_bar = 0.5 * (Lam_bar + Lam_bar.T)
        Lam_tilde = 0.5 * (Lam_tilde + Lam_tilde.T)
        if (
            not _blocks_finite(Phi, W, Lam_bar, phi, h)
            or not math.isfinite(s.J_star + phi_over_h)
            or not _finite(Lam_tilde)
        ):
            raise _overflow_error(game, s, A_bar, GG, Lam)
        _check_underflow(game, {"W": W, "Lambda_bar(h)": Lam_bar})
        if exploding:
            _check_conditioning(A_bar, mu, h)
    model = ErrorModel(
        n=game.n,
        h=h,
        method=game.discretization,
        A_bar=A_bar,
        G_bar=G_bar,
        Phi=Phi,
        W=W,
        Lambda=Lam,
        Lambda_bar=Lam_bar,
        Lambda_tilde=Lam_tilde,
        phi=phi,
        phi_over_h=phi_over_h,
        J_star=s.J_star,
        J_tilde_star=s.J_star + phi_over_h,
    )
    for arr in (A_bar, G_bar, Phi, W, Lam, Lam_bar, model.Lambda_tilde):
        arr.setflags(write=False)
    return model
