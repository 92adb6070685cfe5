"""Exact costs of a pair of open-loop schedules: the periodic steady state of the error covariance.

With open-loop schedules (:mod:`model.policies`) the post-reset error covariance obeys

    Σ_{k+1} = M_k ∘ (Φ Σ_k Φ' + W),    M_k = [[m1·1, m1 m2·1], [m1 m2·1, m2·1]],

with ``m_i = m_i(k) = E θ_i(k)`` the step's probability that player ``i`` does not
transmit (the product of the means is the mean of the product: the two schedules
are independent).  The masks repeat with the pair's period ``L = lcm`` of the
players' (a Bernoulli player's is 1), so the steady state is periodic: the ``L``
post-reset covariances ``Σ_0 … Σ_{L−1}`` with ``Σ_L = Σ_0``.  Composing the ``L``
steps gives one linear equation, the ``L``-step Stein equation

    Σ_0 = 𝓐(Σ_0) + B,    𝓐 = L_{L−1} ∘ … ∘ L_0,    L_k(X) = M_k ∘ (Φ X Φ'),

solved once (not by iterating the recursion); the others follow by the
recursion.  It has a unique bounded solution iff ``ρ(𝓐) < 1``, which is the
admissible set of schedule pairs (for a Bernoulli pair, ``L = 1`` and ``𝓐`` is
the paper's operator).

The costs per step are the time averages over the period,

    J1 = J̃* + (1/L) Σ_k tr(Λ̃ Σ_k) + c (λ11 r1 + λ12 r2),
    J2 = J̃* + (1/L) Σ_k tr(Λ̃ Σ_k) − c (λ21 r1 + λ22 r2),

with ``r_i`` player ``i``'s transmissions per step (``1 − p``, ``1/period``).

Up to ``n =`` :data:`~model.admissible.DENSE_MAX_N` the period map is formed on
``vech`` (``N(N+1)/2`` unknowns, ``N = 2n``) and its spectral radius and the
solve are dense LAPACK; above, it is applied matrix-free (``L`` products with
``Φ`` an application) inside GMRES, and ``ρ`` comes from the map formed on the unit vectors
(up to :data:`RADIUS_DENSE_MAX_K` unknowns) or from ARPACK.  The work is
guarded before anything is computed (:func:`check_schedule`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .admissible import DENSE_MAX_N, EDGE_MARGIN
from .errors import InadmissibleError, NumericalRangeError, PolicyError
from .formatting import format_matrix
from .period_map import arpack_radius, formed_radius, period_matrix
from .policies import SchedulingPolicy, as_policy, schedule_period
from .sigma.base import MAX_FLOPS
from .stein import mask_vech, stein_matrix, tri_indices, unvech, vech

if TYPE_CHECKING:
    from .costs import CostModel
    from .discretization import ErrorModel

__all__ = [
    "ARPACK_APPLICATIONS_ESTIMATE",
    "EVALUATION_OVERHEAD_FLOPS",
    "FORMED_SOLVE_MAX_K",
    "GMRES_ITERATIONS_ESTIMATE",
    "MAX_SCHEDULE_PERIOD",
    "RADIUS_DENSE_MAX_K",
    "STEP_OVERHEAD_FLOPS",
    "PeriodicCovariance",
    "PolicyEvaluation",
    "check_schedule",
    "evaluate_policies",
    "periodic_covariance",
    "schedule_work",
]

#: The longest schedule period a pair may have (the masks of every step are held).
MAX_SCHEDULE_PERIOD = 100_000
#: Iterations a matrix-free solve of the period map is budgeted in the work estimate.
GMRES_ITERATIONS_ESTIMATE = 100
#: Applications of the period map ARPACK is budgeted for ``ρ`` above :data:`RADIUS_DENSE_MAX_K`
#: unknowns (measured: 170–920 a pair at ``n = 20``, about 1000 near the edge of ``D`` at ``n = 30``).
ARPACK_APPLICATIONS_ESTIMATE = 1000
#: GMRES's target, relative to the right-hand side, for the matrix-free solve.
PERIODIC_GMRES_RTOL = 1e-12
#: The matrix-free solve is refused when its true residual, relative to the right-hand side, is above this.
PERIODIC_RESIDUAL_MAX = 1e-8
#: Work one evaluation costs whatever its size (its fixed calls: about 250 µs), in floating-point operations.
EVALUATION_OVERHEAD_FLOPS = 1e6
#: Work one step of the period costs at least (its products' calls: about 17 µs at n <= 2).
STEP_OVERHEAD_FLOPS = 1e5
#: Up to this many unknowns ``K = N(N+1)/2`` (``n ≤ 15``) the matrix-free pair's ``ρ`` is that of
#: the period map formed on the ``K`` unit vectors at once (``L`` batched congruences) and handed
#: to LAPACK: ARPACK took about 2200 applications per pair at ``n = 10``, near the edge of ``D``
#: where the map's eigenvalues cluster, 30-300 ms a pair against about 30 ms formed.
RADIUS_DENSE_MAX_K = 500
#: Up to this many unknowns (``n ≤ 31``) a matrix-free solve GMRES leaves above
#: :data:`PERIODIC_RESIDUAL_MAX` is done again on the formed period map (an LU of ``K × K``).
FORMED_SOLVE_MAX_K = 2000


def schedule_work(n: int, L: int) -> float:
    """Floating-point operations of one exact evaluation of a schedule pair of period ``L``.

    Dense (``n <=`` :data:`~model.admissible.DENSE_MAX_N`): ``L`` products of ``K×K`` matrices,
    ``K = N(N+1)/2``, to form the period map, and its eigenvalues.  Matrix-free above: ``L``
    congruences with ``Φ`` (``4N³``) per application, :data:`GMRES_ITERATIONS_ESTIMATE` of them,
    and up to :data:`RADIUS_DENSE_MAX_K` unknowns the period map formed on the ``K`` unit vectors
    (``L K`` congruences) and its eigenvalues (``K³``: measured at ``n = 9 … 15``, this sum is
    within a factor 1.5 of the time at the guards' 4 GFlop/s), else
    :data:`ARPACK_APPLICATIONS_ESTIMATE` applications for ARPACK.  The LU on the formed map that follows a
    stalled GMRES solve, next to the edge of ``D``, is not counted.
    At small ``n`` the time goes to the calls, not the arithmetic: each evaluation and each step
    counts at least :data:`EVALUATION_OVERHEAD_FLOPS` and :data:`STEP_OVERHEAD_FLOPS` (their time,
    measured by ``benchmarks/bench_policies.py``, at the few GFlop/s the size guards assume).
    The estimate is affine in ``L``.

    Parameters
    ----------
    n : int
        Dimension of the plant state.
    L : int
        Period of the pair.

    Returns
    -------
    float
    """
    N = 2 * n
    K = N * (N + 1) // 2
    overhead = EVALUATION_OVERHEAD_FLOPS + STEP_OVERHEAD_FLOPS * L
    if n <= DENSE_MAX_N:
        return 2.0 * L * K**3 + 10.0 * K**3 + overhead
    if K <= RADIUS_DENSE_MAX_K:
        radius = L * K * 4.0 * N**3 + 1.0 * K**3  # the formed map and its eigenvalues
    else:
        radius = ARPACK_APPLICATIONS_ESTIMATE * L * 4.0 * N**3
    return GMRES_ITERATIONS_ESTIMATE * L * 4.0 * N**3 + radius + overhead


def check_schedule(n: int, policy1: SchedulingPolicy, policy2: SchedulingPolicy) -> int:
    """The pair's period ``L``, after refusing a pair whose exact evaluation is out of reach.

    Parameters
    ----------
    n : int
        Dimension of the plant state.
    policy1, policy2 : SchedulingPolicy

    Returns
    -------
    int
        ``L``.

    Raises
    ------
    PolicyError
        A closed-loop policy (no covariance recursion closes for it), a period ``L`` above
        :data:`MAX_SCHEDULE_PERIOD`, or an estimated work above the size guard's limit.
    """
    for i, pol in ((1, policy1), (2, policy2)):
        if not pol.open_loop:
            raise PolicyError(
                f"policy{i} ({pol.label()}) depends on the estimation error: its costs have no exact "
                "evaluation here (no covariance recursion closes): use CostModel.estimate_policies"
            )
    L = schedule_period(policy1, policy2)
    if L > MAX_SCHEDULE_PERIOD:
        raise PolicyError(
            f"the pair {policy1.label()}, {policy2.label()} repeats after L = {L} steps, beyond the limit "
            f"of {MAX_SCHEDULE_PERIOD}; choose periods with a smaller least common multiple"
        )
    work = schedule_work(n, L)
    if work > MAX_FLOPS:
        raise PolicyError(
            f"the pair {policy1.label()}, {policy2.label()} (period L = {L}) at n = {n} would need about "
            f"{work:.2g} floating-point operations per evaluation (limit {MAX_FLOPS:.2g}); choose periods "
            "with a smaller least common multiple"
        )
    return L


@dataclass(frozen=True, eq=False)
class PeriodicCovariance:
    """The periodic steady state of the error covariance under a pair of schedules.

    Attributes
    ----------
    L : int
        The period, in steps.
    rho : float
        Spectral radius of the period map; the pair is admissible iff it is below 1.
    admissible : bool
    sigmas : ndarray
        ``vech Σ_k`` for ``k = 0 … L−1`` (shape ``L × N(N+1)/2``), post-reset; NaN when not admissible.
    method : str
        ``"dense"`` or ``"matrix-free"``.
    """

    L: int
    rho: float
    admissible: bool
    sigmas: np.ndarray
    method: str

    def mean(self) -> np.ndarray:
        """The time average of ``Σ_k`` over the period, as a 2n×2n matrix.

        Returns
        -------
        ndarray
        """
        K = self.sigmas.shape[1]
        N = round((math.sqrt(8 * K + 1) - 1) / 2)
        return unvech(self.sigmas.mean(axis=0), N)


def _masks(n: int, policy1: SchedulingPolicy, policy2: SchedulingPolicy, L: int) -> np.ndarray:
    return np.array([mask_vech(policy1.keep(k), policy2.keep(k), n) for k in range(L)])


def periodic_covariance(
    model: ErrorModel, policy1: SchedulingPolicy, policy2: SchedulingPolicy
) -> PeriodicCovariance:
    """The post-reset covariances of the periodic steady state (see the module docstring).

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.
    policy1, policy2 : SchedulingPolicy
        Open-loop schedules of player 1 and player 2.

    Returns
    -------
    PeriodicCovariance

    Raises
    ------
    PolicyError
        The pair is out of reach (:func:`check_schedule`).
    """
    L = check_schedule(model.n, policy1, policy2)
    masks = _masks(model.n, policy1, policy2, L)
    if model.n <= DENSE_MAX_N:
        return _dense(model, masks)
    return _matrix_free(model, masks)


def _dense(model: ErrorModel, masks: np.ndarray) -> PeriodicCovariance:
    T = stein_matrix(model)
    w = vech(model.W)
    K = len(w)
    A = np.eye(K)
    b = np.zeros(K)
    with np.errstate(all="ignore"):
        for v in masks:
            A = v[:, None] * (T @ A)
            b = v * (T @ b + w)
    L = len(masks)
    if _resets_everything(masks):
        # The map is zero; forming it can overflow to inf * 0 = NaN at a huge h.
        rho = 0.0
    elif np.all(np.isfinite(A)):
        rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    else:
        raise NumericalRangeError(
            f"the period map of this pair (L = {L}) overflows double precision: its entries grow like "
            f"|Phi|^(2L) with |Phi| = {float(np.max(np.abs(model.Phi))):.3g}, so its spectral radius cannot be "
            "computed (see model.discretization); a smaller h keeps it in range"
        )
    if not rho < 1.0 - EDGE_MARGIN:
        return PeriodicCovariance(L, rho, False, np.full((L, K), np.nan), "dense")
    sigma = np.linalg.solve(np.eye(K) - A, b)
    return PeriodicCovariance(L, rho, True, _forward(T, w, masks, sigma), "dense")


def _resets_everything(masks: np.ndarray) -> bool:
    """Whether both players transmit at some step of the period: then the period map is zero."""
    return bool(np.any(~np.any(masks, axis=1)))


def _forward(T: Any, w: np.ndarray, masks: np.ndarray, sigma0: np.ndarray) -> np.ndarray:
    """``Σ_0 … Σ_{L−1}`` from ``Σ_0`` by the recursion (``T`` a matrix, or a function on vech)."""
    apply = T if callable(T) else (lambda x: T @ x)
    out = np.empty((len(masks), len(sigma0)))
    s = sigma0
    for k, v in enumerate(masks):
        out[k] = s
        s = v * (apply(s) + w)
    return out


def _matrix_free(model: ErrorModel, masks: np.ndarray) -> PeriodicCovariance:
    from .krylov import gmres

    N = 2 * model.n
    rows, cols = tri_indices(N)
    Phi = model.Phi
    w = vech(model.W)
    K = len(w)

    def congruence(x: np.ndarray) -> np.ndarray:
        X = np.zeros((N, N))
        X[rows, cols] = x
        X[cols, rows] = x
        return vech(Phi @ X @ Phi.T)

    def period_map(x: np.ndarray) -> np.ndarray:
        for v in masks:
            x = v * congruence(x)
        return x

    b = np.zeros(K)
    with np.errstate(all="ignore"):
        for v in masks:
            b = v * (congruence(b) + w)
    L = len(masks)
    if _resets_everything(masks):
        rho = 0.0
    elif K <= RADIUS_DENSE_MAX_K:
        rho = formed_radius(Phi, masks, rows, cols)
    else:
        rho = arpack_radius(period_map, vech(np.eye(N)), K)
    if not rho < 1.0 - EDGE_MARGIN:
        return PeriodicCovariance(L, rho, False, np.full((L, K), np.nan), "matrix-free")
    if not np.all(np.isfinite(b)):
        raise NumericalRangeError(
            f"the covariances of this pair (L = {L}) overflow double precision between resets "
            "(see model.discretization); a smaller h keeps them in range"
        )
    if not np.any(b):
        # Both players transmit at the period's last step: every error is reset, Σ_0 = 0.
        return PeriodicCovariance(L, rho, True, _forward(congruence, w, masks, b), "matrix-free")
    scale = float(np.linalg.norm(b))
    V = np.empty((GMRES_ITERATIONS_ESTIMATE * 4 + 1, K))
    x, _, _ = gmres(lambda y: y - period_map(y), b, PERIODIC_GMRES_RTOL * scale, V.shape[0] - 1, V)
    x = np.ravel(x)
    residual = float(np.linalg.norm(b - (x - period_map(x))))
    if not residual <= PERIODIC_RESIDUAL_MAX * scale and K <= FORMED_SOLVE_MAX_K:
        # GMRES stalls next to the edge of D (its iterations grow like 1/(1 - rho)); the formed map
        # is solved by LU instead, its conditioning about 1/(1 - rho).
        with np.errstate(all="ignore"):
            x = np.linalg.solve(np.eye(K) - period_matrix(Phi, masks, rows, cols), b)
        residual = float(np.linalg.norm(b - (x - period_map(x))))
    if not residual <= PERIODIC_RESIDUAL_MAX * scale:
        raise NumericalRangeError(
            f"the matrix-free periodic solve (L = {L}, rho = {rho:.6g}) reached a relative residual of "
            f"{residual / scale:.3g}, above {PERIODIC_RESIDUAL_MAX:g}; the covariance is not computed"
        )
    return PeriodicCovariance(L, rho, True, _forward(congruence, w, masks, x), "matrix-free")


def _trace_weights(Lambda_tilde: np.ndarray) -> np.ndarray:
    """``ℓ`` with ``tr(Λ̃ X) = ℓ · vech X`` for symmetric ``X`` (off-diagonal entries count twice)."""
    rows, cols = tri_indices(Lambda_tilde.shape[0])
    return np.where(rows == cols, 1.0, 2.0) * Lambda_tilde[rows, cols]


@dataclass(frozen=True, eq=False)
class PolicyEvaluation:
    """The costs of one pair of scheduling policies, exactly.

    Outside the admissible set (``admissible`` false) the costs and ``Sigma`` are NaN.

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
    L : int
        The pair's period, in steps.
    J1, J2 : float
        Both players' costs per step (time averages over the period).
    estimation : float
        ``J̃* + (1/L) Σ_k tr(Λ̃ Σ_k)``: the part both costs share.
    rate1, rate2 : float
        Transmissions per step.
    rho : float
        Spectral radius of the period map.
    admissible : bool
    Sigma : ndarray
        The time average of the post-reset covariances.
    method : str
        How the period map was solved: ``"dense"`` or ``"matrix-free"``.
    covariance : PeriodicCovariance
        Every post-reset covariance of the period.
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    L: int
    J1: float
    J2: float
    estimation: float
    rate1: float
    rate2: float
    rho: float
    admissible: bool
    Sigma: np.ndarray
    method: str
    covariance: PeriodicCovariance = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The evaluation as JSON-ready values (``None`` for what does not exist outside ``D``).

        Returns
        -------
        dict
            ``policy1``, ``policy2`` (each with its ``kind`` and parameters), ``L``, ``J1``, ``J2``,
            ``estimation``, ``rate1``, ``rate2``, ``rho``, ``admissible``, ``Sigma``, ``method``.
        """

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "L": self.L,
            "J1": num(self.J1),
            "J2": num(self.J2),
            "estimation": num(self.estimation),
            "rate1": self.rate1,
            "rate2": self.rate2,
            "rho": num(self.rho),
            "admissible": self.admissible,
            "Sigma": self.Sigma.tolist() if self.admissible else None,
            "method": self.method,
        }

    def format(self) -> str:
        """The evaluation as text; outside the admissible set, says so instead of a cost.

        Returns
        -------
        str
        """
        lines = [
            f"player 1: {self.policy1.label()}   player 2: {self.policy2.label()}   period L = {self.L} step(s)",
            (
                f"rho of the period map = {self.rho:.10g}   transmissions per step: player 1 {self.rate1:.6g}, "
                f"player 2 {self.rate2:.6g}"
            ),
        ]
        if not self.admissible:
            lines.append(
                "NOT ADMISSIBLE: rho >= 1, the error covariance has no periodic steady state; no cost is "
                "defined for this pair."
            )
            return "\n".join(lines)
        lines += [
            f"J1 = {self.J1:.12g}   (player 1 minimises)",
            f"J2 = {self.J2:.12g}   (player 2 maximises)",
            f"estimation part J~* + mean tr(Lambda~ Sigma_k) = {self.estimation:.12g}",
            "mean post-reset error covariance over the period:",
            format_matrix(self.Sigma),
        ]
        return "\n".join(lines)


def evaluate_policies(cm: CostModel, policy1: Any, policy2: Any, strict: bool = False) -> PolicyEvaluation:
    """Both players' costs when they schedule by ``policy1`` and ``policy2`` (see the module docstring).

    Parameters
    ----------
    cm : CostModel
        The game's cost model (its error model and its prices).
    policy1, policy2 : SchedulingPolicy or float
        A probability of not transmitting stands for its Bernoulli policy.
    strict : bool
        Raise :class:`~model.InadmissibleError` instead of flagging a pair outside the admissible set.

    Returns
    -------
    PolicyEvaluation

    Raises
    ------
    PolicyError
        A closed-loop policy, or a pair out of reach (:func:`check_schedule`).
    InadmissibleError
        With ``strict``, ``ρ >= 1``.
    """
    pol1, pol2 = as_policy(policy1, "policy1"), as_policy(policy2, "policy2")
    em = cm.error_model
    cov = periodic_covariance(em, pol1, pol2)
    r1, r2 = pol1.rate, pol2.rate
    lam11, lam12, lam21, lam22, c = (float(v) for v in cm.theta)
    if not cov.admissible:
        if strict:
            raise InadmissibleError(
                f"the pair {pol1.label()}, {pol2.label()} is outside the admissible set: rho = {cov.rho:.6g} "
                ">= 1, so the error covariance has no periodic steady state"
            )
        N = 2 * em.n
        nan = math.nan
        return PolicyEvaluation(
            pol1, pol2, cov.L, nan, nan, nan, r1, r2, cov.rho, False, np.full((N, N), nan), cov.method, cov
        )
    with np.errstate(all="ignore"):
        mean_trace = float(np.mean(cov.sigmas @ _trace_weights(em.Lambda_tilde)))
        E = em.J_tilde_star + mean_trace
        J1 = E + c * (lam11 * r1 + lam12 * r2)
        J2 = E - c * (lam21 * r1 + lam22 * r2)
    if not (math.isfinite(J1) and math.isfinite(J2) and np.all(np.isfinite(cov.sigmas))):
        raise NumericalRangeError(
            f"the costs of {pol1.label()}, {pol2.label()} are not finite numbers although rho = {cov.rho:.6g} < 1: "
            "the covariances overflow double precision (see model.discretization); a smaller h keeps them in range"
        )
    return PolicyEvaluation(pol1, pol2, cov.L, J1, J2, E, r1, r2, cov.rho, True, cov.mean(), cov.method, cov)
