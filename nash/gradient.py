"""Inspection of the players' derivatives: four independent sources.

For a game and a point ``(p, q)`` of the admissible set, the partial
derivatives of both costs and their 2×2 Hessians are computed four ways:

``"ad"``
    CasADi's automatic differentiation of the exact Σ∞ graph;
``"truncated"``
    the same on the paper's truncated series (``t_p`` terms);
``"sylvester"``
    the fixed-point equations of the derivatives of Σ∞, solved by a dense
    numpy factorisation that never touches a CasADi graph;
``"fd"``
    finite differences of the exact-backend cost values.

:func:`inspect_gradients` collects them, with the pairwise discrepancies, in
a :class:`GradientReport`.  The expressions, graph sizes and C code of the
same graphs are in :mod:`nash.symbolic`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from model import (
    DEFAULT_TRUNCATION,
    CostModel,
    Game,
    InadmissibleError,
    OptionError,
    check_probability,
    cost_model,
    discretize,
    mask,
    spectral_radius,
    truncation_bound,
)
from model.errors import NumericalRangeError

__all__ = [
    "DEFAULT_FD_HESSIAN_STEP",
    "DEFAULT_FD_STEP",
    "DISCREPANCY_DEFINITION",
    "SOURCES",
    "GradientReport",
    "SourceDerivatives",
    "discrepancy",
    "finite_difference_derivatives",
    "inspect_gradients",
    "sylvester_derivatives",
]

#: The sources, in the order they are reported.
SOURCES: tuple[str, ...] = ("ad", "truncated", "sylvester", "fd")

#: Step of the central differences of J for the gradients.  The error is
#: about ``eps |J| / h`` (rounding) plus ``h² |J'''| / 6`` (truncation); with
#: ``|J| ~ 10²`` both stay below ~1e-8 at this step.
DEFAULT_FD_STEP = 1e-6

#: Step of the second differences of J for the Hessians.  Rounding now grows
#: as ``eps |J| / h²``, so the step is larger (≈ eps^{1/4}); the error is
#: ~1e-6 relative for costs of order 10².
DEFAULT_FD_HESSIAN_STEP = 1e-4

DISCREPANCY_DEFINITION = "max over entries k of |a_k - b_k| / max(1, |a_k|, |b_k|)"

_GRADIENT_KEYS = ("dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq")
_MAX_FD_STEP = 0.01


# --------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SourceDerivatives:
    """First and second derivatives of ``J1``, ``J2`` at one point, from one source.

    Attributes
    ----------
    source : str
        One of :data:`SOURCES`.
    label : str
        How the numbers were obtained (backend, ``t_p``, stencil).
    dJ1_dp, dJ1_dq, dJ2_dp, dJ2_dq : float
        The four partial derivatives.
    hess_J1, hess_J2 : ndarray
        2×2 Hessians, variables ordered ``(p, q)``.
    """

    source: str
    label: str
    dJ1_dp: float
    dJ1_dq: float
    dJ2_dp: float
    dJ2_dq: float
    hess_J1: np.ndarray
    hess_J2: np.ndarray

    @property
    def gradient(self) -> np.ndarray:
        """``[dJ1_dp, dJ1_dq, dJ2_dp, dJ2_dq]``."""
        return np.array([self.dJ1_dp, self.dJ1_dq, self.dJ2_dp, self.dJ2_dq])

    @property
    def hessians(self) -> np.ndarray:
        """Both Hessians stacked, shape (2, 2, 2)."""
        return np.stack([self.hess_J1, self.hess_J2])

    def to_dict(self) -> dict[str, float]:
        """The four partials, keyed by name."""
        return {k: float(v) for k, v in zip(_GRADIENT_KEYS, self.gradient)}

    def hessian_dict(self) -> dict[str, list[list[float]]]:
        return {"J1": self.hess_J1.tolist(), "J2": self.hess_J2.tolist()}


@dataclass(frozen=True, eq=False)
class GradientReport:
    """The derivatives of both costs at ``(p, q)`` from every source, compared.

    Attributes
    ----------
    p, q : float
        The point (probabilities of not transmitting).
    rho : float
        ``ρ(p, q) < 1``.
    J1, J2 : float
        Costs on the exact backend.
    truncation : int
        ``t_p`` of the ``"truncated"`` source.
    truncation_bound : float
        Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` at the point (a bound on values; the
        derivatives' truncation error is of the same order times ``t_p``).
    fd_step, fd_hessian_step : float
        Finite-difference steps for gradients and Hessians.
    fd_stencil : dict
        ``{"gradient": {"p": kind, "q": kind}, "hessian": {...}}`` with kind
        ``"central"``, ``"forward"`` or ``"backward"``.
    sources : dict of str to SourceDerivatives
        Keyed by :data:`SOURCES`.
    discrepancy, hessian_discrepancy : dict of str to float
        For every pair ``"a-b"`` of sources, :func:`discrepancy` of their
        gradients (4 entries) and of their Hessians (8 entries).
    max_discrepancy, max_hessian_discrepancy : float
        The largest of each.
    """

    p: float
    q: float
    rho: float
    J1: float
    J2: float
    truncation: int
    truncation_bound: float
    fd_step: float
    fd_hessian_step: float
    fd_stencil: dict[str, dict[str, str]]
    sources: dict[str, SourceDerivatives]
    discrepancy: dict[str, float]
    hessian_discrepancy: dict[str, float]
    max_discrepancy: float
    max_hessian_discrepancy: float

    def __getitem__(self, source: str) -> SourceDerivatives:
        try:
            return self.sources[source]
        except KeyError:
            raise OptionError(f"source must be one of {list(SOURCES)}, got {source!r}") from None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "p": self.p, "q": self.q, "rho": self.rho, "admissible": True,
            "J1": self.J1, "J2": self.J2,
            "t_p": self.truncation, "truncation_bound": self.truncation_bound,
            "fd_step": self.fd_step, "fd_hessian_step": self.fd_hessian_step,
            "fd_stencil": self.fd_stencil,
        }
        for name, d in self.sources.items():
            out[name] = d.to_dict()
        out["hessian"] = {name: d.hessian_dict() for name, d in self.sources.items()}
        out["discrepancy"] = dict(self.discrepancy)
        out["max_discrepancy"] = self.max_discrepancy
        out["hessian_discrepancy"] = dict(self.hessian_discrepancy)
        out["max_hessian_discrepancy"] = self.max_hessian_discrepancy
        out["discrepancy_definition"] = DISCREPANCY_DEFINITION
        return out

    def format(self) -> str:
        """Human-readable tables of the derivatives and discrepancies."""
        w = max(len(d.label) for d in self.sources.values()) + 2
        head = "".join(f"{k:>20}" for k in _GRADIENT_KEYS)
        lines = [f"  {'source':<{w}}{head}"]
        for d in self.sources.values():
            lines.append(f"  {d.label:<{w}}" + "".join(f"{v:>20.12g}" for v in d.gradient))
        lines.append("")
        cols = ("J1_pp", "J1_pq", "J1_qq", "J2_pp", "J2_pq", "J2_qq")
        lines.append(f"  {'Hessians':<{w}}" + "".join(f"{k:>16}" for k in cols))
        for d in self.sources.values():
            vals = [d.hess_J1[0, 0], d.hess_J1[0, 1], d.hess_J1[1, 1],
                    d.hess_J2[0, 0], d.hess_J2[0, 1], d.hess_J2[1, 1]]
            lines.append(f"  {d.label:<{w}}" + "".join(f"{v:>16.10g}" for v in vals))
        lines.append("")
        lines.append(f"  discrepancies ({DISCREPANCY_DEFINITION}):")
        lines.append(f"  {'pair':<22}{'gradients':>12}{'Hessians':>12}")
        for pair, g in self.discrepancy.items():
            lines.append(f"  {pair:<22}{g:>12.2e}{self.hessian_discrepancy[pair]:>12.2e}")
        lines.append(f"  {'max':<22}{self.max_discrepancy:>12.2e}{self.max_hessian_discrepancy:>12.2e}")
        return "\n".join(lines)


# --------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------


def _admissible_point(game: Game, p: Any, q: Any) -> tuple[float, float, float]:
    p = check_probability("p", p)
    q = check_probability("q", q)
    rho = spectral_radius(discretize(game), p, q)
    if not rho < 1.0:
        raise InadmissibleError(
            f"(p, q) = ({p:g}, {q:g}) is outside the admissible set: rho(p, q) = {rho:.6g} >= 1, "
            "the error covariance has no steady state and there is nothing meaningful to inspect"
        )
    return p, q, rho


def _check_finite(game: Game, p: float, q: float, rho: float, values: dict[str, Any]) -> None:
    """Raise :class:`NumericalRangeError` naming the first value that is not finite.

    At an admissible point every derivative exists; one that is ``inf`` or
    ``NaN`` has overflowed double precision (for instance ``∂J1/∂p ≈ 1e520`` for
    the scalar example at ``h = 200``), and is said so rather than reported.
    """
    for name, value in values.items():
        if not np.all(np.isfinite(value)):
            mu = float(np.max(np.linalg.eigvals(discretize(game).A_bar).real))
            hint = (f"with the unstable mode mu = {mu:.4g} of A the error model grows like e^(2 h mu) "
                    f"(h = {game.h:g}); a smaller h keeps it in range" if mu > 0 else
                    "the entries of A, G, Q, R1, R2 span too many orders of magnitude for double precision")
            raise NumericalRangeError(
                f"{name} at (p, q) = ({p:g}, {q:g}) is not a finite number although rho = {rho:.6g} < 1: "
                f"it overflows double precision; {hint}"
            )


def _checked(game: Game, p: float, q: float, rho: float, d: SourceDerivatives) -> SourceDerivatives:
    """``d`` if every derivative in it is finite, else :class:`NumericalRangeError`."""
    _check_finite(game, p, q, rho, {f"{k} ({d.label})": v for k, v in d.to_dict().items()})
    _check_finite(game, p, q, rho, {f"Hessian of J1 ({d.label})": d.hess_J1, f"Hessian of J2 ({d.label})": d.hess_J2})
    return d


def _check_step(name: str, value: Any) -> float:
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a number in (0, {_MAX_FD_STEP:g}], got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(h) or h <= 0.0 or h > _MAX_FD_STEP:
        raise OptionError(f"{name} must be a number in (0, {_MAX_FD_STEP:g}], got {value!r}")
    return h


# --------------------------------------------------------------------------
# The four sources
# --------------------------------------------------------------------------


def _ad_derivatives(cm: CostModel, p: float, q: float, source: str) -> SourceDerivatives:
    g1 = [float(v) for v in cm.grad_J1(p, q)]
    g2 = [float(v) for v in cm.grad_J2(p, q)]
    return SourceDerivatives(
        source=source, label=f"{source} [{cm.backend.label()}]",
        dJ1_dp=g1[0], dJ1_dq=g1[1], dJ2_dp=g2[0], dJ2_dq=g2[1],
        hess_J1=np.array(cm.hess_J1(p, q)), hess_J2=np.array(cm.hess_J2(p, q)),
    )


def sylvester_derivatives(game: Game, p: float, q: float) -> SourceDerivatives:
    """Derivatives from the fixed-point equations of ``∂Σ∞`` (paper App. III), in numpy.

    Parameters
    ----------
    game : Game
    p, q : float
        A point of the admissible set.

    Returns
    -------
    SourceDerivatives

    Raises
    ------
    ProbabilityError, InadmissibleError
        ``(p, q)`` outside ``[0, 1]²`` or with ``ρ(p, q) ≥ 1``.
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
    p, q, rho = _admissible_point(game, p, q)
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
        source="sylvester", label="sylvester [dense numpy]",
        dJ1_dp=t_p - c * game.lambda11, dJ1_dq=t_q - c * game.lambda12,
        dJ2_dp=t_p + c * game.lambda21, dJ2_dq=t_q + c * game.lambda22,
        hess_J1=H, hess_J2=H.copy(),
    )
    return _checked(game, p, q, rho, d)


# Offsets (in steps) and weights (times h^-order) of second-order-accurate stencils.
_FIRST = {
    "central": ((-1, 1), (-0.5, 0.5)),
    "forward": ((0, 1, 2), (-1.5, 2.0, -0.5)),
    "backward": ((0, -1, -2), (1.5, -2.0, 0.5)),
}
_SECOND = {
    "central": ((-1, 0, 1), (1.0, -2.0, 1.0)),
    "forward": ((0, 1, 2, 3), (2.0, -5.0, 4.0, -1.0)),
    "backward": ((0, -1, -2, -3), (2.0, -5.0, 4.0, -1.0)),
}
# Central first; then one-sided in one variable; then in both.
_PREFERENCE = [("central", "central"), ("forward", "central"), ("backward", "central"),
               ("central", "forward"), ("central", "backward")] + [
    (a, b) for a in ("forward", "backward") for b in ("forward", "backward")]


def _gradient_points(kinds: tuple[str, str], h: float) -> list[tuple[float, float]]:
    (op, _), (oq, _) = _FIRST[kinds[0]], _FIRST[kinds[1]]
    return [(o * h, 0.0) for o in op] + [(0.0, o * h) for o in oq]


def _hessian_points(kinds: tuple[str, str], h: float) -> list[tuple[float, float]]:
    (sp, _), (sq, _) = _SECOND[kinds[0]], _SECOND[kinds[1]]
    (fp, _), (fq, _) = _FIRST[kinds[0]], _FIRST[kinds[1]]
    pts = [(o * h, 0.0) for o in sp] + [(0.0, o * h) for o in sq]
    return pts + [(a * h, b * h) for a, b in itertools.product(fp, fq)]


def _choose_stencil(game: Game, p: float, q: float, h: float,
                    points: Callable[[tuple[str, str], float], list[tuple[float, float]]],
                    what: str) -> tuple[str, str]:
    em = discretize(game)
    for kinds in _PREFERENCE:
        pts = [(p + dp, q + dq) for dp, dq in points(kinds, h)]
        if all(0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 for a, b in pts) and all(
                spectral_radius(em, a, b) < 1.0 for a, b in pts):
            return kinds
    step_name = "fd_step (--fd-step)" if what == "gradient" else "fd_hessian_step (--fd-hessian-step)"
    raise OptionError(
        f"{step_name} = {h:g} is too large at (p, q) = ({p:g}, {q:g}): every second-order "
        f"finite-difference stencil for the {what} leaves [0, 1]^2 or the admissible set rho < 1 "
        "(the point is admissible but within a few steps of its edge); use a smaller step"
    )


def finite_difference_derivatives(
    game: Game, p: float, q: float, step: float = DEFAULT_FD_STEP,
    hessian_step: float = DEFAULT_FD_HESSIAN_STEP,
) -> tuple[SourceDerivatives, dict[str, dict[str, str]]]:
    """Derivatives by finite differences of the exact-backend costs.

    Parameters
    ----------
    game : Game
    p, q : float
        A point of the admissible set.
    step : float
        Step of the first differences (gradients), default 1e-6.
    hessian_step : float
        Step of the second differences (Hessians), default 1e-4.

    Returns
    -------
    derivatives : SourceDerivatives
    stencil : dict
        ``{"gradient": {"p": kind, "q": kind}, "hessian": {...}}``.

    Raises
    ------
    ProbabilityError, InadmissibleError
        ``(p, q)`` outside ``[0, 1]²`` or with ``ρ(p, q) ≥ 1``.
    OptionError
        A step outside ``(0, 0.01]``, or too large for the point: every
        stencil leaves ``[0, 1]²`` or the admissible set (the point is within
        a few steps of its edge).

    Notes
    -----
    Every stencil is second-order accurate.  Central (``(f(x+h) − f(x−h))/2h``
    and ``(f(x+h) − 2f(x) + f(x−h))/h²``) where all its points lie in
    ``[0, 1]²`` and in ``{ρ < 1}``; otherwise one-sided
    (``(−3f(x) + 4f(x+h) − f(x+2h))/2h`` and
    ``(2f(x) − 5f(x+h) + 4f(x+2h) − f(x+3h))/h²``, or mirrored).  The mixed
    second derivative is the product of the two first-difference stencils
    with the Hessian step.
    """
    p, q, _ = _admissible_point(game, p, q)
    h = _check_step("fd_step", step)
    hh = _check_step("fd_hessian_step", hessian_step)
    cm = cost_model(game, "exact", None)
    gk = _choose_stencil(game, p, q, h, _gradient_points, "gradient")
    hk = _choose_stencil(game, p, q, hh, _hessian_points, "Hessian")
    cache: dict[tuple[float, float], tuple[float, float]] = {}

    def J(a: float, b: float) -> tuple[float, float]:
        if (a, b) not in cache:
            cache[(a, b)] = (float(cm.J1(a, b)), float(cm.J2(a, b)))
        return cache[(a, b)]

    def first(kind: str, axis: int, step_: float) -> np.ndarray:
        offsets, weights = _FIRST[kind]
        total = np.zeros(2)
        for o, w in zip(offsets, weights):
            pt = (p + o * step_, q) if axis == 0 else (p, q + o * step_)
            total += w * np.array(J(*pt))
        return total / step_

    def second(kind: str, axis: int) -> np.ndarray:
        offsets, weights = _SECOND[kind]
        total = np.zeros(2)
        for o, w in zip(offsets, weights):
            pt = (p + o * hh, q) if axis == 0 else (p, q + o * hh)
            total += w * np.array(J(*pt))
        return total / hh**2

    def mixed() -> np.ndarray:
        (op, wp), (oq, wq) = _FIRST[hk[0]], _FIRST[hk[1]]
        total = np.zeros(2)
        for (a, wa), (b, wb) in itertools.product(zip(op, wp), zip(oq, wq)):
            total += wa * wb * np.array(J(p + a * hh, q + b * hh))
        return total / hh**2

    d_p, d_q = first(gk[0], 0, h), first(gk[1], 1, h)
    h_pp, h_qq, h_pq = second(hk[0], 0), second(hk[1], 1), mixed()
    H1 = np.array([[h_pp[0], h_pq[0]], [h_pq[0], h_qq[0]]])
    H2 = np.array([[h_pp[1], h_pq[1]], [h_pq[1], h_qq[1]]])
    stencil = {"gradient": {"p": gk[0], "q": gk[1]}, "hessian": {"p": hk[0], "q": hk[1]}}
    kind = "central" if gk == ("central", "central") else "one-sided"
    d = SourceDerivatives(
        source="fd", label=f"fd [{kind}, h={h:g}/{hh:g}]",
        dJ1_dp=float(d_p[0]), dJ1_dq=float(d_q[0]), dJ2_dp=float(d_p[1]), dJ2_dq=float(d_q[1]),
        hess_J1=H1, hess_J2=H2,
    )
    return d, stencil


def discrepancy(a: np.ndarray, b: np.ndarray) -> float:
    """``max_k |a_k − b_k| / max(1, |a_k|, |b_k|)``: relative for large entries, absolute for small."""
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    scale = np.maximum(1.0, np.maximum(np.abs(a), np.abs(b)))
    return float(np.max(np.abs(a - b) / scale))


def inspect_gradients(
    game: Game, p: float, q: float, truncation: int = DEFAULT_TRUNCATION,
    fd_step: float = DEFAULT_FD_STEP, fd_hessian_step: float = DEFAULT_FD_HESSIAN_STEP,
) -> GradientReport:
    """Derivatives of ``J1``, ``J2`` at ``(p, q)`` from four independent sources.

    Parameters
    ----------
    game : Game
    p, q : float
        Probabilities of not transmitting; the point must be admissible.
    truncation : int
        ``t_p`` of the ``"truncated"`` source (default 400).
    fd_step, fd_hessian_step : float
        Finite-difference steps (defaults 1e-6 and 1e-4).

    Returns
    -------
    GradientReport

    Raises
    ------
    ProbabilityError
        ``p`` or ``q`` not a number in ``[0, 1]``.
    InadmissibleError
        ``ρ(p, q) ≥ 1``: Σ∞ does not exist, there is nothing to inspect.
    OptionError
        Invalid ``truncation`` or step, or a step too large for a point near
        the edge of the admissible set.
    NumericalRangeError
        A value or derivative at the point is not finite (it overflows double
        precision); no ``inf`` or ``NaN`` is ever reported.

    Notes
    -----
    The ``"truncated"`` source carries the truncation error of the series,
    ``O(t_p ρ^{t_p})`` for the derivatives, so it departs from the others
    near the edge of the admissible set; the others agree to rounding and
    finite-difference error.

    Examples
    --------
    >>> from model import load_game
    >>> r = inspect_gradients(load_game("examples/scalar.toml"), 0.3, 0.6)   # doctest: +SKIP
    >>> r["sylvester"].dJ1_dp, r.max_discrepancy                              # doctest: +SKIP
    """
    p, q, rho = _admissible_point(game, p, q)
    _check_step("fd_step", fd_step)
    _check_step("fd_hessian_step", fd_hessian_step)
    exact = cost_model(game, "exact", None)
    trunc = cost_model(game, "truncated", truncation)
    sources: dict[str, SourceDerivatives] = {}
    with np.errstate(all="ignore"):
        J1, J2 = float(exact.J1(p, q)), float(exact.J2(p, q))
        bound = truncation_bound(discretize(game), p, q, int(trunc.truncation), rho)
        _check_finite(game, p, q, rho, {"J1": J1, "J2": J2, "truncation_bound": bound})
        # The analytic sources first: if they overflow, that (not the stencil) is the answer.
        for name, compute in (("ad", lambda: _ad_derivatives(exact, p, q, "ad")),
                              ("truncated", lambda: _ad_derivatives(trunc, p, q, "truncated")),
                              ("sylvester", lambda: sylvester_derivatives(game, p, q))):
            sources[name] = _checked(game, p, q, rho, compute())
        fd, stencil = finite_difference_derivatives(game, p, q, fd_step, fd_hessian_step)
        sources["fd"] = _checked(game, p, q, rho, fd)
    grad_d: dict[str, float] = {}
    hess_d: dict[str, float] = {}
    for a, b in itertools.combinations(SOURCES, 2):
        grad_d[f"{a}-{b}"] = discrepancy(sources[a].gradient, sources[b].gradient)
        hess_d[f"{a}-{b}"] = discrepancy(sources[a].hessians, sources[b].hessians)
    return GradientReport(
        p=p, q=q, rho=rho, J1=J1, J2=J2,
        truncation=int(trunc.truncation), truncation_bound=bound,
        fd_step=float(fd_step), fd_hessian_step=float(fd_hessian_step), fd_stencil=stencil,
        sources=sources, discrepancy=grad_d, hessian_discrepancy=hess_d,
        max_discrepancy=max(grad_d.values()), max_hessian_discrepancy=max(hess_d.values()),
    )
