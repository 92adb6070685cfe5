"""The admissible set ``D = {(p, q) ∈ [0, 1]² : ρ(p, q) < 1}`` and truncation bounds.

``ρ(p, q)`` is the spectral radius of ``L(X) = M ∘ (Φ X Φ')``
(:mod:`model.stein`).  The steady state Σ∞ exists, and is the limit of the
covariance recursion from any start, exactly when ``ρ < 1``.  ``D`` is not the
whole box: with an unstable ``A`` (the scalar example) roughly ``p < 0.91``;
for pursuit–evasion (``A = 0``) a strip along ``p ≈ 1`` is excluded.  Outside
``D`` the truncated series is a polynomial without meaning and a linear solve
returns a finite wrong answer, so every evaluation, best response and
equilibrium of the package checks ``ρ`` first.

The module also bounds the error of the paper's truncated series (Thm 3),
in the paper's form and in a rigorous one.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np
import scipy.linalg as sla

from .admissible_edges import scanned_intervals
from .blas import single_threaded
from .discretization import ErrorModel
from .errors import OptionError
from .pace import Pace
from .stein import mask, mask_kind, mask_vech, stein_matrix
from .structured_stein import structured_stein

__all__ = [
    "DENSE_MAX_N",
    "EDGE_MARGIN",
    "admissible_intervals",
    "admissible_points",
    "spectral_radii",
    "spectral_radius",
    "truncation_bound",
]


#: Largest n for which ρ and the edges of D come from the dense vech operator (LAPACK
#: eigenvalues of an N(N+1)/2-square matrix, 136-square at n = 8, whose O(n⁶) cost is still
#: small; run on one BLAS thread, :func:`model.blas.single_threaded`); above it, from the
#: structured solver (:meth:`model.structured_stein.StructuredStein.rho`: a shift-and-invert
#: subspace iteration, :mod:`model.perron`), the dense matrix never formed.
DENSE_MAX_N = 8

_dgeev = sla.lapack.dgeev
_dggev = sla.lapack.dggev

#: From this n on the dense eigenvalue problems run on one BLAS thread (:mod:`model.blas`); below,
#: the matrices (at most 36-square) are too small for OpenBLAS to thread, and the switch's fixed
#: cost would be a noticeable part of the small problems' own.
ONE_THREAD_MIN_N = 5
#: The Perron eigenvector's block on the mask's support counts as singular (a reducible ``L``)
#: when its smallest eigenvalue is below this fraction of its largest entry.
PERRON_SINGULAR_RTOL = 1e-12
#: Where :func:`truncation_bound` tries ``r ∈ (ρ, 1)`` for the bound through ``Y_r``: these
#: fractions of the way from ``ρ`` to 1 (the smallest bound found is kept).
BOUND_LEVELS = (1e-3, 1e-2, 0.1, 0.5)
#: An eigenvalue of the pencil whose imaginary part is within this of its size counts as real:
#: a candidate edge of ``D`` (a spurious candidate costs one evaluation of ``ρ``, a missed one an edge).
REAL_EIGENVALUE_RTOL = 1e-7
#: Doubling steps of :func:`_inside` at most: from 128 ulp they span every exponent of a double.
INSIDE_MAX_STEPS = 1100


def _one_thread_if_large(f):
    """Decorator: ``f(model, ...)`` on one BLAS thread where ``model.n >= ONE_THREAD_MIN_N``."""
    one = single_threaded(f)

    @functools.wraps(f)
    def wrapper(model: ErrorModel, *args: Any, **kwargs: Any) -> Any:
        return (one if model.n >= ONE_THREAD_MIN_N else f)(model, *args, **kwargs)

    return wrapper


def _radius(A: np.ndarray) -> float:
    """Spectral radius of a real square matrix; ``inf`` when it has non-finite entries.

    LAPACK's ``dgeev`` directly: for matrices this small numpy's wrapper
    costs more than the computation.
    """
    wr, wi, _, _, info = _dgeev(A, compute_vl=0, compute_vr=0)
    r = math.sqrt((wr * wr + wi * wi).max()) if info == 0 else math.nan
    if not math.isfinite(r):
        # LAPACK fails on non-finite input (Φ overflowed); numpy says why on finite input.
        return math.inf if not np.isfinite(A).all() else float(np.max(np.abs(np.linalg.eigvals(A))))
    return r


def _points(ps: Any, qs: Any) -> tuple[np.ndarray, np.ndarray]:
    """``ps`` as a one-dimensional float array and ``qs`` broadcast to it."""
    ps = np.atleast_1d(np.asarray(ps, dtype=float))
    return ps, np.broadcast_to(np.asarray(qs, dtype=float), ps.shape)


@_one_thread_if_large
def spectral_radii(model: ErrorModel, ps: Any, qs: Any) -> np.ndarray:
    """``ρ`` at many points ``(ps[k], qs[k])``, as :func:`spectral_radius` computes it at each.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model (:func:`model.discretize`).
    ps : array_like
        Player 1's probabilities.
    qs : array_like
        Player 2's probabilities, broadcast to the shape of ``ps``.

    Returns
    -------
    numpy.ndarray
        ``ρ(ps[k], qs[k])``, one-dimensional; ``inf`` where Φ is not finite.

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    ps, qs = _points(ps, qs)
    # Under a command's clock (model.pace) a grid of many points measures its pace as it goes.
    out = np.empty(len(ps))
    if model.n > DENSE_MAX_N:
        s = structured_stein(model)
        pace = Pace(f"rho at {len(ps)} points", len(ps), advice="fewer points (--points, --grid)")
        for k, (a, b) in enumerate(zip(ps, qs)):
            out[k] = s.rho(a, b)
            pace.tick(k + 1)
        return out
    T = stein_matrix(model)
    vals = np.stack([ps, qs, ps * qs], axis=-1)[:, mask_kind(model.n)]
    pace = Pace(f"rho at {len(ps)} points", len(ps), advice="fewer points (--points, --grid)")
    for k, v in enumerate(vals):
        out[k] = _radius(v[:, None] * T)
        pace.tick(k + 1)
    return out


@_one_thread_if_large
def admissible_points(model: ErrorModel, ps: Any, qs: Any) -> np.ndarray:
    """Whether each point ``(ps[k], qs[k])`` lies in ``D`` (``ρ < 1``), decided without ``ρ`` above the
    dense size.

    Up to :data:`DENSE_MAX_N`, ``ρ`` from the dense eigenvalues
    (:func:`spectral_radii`); above, the structured solver's test
    (:meth:`model.structured_stein.StructuredStein.admissible`: ``(I − L)⁻¹(I)``
    is positive definite), one solve a point, which says no where it cannot
    prove the point inside.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model (:func:`model.discretize`).
    ps : array_like
        Player 1's probabilities.
    qs : array_like
        Player 2's probabilities, broadcast to the shape of ``ps``.

    Returns
    -------
    numpy.ndarray
        Booleans, one-dimensional.

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
        command's time limit.
    """
    ps, qs = _points(ps, qs)
    if model.n > DENSE_MAX_N:
        s = structured_stein(model)
        return np.array([bool(s.admissible(a, b)[0]) for a, b in zip(ps, qs)], dtype=bool)
    return spectral_radii(model, ps, qs) < 1.0


@_one_thread_if_large
def spectral_radius(model: ErrorModel, p: float, q: float) -> float:
    """``ρ(p, q)``: spectral radius of ``L(X) = M ∘ (Φ X Φ')``; ``inf`` if Φ is not finite.

    Dense LAPACK eigenvalues of the vech operator up to :data:`DENSE_MAX_N`,
    above it :meth:`model.perron.PerronRoot.rho` (a subspace iteration on the
    structured solver, closed forms on the edges of the box).

    Parameters
    ----------
    model : ErrorModel
        The discretised error model (:func:`model.discretize`).
    p, q : float
        The players' probabilities.

    Returns
    -------
    float
        The spectral radius; the point is admissible exactly when it is below 1.

    Examples
    --------
    >>> from model import discretize, load_game, spectral_radius
    >>> model = discretize(load_game("examples/scalar.toml"))
    >>> round(spectral_radius(model, 0.5, 0.5), 6)
    0.549715
    """
    if model.n > DENSE_MAX_N:
        return structured_stein(model).rho(float(p), float(q))
    return _radius(mask_vech(float(p), float(q), model.n)[:, None] * stein_matrix(model))


def truncation_bound(
    model: ErrorModel, p: float, q: float, truncation: int, rho: float | None = None, kind: str = "rigorous"
) -> float:
    """Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` for the truncated series.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model (:func:`model.discretize`).
    p, q : float
        The players' probabilities.
    truncation : int
        The number of terms ``t_p`` of the truncated series.
    rho : float, optional
        ``ρ(p, q)`` if known (else computed).
    kind : {"rigorous", "paper"}
        ``"paper"`` is Thm 3's ``‖M∘W‖ ρ^{t_p+1} / (1 − ρ)``.  It treats
        ``‖L^j‖`` as ``ρ^j``, which holds only asymptotically: for a
        non-normal ``L`` the true error can exceed it (it does on the scalar
        example).
        ``"rigorous"`` (default) uses the Perron eigenvector ``Y ⪰ 0`` of the
        adjoint ``L*(Y) = Φ'(M∘Y)Φ``: every term ``L^j(M∘W)`` is PSD, so
        ``tr(Y · tail) = tr(Y (M∘W)) ρ^{t_p+1} / (1 − ρ)`` exactly, and
        ``‖tail‖_F ≤ tr(tail) ≤ tr(Y · tail) / λ_min(Y_S)`` where ``S`` is the
        support of the mask.  It is the paper's bound times a condition
        factor ``tr(Y C) / (λ_min(Y_S) ‖C‖_F) ≥ 1``.  When ``Y_S`` is
        singular (a reducible ``L``, e.g. pursuit–evasion) the rigorous kind
        uses ``Y_r = (I − L*/r)⁻¹(I) ⪰ I`` for ``r ∈ (ρ, 1)`` instead, with
        ``r^{t_p+1}/(1 − r)`` in place of the paper's factor; the smaller of
        the available bounds is returned.

    Returns
    -------
    float
        The bound; ``inf`` outside the admissible set (``ρ ≥ 1``).

    Raises
    ------
    OptionError
        ``kind`` is neither ``"rigorous"`` nor ``"paper"``.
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
    if lam_min > PERRON_SINGULAR_RTOL * float(np.abs(Y).max()):
        best = float(np.sum(Y * C) * tail_factor / lam_min)
    # When the Perron vector is singular (a reducible L), use Y_r = Σ_j (L*/r)^j (I) ⪰ I
    # for some r in (ρ, 1): L*(Y_r) = r (Y_r − I) ⪯ r Y_r, so tr(Y_r L^j C) ≤ r^j tr(Y_r C)
    # and ‖tail‖_F ≤ tr(tail) ≤ tr(Y_r tail) ≤ tr(Y_r C) r^{t_p+1} / (1 − r).
    eye = np.eye(N).reshape(-1)
    for s in BOUND_LEVELS:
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


@_one_thread_if_large
def admissible_intervals(
    model: ErrorModel,
    player: int,
    other: float,
    margin: float = EDGE_MARGIN,
) -> list[tuple[float, float]]:
    """Sub-intervals of ``[0, 1]`` where the player's own probability keeps ``ρ < 1 − margin``.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model (:func:`model.discretize`).
    player : {1, 2}
        Whose probability varies (1: ``p``, 2: ``q``).
    other : float
        The opponent's fixed probability.
    margin : float
        Ends at an edge of ``D`` are placed where ``ρ = 1 − margin`` (see
        :data:`EDGE_MARGIN`), so that the costs there still have digits.

    Returns
    -------
    list of (lo, hi)
        Disjoint, in increasing order; possibly empty.  Every end satisfies
        ``ρ ≤ 1 − margin``.

    Notes
    -----
    With the opponent fixed, the mask is affine in the player's own
    probability ``x``: ``vech M = a + x b``, so ``L(x) = A0 + x A1`` with
    ``A0 = diag(a) T`` and ``A1 = diag(b) T``.  ``L`` is a positive map, so
    its spectral radius is one of its eigenvalues (Krein–Rutman), and
    ``ρ(x) = r`` implies ``det(r I − A0 − x A1) = 0``: every crossing of the
    level ``r`` is a real eigenvalue ``x`` of the pencil ``(r I − A0, A1)``.
    One generalised eigenvalue problem therefore gives every candidate edge
    — no component of ``D``, however narrow, is missed — and ``ρ`` at one
    point between consecutive candidates classifies each piece.
    """
    r = 1.0 - margin
    if model.n > DENSE_MAX_N:
        return scanned_intervals(model, player, float(other), r)
    T = stein_matrix(model)
    if not np.isfinite(T).all():
        return []
    by_kind = _rows_by_kind(model)
    y = float(other)
    own, theirs = (0, 1) if player == 1 else (1, 0)
    # One errstate for the whole computation (entering one costs as much as a small eigenvalue problem).
    with np.errstate(all="ignore"):
        return _intervals(y * by_kind[theirs], by_kind[own] + y * by_kind[2], r)


def _rows_by_kind(model: ErrorModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``T`` with only the rows of one mask kind kept, for kinds 0, 1, 2 (see :func:`~model.stein.mask_kind`).

    ``diag(vech M) T`` is ``p·T0 + q·T1 + pq·T2``; kept on the error model like ``T`` itself.
    """
    parts = model.__dict__.get("_stein_rows_by_kind")
    if parts is None:
        T, kind = stein_matrix(model), mask_kind(model.n)
        parts = tuple(np.where((kind == k)[:, None], T, 0.0) for k in range(3))
        for part in parts:
            part.setflags(write=False)
        object.__setattr__(model, "_stein_rows_by_kind", parts)
    return parts


def _intervals(A0: np.ndarray, A1: np.ndarray, r: float) -> list[tuple[float, float]]:
    """The admissible pieces of ``[0, 1]`` for ``ρ(A0 + x A1) < r``."""
    # LAPACK's dggev directly (scipy.linalg.eigvals's checks cost more than the solve at these sizes):
    # x = (alphar + i alphai) / beta, infinite where beta = 0 (A1 is singular).
    B = r * np.eye(len(A0)) - A0
    alphar, alphai, beta, _, _, _, info = _dggev(B, A1, compute_vl=0, compute_vr=0)
    vals = sla.eigvals(B, A1) if info != 0 else (alphar + 1j * alphai) / beta
    re = vals.real
    keep = (
        np.isfinite(vals)
        & (np.abs(vals.imag) <= REAL_EIGENVALUE_RTOL * np.maximum(1.0, np.abs(re)))
        & (re > 0.0)
        & (re < 1.0)
    )
    cuts = [0.0, *sorted(set(re[keep].tolist())), 1.0]

    def radius(x: float) -> float:
        return _radius(A0 + x * A1)

    out: list[tuple[float, float]] = []
    for lo, hi in itertools.pairwise(cuts):
        if radius(0.5 * (lo + hi)) < r:
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)  # a touch of the level, not a crossing
            else:
                out.append((lo, hi))
    # The box ends 0 and 1 are no crossing; an edge computed a rounding error past
    # the level is moved back inside.
    ends = []
    for lo, hi in out:
        lo_in = _inside(radius, r, lo, hi) if lo > 0.0 else lo
        hi_in = _inside(radius, r, hi, lo_in) if hi < 1.0 else hi
        ends.append((lo_in, max(lo_in, hi_in)))
    return ends


def _inside(radius, r: float, x: float, towards: float) -> float:
    """``x`` moved towards ``towards`` by doubling steps from 128 ulp until ``ρ ≤ r`` there.

    Steps are relative to the interval (``D`` can be 1e-260 wide at large ``h``)
    and never pass ``towards``.  The check keeps a few ulp of room below ``r``,
    so that ``ρ`` computed in another order (:func:`spectral_radius`) still
    finds the end inside.
    """
    eps = np.finfo(float).eps
    level = r - 64 * eps
    # The first step clears the 64-ulp room at once where ρ has a slope of order
    # one (the usual case: one or two evaluations); flatter edges double on.
    step = 128 * eps * max(abs(x), abs(towards - x), np.finfo(float).tiny)
    return _move_until(lambda v: radius(v) <= level, x, towards, step, INSIDE_MAX_STEPS)


def _move_until(ok, x: float, towards: float, step: float, steps: int) -> float:
    """``x`` moved towards ``towards`` by steps doubling from ``step`` until ``ok`` holds, never past ``towards``."""
    direction = 1.0 if towards > x else -1.0
    for _ in range(steps):
        if ok(x):
            return float(x)
        x += direction * step
        step *= 2.0
        if (towards - x) * direction <= 0.0:
            return float(towards)
    return float(towards)
