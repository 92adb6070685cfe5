"""The steady-state error covariance Σ∞(p, q) as a CasADi graph (spec §4).

With ``p``, ``q`` the probabilities that player 1, player 2 does *not*
transmit at a step, the error covariance obeys

    Σ_{k+1} = M ∘ (Φ Σ_k Φ' + W),    M = [[p·1, pq·1], [pq·1, q·1]],

so the steady state solves ``(I − L) Σ∞ = M ∘ W`` with ``L(X) = M ∘ (Φ X Φ')``.
``L`` maps symmetric matrices to symmetric matrices, so every computation here
works on the ``N(N+1)/2`` lower-triangular entries (``N = 2n``) and the
operator is the matrix ``diag(vech M) T`` with the constant ``T`` built from
``Φ``.  ``L`` is completely positive (``M ⪰ 0``), so its spectral radius is
attained on symmetric matrices and equals the paper's ``ρ(Π1⁻¹Π2)``.

Backends build the graph of Σ∞ from symbolic ``p``, ``q``:

``"exact"``
    the linear equation solved inside the graph (no truncation);
``"truncated"``
    the paper's Neumann series ``Σ_{j=0..t_p} L^j(M ∘ W)`` (Thm 3).

A new backend (for instance a structured solver for large ``n``) subclasses
:class:`SigmaBackend` and is added to :data:`SIGMA_BACKENDS`; callers select
backends by name through :func:`make_sigma_backend` only.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import lru_cache
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from .discretization import ErrorModel
from .errors import OptionError

__all__ = [
    "DEFAULT_TRUNCATION",
    "MAX_TRUNCATION",
    "SIGMA_BACKENDS",
    "ExactSigma",
    "SigmaBackend",
    "TruncatedSigma",
    "admissible_intervals",
    "make_sigma_backend",
    "mask",
    "spectral_radii",
    "spectral_radius",
    "steady_state_covariance",
    "stein_reduced",
    "truncation_bound",
]

DEFAULT_TRUNCATION = 400
#: Largest t_p accepted: the unrolled graph has ~20 SX nodes per term and vech entry.
MAX_TRUNCATION = 20_000


def mask(p: Any, q: Any, n: int) -> Any:
    """The Hadamard mask ``M(p, q)`` (numpy for numbers, CasADi for symbols)."""
    if isinstance(p, (ca.SX, ca.MX)) or isinstance(q, (ca.SX, ca.MX)):
        one = ca.DM.ones(n, n)
        return ca.vertcat(ca.horzcat(p * one, p * q * one), ca.horzcat(p * q * one, q * one))
    one = np.ones((n, n))
    return np.block([[p * one, p * q * one], [p * q * one, q * one]])


@lru_cache(maxsize=16)
def _tri_indices(N: int) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.tril_indices(N)
    return rows, cols


def _vech_maps(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Elimination ``E`` (vech = E vec) and duplication ``D`` (vec = D vech)."""
    rows, cols = _tri_indices(N)
    k = len(rows)
    E = np.zeros((k, N * N))
    D = np.zeros((N * N, k))
    index = {}
    for a, (i, j) in enumerate(zip(rows, cols)):
        E[a, i * N + j] = 1.0
        index[(i, j)] = a
    for i in range(N):
        for j in range(N):
            D[i * N + j, index[(max(i, j), min(i, j))]] = 1.0
    return E, D


def stein_reduced(Phi: np.ndarray) -> np.ndarray:
    """``T`` with ``vech(Φ X Φ') = T vech(X)`` for symmetric ``X``."""
    N = Phi.shape[0]
    E, D = _vech_maps(N)
    return E @ np.kron(Phi, Phi) @ D


def _vech(X: np.ndarray) -> np.ndarray:
    rows, cols = _tri_indices(X.shape[0])
    return np.asarray(X)[rows, cols]


def _unvech_sx(v: ca.SX, N: int) -> ca.SX:
    rows, cols = _tri_indices(N)
    S = ca.SX(N, N)
    for a, (i, j) in enumerate(zip(rows, cols)):
        S[i, j] = v[a]
        if i != j:
            S[j, i] = v[a]
    return S


@lru_cache(maxsize=16)
def _mask_kind(n: int) -> np.ndarray:
    """Per vech entry: 0 for the (1,1) block (p), 1 for the (2,2) block (q), 2 off-diagonal (pq)."""
    rows, cols = _tri_indices(2 * n)
    return np.where((rows < n) & (cols < n), 0, np.where((rows >= n) & (cols >= n), 1, 2))


def _mask_vech(p: Any, q: Any, n: int) -> Any:
    if isinstance(p, (ca.SX, ca.MX)) or isinstance(q, (ca.SX, ca.MX)):
        rows, cols = _tri_indices(2 * n)
        entries = []
        for i, j in zip(rows, cols):
            if i < n and j < n:
                entries.append(p)
            elif i >= n and j >= n:
                entries.append(q)
            else:
                entries.append(p * q)
        return ca.vertcat(*entries)
    return np.array([p, q, p * q], dtype=float)[_mask_kind(n)]


def spectral_radii(model: ErrorModel, ps: Any, qs: Any) -> np.ndarray:
    """``ρ`` at many points at once (one batched eigenvalue call)."""
    T = _stein_cached(model)
    ps = np.atleast_1d(np.asarray(ps, dtype=float))
    qs = np.broadcast_to(np.asarray(qs, dtype=float), ps.shape)
    vals = np.stack([ps, qs, ps * qs], axis=-1)[:, _mask_kind(model.n)]
    return np.abs(np.linalg.eigvals(vals[:, :, None] * T[None, :, :])).max(axis=1)


def spectral_radius(model: ErrorModel, p: float, q: float) -> float:
    """``ρ(p, q)``: spectral radius of ``L(X) = M ∘ (Φ X Φ')``."""
    T = _stein_cached(model)
    m = _mask_vech(float(p), float(q), model.n)
    return float(np.max(np.abs(np.linalg.eigvals(m[:, None] * T))))


def _stein_cached(model: ErrorModel) -> np.ndarray:
    # The error model is frozen; keep T on it (computed once per model).
    T = model.__dict__.get("_stein_T")
    if T is None:
        T = stein_reduced(model.Phi)
        object.__setattr__(model, "_stein_T", T)
    return T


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


def steady_state_covariance(model: ErrorModel, p: float, q: float) -> np.ndarray:
    """Σ∞(p, q) by a dense numeric solve (no CasADi); meaningful only if ρ < 1."""
    T = _stein_cached(model)
    m = _mask_vech(float(p), float(q), model.n)
    rhs = m * _vech(model.W)
    v = np.linalg.solve(np.eye(len(m)) - m[:, None] * T, rhs)
    N = 2 * model.n
    rows, cols = _tri_indices(N)
    S = np.zeros((N, N))
    S[rows, cols] = v
    S[cols, rows] = v
    return S


class SigmaBackend(ABC):
    """How the graph of Σ∞(p, q) is built from symbolic ``p`` and ``q``.

    Subclasses set :attr:`name` and implement :meth:`build`; a truncated
    method reports its error bound through :meth:`bound`.
    """

    name: ClassVar[str]
    truncation: int | None = None

    @abstractmethod
    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        """Return the symbolic 2n×2n matrix Σ∞(p, q)."""

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        """Bound on ``‖Σ∞ − built graph‖_F`` at ``(p, q)``; ``None`` if exact."""
        return None

    def label(self) -> str:
        return self.name if self.truncation is None else f"{self.name}(t_p={self.truncation})"


class ExactSigma(SigmaBackend):
    """Σ∞ from the linear equation ``(I − diag(vech M) T) vech Σ = vech(M ∘ W)``."""

    name = "exact"

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        T = _stein_cached(model)
        m = _mask_vech(p, q, model.n)
        k = T.shape[0]
        lhs = ca.SX.eye(k) - ca.diag(m) @ ca.DM(T)
        rhs = m * ca.DM(_vech(model.W))
        return _unvech_sx(ca.solve(lhs, rhs), 2 * model.n)


class TruncatedSigma(SigmaBackend):
    """The paper's truncated Neumann series ``Σ_{j=0..t_p} L^j(M ∘ W)``."""

    name = "truncated"

    def __init__(self, truncation: int = DEFAULT_TRUNCATION) -> None:
        self.truncation = truncation

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        T = ca.DM(_stein_cached(model))
        m = _mask_vech(p, q, model.n)
        y = m * ca.DM(_vech(model.W))
        total = y
        for _ in range(self.truncation):
            y = m * (T @ y)
            total = total + y
        return _unvech_sx(total, 2 * model.n)

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        return truncation_bound(model, p, q, self.truncation, rho)


SIGMA_BACKENDS: dict[str, type[SigmaBackend]] = {"exact": ExactSigma, "truncated": TruncatedSigma}


def make_sigma_backend(name: str, truncation: int | None = None) -> SigmaBackend:
    """Backend by name.

    Parameters
    ----------
    name : {"exact", "truncated"}
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400); not accepted for ``"exact"``.

    Raises
    ------
    OptionError
        Unknown name (the message lists the valid ones) or invalid truncation.
    """
    if name not in SIGMA_BACKENDS:
        raise OptionError(f"sigma must be one of {sorted(SIGMA_BACKENDS)}, got {name!r}")
    cls = SIGMA_BACKENDS[name]
    if name == "truncated":
        t = DEFAULT_TRUNCATION if truncation is None else truncation
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 1:
            raise OptionError(f"truncation must be an integer >= 1, got {truncation!r}")
        if t > MAX_TRUNCATION:
            raise OptionError(
                f"truncation must be at most {MAX_TRUNCATION} (the graph grows linearly with t_p; "
                f"use sigma='exact' for the limit), got {t}"
            )
        return cls(int(t))
    if truncation is not None:
        raise OptionError(
            f"truncation applies only to sigma='truncated', got truncation={truncation!r} with sigma={name!r}"
        )
    return cls()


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
