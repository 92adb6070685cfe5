"""The integrals of the error model over one step: ``Φ(h)``, ``W(h)``, ``Λ̄(h)`` and ``φ(h)``.

Taylor series of ``N×N`` products summed to rounding on a short step (:func:`short_step`),
then exact doubling up to ``h`` (:func:`exact_blocks`), in units in which every entry is of
order one.  :func:`model.discretize` calls them and checks what comes back.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

__all__ = ["MAX_SERIES_TERMS", "SERIES_STEP", "UNIT_ROUNDOFF", "exact_blocks", "norm_bound", "short_step"]


def norm_bound(A: np.ndarray) -> float:
    """An upper bound of ``‖A‖₂``: ``min(‖A‖_F, ‖(A'A)²‖₁^{1/4})``, formed without overflow.

    ``‖A‖₂⁴ = ‖(A'A)²‖₂ ≤ ‖(A'A)²‖₁`` (a symmetric matrix's 2-norm is its
    spectral radius); the second bound costs two symmetric products and is
    within ``N^{1/8}`` of ``‖A‖₂``, where ``‖A‖₁`` may be ``√N`` times too large.

    Parameters
    ----------
    A : numpy.ndarray
        Any finite square matrix.

    Returns
    -------
    float
        A bound ``β ≥ ‖A‖₂``.
    """
    big = float(np.max(np.abs(A)))
    if big == 0.0:
        return 0.0
    B = A / big
    S = B.T @ B
    S = S.T @ S  # (A'A)² / big⁴, symmetric: both products are symmetric rank-k updates
    return big * min(float(np.linalg.norm(B, "fro")), float(np.linalg.norm(S, 1)) ** 0.25)


def _series_tail(size: float, r: float, k: int) -> float:
    """Bound of ``Σ_{j≥1} r^j size / (k + j + 1)!``: what the terms after term ``k`` can add."""
    return size * r / math.factorial(k + 2) / (1.0 - r / (k + 3))


def short_step(
    A_bar: np.ndarray, GG: np.ndarray, Lam: np.ndarray, t: float, beta: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(Φ(t), W(t)/(t ν_V), Λ̄(t)/(t ν_Λ), φ(t)/(t² ν_V ν_Λ))`` for a short step, ``ν = max |·|``.

    ``Φ(t) = e^{Āt}`` (scipy's ``expm``); the integrals are Taylor series in
    ``X = Āt`` that need one N×N product a term.  With ``U_0 = ḠḠ'/ν_V``,
    ``M_0 = Λ/ν_Λ`` and the Lyapunov operator ``L(U) = XU + UX'``
    (``W'(t) = e^{Āt} ḠḠ' e^{Ā't}`` has the Taylor coefficients ``L^k(ḠḠ')``):

        W(t)/(t ν_V)       = Σ_k U_k/(k+1)!,     U_{k+1} = X U_k + (X U_k)',
        Λ̄(t)/(t ν_Λ)       = Σ_k M_k/(k+1)!,     M_{k+1} = X' M_k + (X' M_k)',
        φ(t)/(t² ν_V ν_Λ)  = Σ_k tr(M_0 U_k)/(k+2)!,

    the last from ``φ(t) = ∫_0^t (t − u) tr(Λ W'(u)) du``, so ``φ`` shares
    the ``U_k`` of ``W``.  Every ``U_k`` and ``M_k`` past the first is exactly
    symmetric as computed (``Y + Y'``), and in these units every entry is of order one whatever the
    sizes of ``ḠḠ'``, ``Λ`` and ``t`` (entries near ``1e±150``, ``h = 1e-320``).

    Truncation: ``‖L‖ ≤ 2‖X‖₂ ≤ r = 2 β t`` in the Frobenius norm, with
    ``beta`` = :func:`norm_bound` ``(Ā) ≥ ‖Ā‖₂``, so ``‖U_{k+j}‖_F ≤ r^j ‖U_k‖_F`` and
    the terms after ``U_k`` add at most
    ``‖U_k‖_F r/(k+2)! / (1 − r/(k+3))`` (:func:`_series_tail`); a series stops
    at the first ``k`` where that is at most :data:`UNIT_ROUNDOFF` times the
    Frobenius norm of its sum, i.e. at rounding level.  The tail of the ``φ``
    series is at most ``‖M_0‖_F/(k+3)`` times that of ``W``'s, below rounding
    in the units ``‖M_0‖_F ‖Σ_k U_k/(k+1)!‖_F`` of the products it sums.  With
    ``β t ≤`` :data:`SERIES_STEP` every term is at most ``r^k/(k+1)!`` times
    the first (no cancellation between terms) and at most
    :data:`MAX_SERIES_TERMS` terms are summed.

    Parameters
    ----------
    A_bar, GG, Lam : numpy.ndarray
        ``Ā``, ``ḠḠ'`` and ``Λ``, N×N.
    t : float
        The step, with ``β t ≤`` :data:`SERIES_STEP`.
    beta : float
        :func:`norm_bound` of ``Ā``.

    Returns
    -------
    tuple
        ``(Φ(t), W(t)/(t ν_V), Λ̄(t)/(t ν_Λ), φ(t)/(t² ν_V ν_Λ))``.
    """
    X = A_bar * t
    r = 2.0 * beta * t
    Phi = sla.expm(X)
    nu_V = float(np.max(np.abs(GG))) or 1.0
    nu_L = float(np.max(np.abs(Lam))) or 1.0
    M0 = Lam / nu_L
    W, phi = _lyapunov_series(X, GG / nu_V, r, weight=M0)
    Lam_bar, _ = _lyapunov_series(X.T, M0, r)
    return Phi, W, Lam_bar, phi


def _lyapunov_series(
    X: np.ndarray, U0: np.ndarray, r: float, weight: np.ndarray | None = None
) -> tuple[np.ndarray, float]:
    """``(Σ_k U_k/(k+1)!, Σ_k tr(weight U_k)/(k+2)!)``, ``U_{k+1} = X U_k + (X U_k)'``, to rounding.

    See :func:`short_step` for the series and the bound that stops them; the
    second value is ``0.0`` without a ``weight`` (symmetric, like ``U0``).
    """
    S = U0.copy()
    U = U0
    trace = float(np.sum(weight * U0)) / 2.0 if weight is not None else 0.0
    for k in range(MAX_SERIES_TERMS):
        if _series_tail(float(np.linalg.norm(U)), r, k) <= UNIT_ROUNDOFF * float(np.linalg.norm(S)):
            break
        Y = X @ U
        U = Y + Y.T
        S += U / math.factorial(k + 2)
        if weight is not None:
            trace += float(np.sum(weight * U)) / math.factorial(k + 3)  # tr(weight U), both symmetric
    return S, trace


#: Largest ``β t`` (``β ≥ ‖Ā‖₂``, :func:`norm_bound`) for which the series of
#: :func:`short_step` are summed directly; longer steps are reached by doubling
#: (:func:`exact_blocks`).
SERIES_STEP = 0.5

#: The series of :func:`short_step` stop once their remaining terms are at most this
#: (``2^-53``) relative to their sum.
UNIT_ROUNDOFF = 2.0**-53

#: More terms than :func:`short_step` ever needs with ``β t ≤`` :data:`SERIES_STEP`
#: (the bound there stops it by term 17 with ``r = 2 β t ≤ 1``).
MAX_SERIES_TERMS = 30


def exact_blocks(
    A_bar: np.ndarray, GG: np.ndarray, Lam: np.ndarray, h: float, beta: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, float]:
    """``(Φ(h), W(h), Λ̄(h), φ(h), Λ̄(h)/h, φ(h)/h)`` by series on a short step, then doubling.

    With ``t = h / 2^k`` and ``β t ≤`` :data:`SERIES_STEP` (``beta`` =
    :func:`norm_bound` ``(Ā) ≥ ‖Ā‖₂``), the four quantities at ``t`` come from
    :func:`short_step` (Taylor series summed to rounding), and ``k``
    doublings give them at ``h``:

        Φ(2t) = Φ(t)²,      W(2t) = W(t) + Φ(t) W(t) Φ(t)',
        Λ̄(2t) = Λ̄(t) + Φ(t)' Λ̄(t) Φ(t),   φ(2t) = 2 φ(t) + tr(Λ̄(t) W(t)),

    (from ``W(t + s) = W(s) + Φ(s) W(t) Φ(s)'`` integrated over ``s ∈ [0, t]``).
    Each doubling adds PSD terms to ``W``, so its relative accuracy is kept at
    any ``h``; a series or a block exponential (Van Loan) over a long step
    would lose every digit to cancellation (``e^{−Āh}`` beside ``e^{Āh}``).

    Returns non-finite values when a quantity overflows; :func:`model.discretize`
    turns that into :class:`~model.errors.NumericalRangeError`.

    Parameters
    ----------
    A_bar, GG, Lam : numpy.ndarray
        ``Ā``, ``ḠḠ'`` and ``Λ``, N×N.
    h : float
        The step.
    beta : float
        :func:`norm_bound` of ``Ā``.

    Returns
    -------
    tuple
        ``(Φ(h), W(h), Λ̄(h), φ(h), Λ̄(h)/h, φ(h)/h)``.
    """
    k = _doublings(beta, h)
    t = math.ldexp(h, -k)
    # W is linear in ḠḠ', Λ̄ in Λ and φ in both, so the doubling runs in the units
    # W ~ t ν_V, Λ̄ ~ t ν_Λ, φ ~ t² ν_V ν_Λ of the short step, and the sizes are applied
    # at the end: only a result that is itself out of range can overflow.
    nu_V = float(np.max(np.abs(GG))) or 1.0
    nu_L = float(np.max(np.abs(Lam))) or 1.0
    Phi, W, Lam_bar, phi = short_step(A_bar, GG, Lam, t, beta)
    for _ in range(k):
        phi = 2.0 * phi + float(np.sum(Lam_bar * W.T))  # tr(Λ̄ W)
        W = W + Phi @ W @ Phi.T
        W = 0.5 * (W + W.T)
        Lam_bar = Lam_bar + Phi.T @ Lam_bar @ Phi
        Lam_bar = 0.5 * (Lam_bar + Lam_bar.T)
        Phi = Phi @ Phi
        if not (
            math.isfinite(phi)
            and np.isfinite(W).all()
            and np.isfinite(Lam_bar).all()
            and np.isfinite(Phi).all()
        ):
            break  # overflowed: discretize() says which quantity and why
    with np.errstate(over="ignore", under="ignore"):
        # Λ̃ = Λ̄/h and φ/h from the normalised values (t/h = 2^-k exactly), not by dividing
        # a Λ̄ or φ that may have underflowed for a tiny h (subnormal, with few correct bits).
        return (
            Phi,
            _times(W, nu_V, t),
            _times(Lam_bar, nu_L, t),
            float(_times(np.float64(phi), nu_V, nu_L, t, t)),
            _times(Lam_bar, nu_L, 2.0**-k),
            float(_times(np.float64(phi), nu_V, nu_L, t, 2.0**-k)),
        )


def _doublings(beta: float, h: float) -> int:
    """The number ``k`` of doublings that brings ``t = h/2^k`` within ``β t ≤`` :data:`SERIES_STEP`."""
    if beta * h <= SERIES_STEP:
        return 0
    # In logarithms: β h may exceed the largest double (h = 1e300).
    return math.ceil(math.log2(beta) + math.log2(h) - math.log2(SERIES_STEP))


def _times(x: np.ndarray, *factors: float) -> np.ndarray:
    """``x · Π factors`` without a spurious over- or underflow of a partial product.

    The factors' binary exponents are summed and applied once (``ldexp``), so
    ``x = 1e10``, factors ``1e308`` and ``1e-300`` give ``1e18``, not ``inf``.
    """
    mantissa, exponent = 1.0, 0
    for f in factors:
        m, e = math.frexp(f)
        mantissa *= m
        exponent += e
    return np.ldexp(x * mantissa, exponent)
