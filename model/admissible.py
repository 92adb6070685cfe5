"""The admissible set ``D = {(p, q) ∈ [0, 1]² : ρ(p, q) < 1}`` and truncation bounds.

``ρ(p, q)`` is the spectral radius of ``L(X) = M ∘ (Φ X Φ')``
(:mod:`model.stein`).  The steady state Σ∞ exists, and is the limit of the
covariance recursion from any start, exactly when ``ρ < 1``.  ``D`` is not the
whole box: with an unstable ``A`` (the scalar example) roughly ``p < 0.91``;
for pursuit–evasion (``A = 0``) a strip along ``p ≈ 1`` is excluded.  Outside
``D`` the truncated series is a polynomial without meaning and a linear solve
returns a finite wrong answer, so every evaluation, best response and
equilibrium of the package checks ``ρ`` first.

Also here: the bound on the error of the paper's truncated series (Thm 3),
in the paper's form and in a rigorous one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .discretization import ErrorModel
from .errors import OptionError
from .stein import mask, mask_kind, mask_vech, stein_matrix

__all__ = [
    "EDGE_MARGIN",
    "admissible_intervals",
    "spectral_radii",
    "spectral_radius",
    "truncation_bound",
]


def spectral_radii(model: ErrorModel, ps: Any, qs: Any) -> np.ndarray:
    """``ρ`` at many points at once (one batched eigenvalue call)."""
    T = stein_matrix(model)
    ps = np.atleast_1d(np.asarray(ps, dtype=float))
    qs = np.broadcast_to(np.asarray(qs, dtype=float), ps.shape)
    vals = np.stack([ps, qs, ps * qs], axis=-1)[:, mask_kind(model.n)]
    return np.abs(np.linalg.eigvals(vals[:, :, None] * T[None, :, :])).max(axis=1)


def spectral_radius(model: ErrorModel, p: float, q: float) -> float:
    """``ρ(p, q)``: spectral radius of ``L(X) = M ∘ (Φ X Φ')``."""
    T = stein_matrix(model)
    m = mask_vech(float(p), float(q), model.n)
    return float(np.max(np.abs(np.linalg.eigvals(m[:, None] * T))))


def truncation_bound(
    model: ErrorModel, p: float, q: float, truncation: int, rho: float | None = None, kind: str = "rigorous"
) -> float:
    """Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` for the truncated series.

    Parameters
    ----------
    kind : {"rigorous", "paper"}
        ``"paper"`` is Thm 3's ``‖M∘W‖ ρ^{t_p+1} / (1 − ρ)``.  It treats
        ``‖L^j‖`` as ``ρ^j``, which holds only asymptotically: for a
        non-normal ``L`` the true error can exceed it (measured on the scalar
        example at ``t_p = 25``: 1.517e-10 against 1.507e-10).
        ``"rigorous"`` (default) uses the Perron eigenvector ``Y ⪰ 0`` of the
        adjoint ``L*(Y) = Φ'(M∘Y)Φ``: every term ``L^j(M∘W)`` is PSD, so
        ``tr(Y · tail) = tr(Y (M∘W)) ρ^{t_p+1} / (1 − ρ)`` exactly, and
        ``‖tail‖_F ≤ tr(tail) ≤ tr(Y · tail) / λ_min(Y_S)`` where ``S`` is the
        support of the mask.  It is the paper's bound times a condition
        factor ``tr(Y C) / (λ_min(Y_S) ‖C‖_F) ≥ 1``.

    When ``Y_S`` is singular (a reducible ``L``, e.g. pursuit–evasion) the
    rigorous kind uses ``Y_r = (I − L*/r)⁻¹(I) ⪰ I`` for ``r ∈ (ρ, 1)``
    instead, with ``r^{t_p+1}/(1 − r)`` in place of the paper's factor; the
    smaller of the available bounds is returned.  Returns ``inf`` outside the
    admissible set (``ρ ≥ 1``).
    """
    if kind not in ("rigorous", "paper"):
        raise OptionError(f"kind must be 'rigorous' or 'paper', got {kind!r}")
    rho = spectral_radius(model, p, q) if rho is None else rho
    if rho >= 1.0:
        return float("inf")
    M = mask(float(p), float(q), model.n)
    C = M * model.W
    tail_factor = rho ** (truncation + 1) / (1.0 - rho)
    if kind == "paper":
        return float(np.linalg.norm(C) * tail_factor)
    support = np.diag(M) > 0
    if not support.any():
        return 0.0
    N = 2 * model.n
    # Row-major vec: vec(M∘(Φ X Φ')) = diag(vec M) (Φ⊗Φ) vec X; the adjoint is its transpose.
    Lmat = M.reshape(-1)[:, None] * np.kron(model.Phi, model.Phi)
    best = float("inf")
    vals, vecs = np.linalg.eig(Lmat.T)
    k = int(np.argmax(vals.real))
    Y = vecs[:, k].real.reshape(N, N)
    Y = 0.5 * (Y + Y.T)
    if np.trace(Y) < 0:
        Y = -Y
    lam_min = float(np.linalg.eigvalsh(Y[np.ix_(support, support)]).min())
    if lam_min > 1e-12 * float(np.abs(Y).max()):
        best = float(np.sum(Y * C) * tail_factor / lam_min)
    # When the Perron vector is singular (a reducible L), use Y_r = Σ_j (L*/r)^j (I) ⪰ I
    # for some r in (ρ, 1): L*(Y_r) = r (Y_r − I) ⪯ r Y_r, so tr(Y_r L^j C) ≤ r^j tr(Y_r C)
    # and ‖tail‖_F ≤ tr(tail) ≤ tr(Y_r tail) ≤ tr(Y_r C) r^{t_p+1} / (1 − r).
    eye = np.eye(N).reshape(-1)
    for s in (1e-3, 1e-2, 0.1, 0.5):
        r = rho + (1.0 - rho) * s
        try:
            Yr = np.linalg.solve(np.eye(N * N) - Lmat.T / r, eye).reshape(N, N)
        except np.linalg.LinAlgError:
            continue
        b = float(np.sum(Yr * C) * r ** (truncation + 1) / (1.0 - r))
        if np.isfinite(b) and b >= 0:
            best = min(best, b)
    return best


#: Edges of admissible intervals are placed where ``ρ = 1 − EDGE_MARGIN``: closer to
#: ``ρ = 1`` the linear solve for Σ∞ has condition number ~ 1/(1 − ρ) and loses
#: every digit, so a value there is rounding noise (it can even change sign).
EDGE_MARGIN = 1e-9


def admissible_intervals(
    model: ErrorModel, player: int, other: float, grid: int = 201, tol: float = 1e-12,
    margin: float = EDGE_MARGIN,
) -> list[tuple[float, float]]:
    """Sub-intervals of ``[0, 1]`` where the player's own probability keeps ``ρ < 1``.

    The opponent's probability is fixed at ``other``.  Edges where ``ρ``
    crosses 1 are located by Brent's method to ``tol``; an interval's end at such an
    edge is where ``ρ = 1 − margin`` (see :data:`EDGE_MARGIN`), so that the
    costs at the end are still computed to several digits.

    Returns
    -------
    list of (lo, hi)
        Possibly empty.
    """
    xs = np.linspace(0.0, 1.0, grid)

    def rho(x: float) -> float:
        return spectral_radius(model, x, other) if player == 1 else spectral_radius(model, other, x)

    limit = 1.0 - margin
    radii = spectral_radii(model, xs, other) if player == 1 else spectral_radii(model, np.full(grid, other), xs)
    inside = radii < limit

    def edge(a: float, b: float) -> float:
        # a admissible, b not; return an admissible point within tol of the crossing.
        root = brentq(lambda x: rho(x) - limit, a, b, xtol=tol, rtol=4 * np.finfo(float).eps)
        step = math.copysign(tol, a - b)
        for _ in range(64):
            if rho(root) <= limit and (root - a) * (b - a) >= 0.0:
                return float(root)
            root += step
            step *= 2.0
        return float(a)

    out: list[tuple[float, float]] = []
    start = None
    for k, x in enumerate(xs):
        if inside[k] and start is None:
            start = x if k == 0 else edge(x, xs[k - 1])
        if start is not None and (k == len(xs) - 1 or not inside[k + 1]) and inside[k]:
            end = x if k == len(xs) - 1 else edge(x, xs[k + 1])
            out.append((float(start), float(end)))
            start = None
    return out
