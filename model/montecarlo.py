"""Monte Carlo costs of any pair of scheduling policies, on the discretised error model, for a batch at once.

The post-reset error ``e = (e1, e2)`` (``2n`` entries, :mod:`model.discretization`) obeys

    e⁻ = Φ e + w,   w ~ N(0, W),        e⁺ = reset(e⁻),

where the reset zeroes player ``i``'s block when it transmits: a Bernoulli player with
probability ``1 − p`` independently of everything, a periodic one at the steps
``k ≡ offset (mod period)`` (``k`` counted from the start, burn-in included; its measured
rate is off ``1/period`` by less than ``1/steps``), a threshold player when ``e_i⁻' S_i e_i⁻ ≥ δ_i²``
(:mod:`model.policies`).  The costs are time averages under the stationary law of the
post-reset error, as for the exact open-loop costs (:mod:`model.periodic`):

    J1 = J̃* + E tr(Λ̃ e e') + c (λ11 r1 + λ12 r2),
    J2 = J̃* + E tr(Λ̃ e e') − c (λ21 r1 + λ22 r2),

with the rates ``r_i`` estimated from the same paths.

A *batch* of policy pairs is simulated with common random numbers: every pair sees the
same noise ``w`` and the same uniform draws of its Bernoulli players, so that the
difference of two nearby pairs' costs (:meth:`MonteCarloBatch.difference`) has a far
smaller interval than either cost.  The paths are split into blocks of
``block_paths``; block ``b`` draws its noise from ``SeedSequence(seed, spawn_key=(b, 0))``
and player ``i``'s uniforms from ``(b, i)``, so a pair's numbers depend on the seed and the
block size only — not on the batch it is in, nor on where the blocks run (in this process, a
``concurrent.futures`` pool, a Dask client, or :mod:`nash.sweeps.execution`'s
executors).

Intervals are 99 % Student-t intervals across paths (the paths are independent) or, with
fewer than :data:`MIN_PATHS_ACROSS` paths, by batch means over :data:`TIME_BATCHES`
stretches of time.  Every path starts at ``e = 0`` and the first ``burn_in`` steps are
discarded.

Before anything is simulated, a pair whose error has no stationary second moment is
refused (:func:`check_divergence`); a path that still blows up is caught while it runs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .admissible import EDGE_MARGIN
from .errors import InadmissibleError, OptionError, PolicyError
from .formatting import format_matrix
from .names import ESTIMATE_METHODS, MONTE_CARLO_PATHS, MONTE_CARLO_STEPS
from .policies import Bernoulli, Periodic, SchedulingPolicy, Threshold, as_policy
from .validation import check_int

if TYPE_CHECKING:
    from .costs import CostModel
    from .discretization import ErrorModel

__all__ = [
    "BLOCK_PATHS",
    "CONFIDENCE",
    "DEFAULT_PATHS",
    "DEFAULT_STEPS",
    "ESTIMATE_METHODS",
    "MAX_MONTE_CARLO_BYTES",
    "MIN_PATHS_ACROSS",
    "TIME_BATCHES",
    "BlockResult",
    "BlockSpec",
    "MonteCarloBatch",
    "PolicyEstimate",
    "batch_bytes",
    "check_divergence",
    "effective_policy",
    "estimate_policies",
    "monte_carlo_batch",
    "run_block",
]

#: Confidence level of every interval.
CONFIDENCE = 0.99
#: Paths per block: the unit of work and of seeding (results depend on it, not on where blocks run).
BLOCK_PATHS = 1000
#: Default number of paths.
DEFAULT_PATHS = MONTE_CARLO_PATHS
#: Default number of measured steps per path (after the burn-in).
DEFAULT_STEPS = MONTE_CARLO_STEPS
#: From this many paths on, intervals are across paths; below, by batch means over time.
MIN_PATHS_ACROSS = 10
#: Stretches of time of the batch means (fewer than MIN_PATHS_ACROSS paths).
TIME_BATCHES = 20
#: Largest memory a batch may take (working arrays of a block and the stored per-path samples).
MAX_MONTE_CARLO_BYTES = 1024**3
#: An error entry beyond this size means the simulation diverged.
BLOWUP = 1e100
#: Steps between the checks for a blow-up (and between updates of the progress bar).
CHECK_EVERY = 256


def effective_policy(policy: SchedulingPolicy) -> SchedulingPolicy:
    """The policy as simulated: a threshold of 0 is ``Bernoulli(0)`` and one of inf ``Bernoulli(1)``.

    Parameters
    ----------
    policy : SchedulingPolicy

    Returns
    -------
    SchedulingPolicy
        ``policy`` itself unless it is a threshold policy with an open-loop equivalent.
    """
    if isinstance(policy, Threshold):
        return policy.open_loop_equivalent() or policy
    return policy


def check_divergence(em: ErrorModel, policy1: SchedulingPolicy, policy2: SchedulingPolicy) -> float:
    """The spectral radius that decides whether the pair's error has a stationary second moment (< 1).

    A threshold player with ``δ < inf`` keeps its own post-reset block bounded
    (``e_i' S_i e_i < δ_i²``), whatever the other does.  So with one such player the
    question is the other block's alone: a periodic player resets it once a period
    (``ρ = 0``), a Bernoulli one with probability ``1 − p`` (``ρ = p ρ(Φ_jj)²``, the
    mean-square radius of ``X ↦ p Φ_jj X Φ_jj'``).  With two open-loop players (after
    :func:`effective_policy`) it is the period map's radius of :mod:`model.periodic`.

    Parameters
    ----------
    em : ErrorModel
    policy1, policy2 : SchedulingPolicy

    Returns
    -------
    float
        ``ρ``; 0 when both players use finite thresholds.
    """
    from .periodic import periodic_covariance

    pols = (effective_policy(policy1), effective_policy(policy2))
    if all(p.open_loop for p in pols):
        return periodic_covariance(em, *pols).rho
    rho = 0.0
    for j, pol in enumerate(pols, start=1):
        if isinstance(pol, Bernoulli) and pol.p > 0.0:
            radius = float(np.max(np.abs(np.linalg.eigvals(em.Phi_block(j, j)))))
            rho = max(rho, pol.p * radius**2)
    return rho


def _refuse_divergent(em: ErrorModel, pol1: SchedulingPolicy, pol2: SchedulingPolicy, where: str) -> None:
    rho = check_divergence(em, pol1, pol2)
    if not rho < 1.0 - EDGE_MARGIN:
        raise InadmissibleError(
            f"{where}the pair {pol1.label()}, {pol2.label()} has no stationary error (rho = {rho:.6g} >= 1: a "
            "block that is reset too rarely grows without bound), so there is no steady-state cost to estimate"
        )


@dataclass(frozen=True, eq=False)
class BlockSpec:
    """What a block of paths needs, as plain arrays (picklable: sent to pool or cluster workers).

    Attributes
    ----------
    Phi, root : ndarray
        ``Φ`` and a square root ``R`` of ``W`` (``w = R ξ``).
    n, steps, burn_in, batches : int
        Plant dimension, measured steps, discarded steps, time batches of the batch means (1: none).
    seed : int
    kind : ndarray
        ``2 × B`` class codes per player: 0 Bernoulli, 1 periodic, 2 threshold.
    p, period, offset, delta2 : ndarray
        ``2 × B`` parameters (unused entries 0).
    weights : tuple
        Per player, a tuple of ``(S, member indices)`` groups of its threshold members.
    """

    Phi: np.ndarray
    root: np.ndarray
    n: int
    steps: int
    burn_in: int
    batches: int
    seed: int
    kind: np.ndarray
    p: np.ndarray
    period: np.ndarray
    offset: np.ndarray
    delta2: np.ndarray
    weights: tuple


_BERNOULLI, _PERIODIC, _THRESHOLD = 0, 1, 2


@dataclass(frozen=True, eq=False)
class BlockResult:
    """The sums of one block: per time batch, member and path, of ``vech(e e')`` pooled over paths and of
    the transmissions and quadratic terms per path.

    Attributes
    ----------
    block, paths : int
    vech : ndarray
        ``batches × K × B × paths``: sums over the measured steps of each entry of ``vech(e e')``.
    counts : ndarray
        ``batches × 2 × B × paths``: transmissions of each player.
    """

    block: int
    paths: int
    vech: np.ndarray
    counts: np.ndarray


def _decide(
    spec: BlockSpec, i: int, x: np.ndarray, step: int, u: np.ndarray | None, out: np.ndarray
) -> np.ndarray:
    """Player ``i``'s transmissions at ``step`` (``B × paths`` bools) from the pre-decision error ``x``."""
    n = spec.n
    kind = spec.kind[i]
    block = x[i * n : (i + 1) * n]
    if np.all(kind == _THRESHOLD):
        _threshold_test(spec, i, block, out)
        return out
    B = kind.shape[0]
    tx = np.zeros((B, x.shape[2]), dtype=bool)
    if np.any(kind == _THRESHOLD):
        _threshold_test(spec, i, block, out)
        tx |= out & (kind == _THRESHOLD)[:, None]
    bern = kind == _BERNOULLI
    if np.any(bern):
        tx |= bern[:, None] & (u[None, :] >= spec.p[i][:, None])
    per = kind == _PERIODIC
    if np.any(per):
        phase = np.zeros(B, dtype=bool)
        phase[per] = (step % spec.period[i][per]) == spec.offset[i][per]
        tx |= phase[:, None]
    out[...] = tx
    return out


def _threshold_test(spec: BlockSpec, i: int, block: np.ndarray, out: np.ndarray) -> None:
    """``out = e_i⁻' S e_i⁻ >= δ²`` for player ``i``'s threshold members (other rows are left as computed)."""
    d2 = spec.delta2[i][:, None]
    groups = spec.weights[i]
    if len(groups) == 1 and groups[0][0] is None:  # S = I for every threshold member
        if block.shape[0] == 1:
            np.greater_equal(block[0] * block[0], d2, out=out)
        else:
            np.greater_equal(np.einsum("abp,abp->bp", block, block), d2, out=out)
        return
    for S, members in groups:
        sub = block[:, members]
        Sx = sub if S is None else np.einsum("ac,cbp->abp", S, sub)
        out[members] = np.einsum("abp,abp->bp", Sx, sub) >= d2[members]


def run_block(
    spec: BlockSpec, block: int, paths: int, progress: Callable[[int], None] | None = None
) -> BlockResult:
    """Simulate one block of paths for every pair of the batch (see the module docstring).

    Parameters
    ----------
    spec : BlockSpec
        The batch.
    block : int
        The block's number (it chooses the block's random streams).
    paths : int
        Paths in this block.
    progress : callable, optional
        Called with the number of steps done since the last call.

    Returns
    -------
    BlockResult

    Raises
    ------
    InadmissibleError
        A path blew up (an error entry not finite or beyond :data:`BLOWUP`).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # a path that overflows is caught as diverged
        return _run_block(spec, block, paths, progress)


def _run_block(
    spec: BlockSpec, block: int, paths: int, progress: Callable[[int], None] | None
) -> BlockResult:
    n, N = spec.n, 2 * spec.n
    B = spec.kind.shape[1]
    noise = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 0)))
    coins = [
        np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 1 + i))) for i in range(2)
    ]
    drawn = [bool(np.any(spec.kind[i] == _BERNOULLI)) for i in range(2)]
    rows, cols = np.triu_indices(N)
    K = len(rows)
    vech = np.zeros((spec.batches, K, B, paths))
    counts = np.zeros((spec.batches, 2, B, paths))
    e = np.zeros((N, B, paths))
    x = np.empty_like(e)
    tx = [np.empty((B, paths), dtype=bool) for _ in range(2)]
    prod = np.empty((B, paths))
    Phi, root = spec.Phi, spec.root
    total = spec.burn_in + spec.steps
    done = 0
    for step in range(total):
        w = root @ noise.standard_normal((N, paths))
        np.matmul(Phi, e.reshape(N, -1), out=x.reshape(N, -1))
        x += w[:, None, :]
        for i in range(2):
            u = coins[i].random(paths) if drawn[i] else None
            t = _decide(spec, i, x, step, u, tx[i])
            for a in range(i * n, (i + 1) * n):
                np.copyto(x[a], 0.0, where=t)
        e, x = x, e
        k = step - spec.burn_in
        if k >= 0:
            b = k * spec.batches // spec.steps
            acc = vech[b]
            for j, (r, c) in enumerate(zip(rows, cols)):
                np.multiply(e[r], e[c], out=prod)
                acc[j] += prod
            counts[b, 0] += tx[0]
            counts[b, 1] += tx[1]
        if (step + 1) % CHECK_EVERY == 0 or step + 1 == total:
            size = float(np.max(np.abs(e))) if e.size else 0.0
            if not size <= BLOWUP:
                raise InadmissibleError(
                    f"the simulation diverged at step {step + 1} (an error entry reached {size:.3g}): the "
                    "pair has no stationary error"
                )
            if progress is not None:
                progress(step + 1 - done)
            done = step + 1
    return BlockResult(block, paths, vech, counts)


def _interval(samples: np.ndarray) -> tuple[float, float]:
    """99 % Student-t interval of the mean of ``samples`` (last axis); a point when they are all equal."""
    from scipy.stats import t as student_t

    k = samples.shape[-1]
    mean = samples.mean(axis=-1)
    half = student_t.ppf(0.5 + CONFIDENCE / 2, k - 1) * samples.std(axis=-1, ddof=1) / math.sqrt(k)
    return float(mean - half), float(mean + half)


@dataclass(frozen=True, eq=False)
class PolicyEstimate:
    """The costs of one pair of scheduling policies: exact where a route exists, else by Monte Carlo.

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
    J1, J2 : float
        Both players' costs per step.
    J1_ci, J2_ci : tuple of float
        99 % intervals (a point ``(J, J)`` for an exact answer).
    estimation : float
        ``J̃* + E tr(Λ̃ e e')``: the part both costs share.
    rate1, rate2 : float
        Transmissions per step.
    rate1_ci, rate2_ci : tuple of float
    Sigma : ndarray
        The mean post-reset error covariance ``E e e'``.
    exact : bool
        Whether the numbers are the exact route's (:mod:`model.periodic`, :mod:`model.threshold`).
    method : str
        ``"open-loop exact"``, ``"fredholm"`` or ``"monte carlo"``.
    error_bound : float
        The exact route's estimated absolute error of ``E tr(Λ̃ e e')`` and the rates (0 for open loop);
        NaN for Monte Carlo.
    paths, steps, burn_in : int
        Monte Carlo sizes (0 for an exact answer).
    seed : int or None
    ci_method : str
    wall_time_s : float
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    J1: float
    J2: float
    J1_ci: tuple[float, float]
    J2_ci: tuple[float, float]
    estimation: float
    rate1: float
    rate2: float
    rate1_ci: tuple[float, float]
    rate2_ci: tuple[float, float]
    Sigma: np.ndarray
    exact: bool
    method: str
    error_bound: float = math.nan
    paths: int = 0
    steps: int = 0
    burn_in: int = 0
    seed: int | None = None
    ci_method: str = "exact"
    wall_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The estimate as JSON-ready values.

        Returns
        -------
        dict
            ``policy1``, ``policy2`` (their ``to_dict()``), ``J1``, ``J2``, ``J1_ci``, ``J2_ci`` (two-element
            lists), ``estimation``, ``rate1``, ``rate2``, ``rate1_ci``, ``rate2_ci``, ``Sigma``, ``exact``,
            ``method``, ``error_bound``, ``paths``, ``steps``, ``burn_in``, ``seed``, ``confidence``,
            ``ci_method``, ``wall_time_s``.
        """
        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "J1": self.J1,
            "J2": self.J2,
            "J1_ci": list(self.J1_ci),
            "J2_ci": list(self.J2_ci),
            "estimation": self.estimation,
            "rate1": self.rate1,
            "rate2": self.rate2,
            "rate1_ci": list(self.rate1_ci),
            "rate2_ci": list(self.rate2_ci),
            "Sigma": self.Sigma.tolist(),
            "exact": self.exact,
            "method": self.method,
            "error_bound": None if math.isnan(self.error_bound) else self.error_bound,
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "seed": self.seed,
            "confidence": CONFIDENCE,
            "ci_method": self.ci_method,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """The estimate as text, saying first whether it is exact or simulated.

        Returns
        -------
        str
        """
        head = f"player 1: {self.policy1.label()}   player 2: {self.policy2.label()}"
        if self.exact:
            how = {
                "fredholm": "EXACT (scalar threshold against a player that transmits every step: Fredholm "
                "equation of the stationary law, Nystrom with Gauss-Legendre nodes)",
                "open-loop exact": "EXACT (open-loop schedules: periodic Stein equation)",
            }.get(self.method, f"EXACT ({self.method})")
            bound = f"; estimated error {self.error_bound:.1e}" if self.error_bound > 0 else ""
            lines = [head, how + bound]

            def row(name: str, v: float, ci: tuple[float, float]) -> str:
                return f"{name} = {v:.12g}"
        else:
            lines = [
                head,
                (
                    f"SIMULATED (Monte Carlo on the error model): {self.paths} path(s) x {self.steps} steps after "
                    f"a burn-in of {self.burn_in}, seed {self.seed}; {CONFIDENCE:.0%} intervals {self.ci_method}"
                ),
            ]

            def row(name: str, v: float, ci: tuple[float, float]) -> str:
                return f"{name} = {v:.8g}   99% CI [{ci[0]:.8g}, {ci[1]:.8g}]"

        lines += [
            row("J1", self.J1, self.J1_ci) + "   (player 1 minimises)",
            row("J2", self.J2, self.J2_ci) + "   (player 2 maximises)",
            row("transmissions per step, player 1", self.rate1, self.rate1_ci),
            row("transmissions per step, player 2", self.rate2, self.rate2_ci),
            f"estimation part J~* + E tr(Lambda~ e e') = {self.estimation:.10g}",
            "mean post-reset error covariance E e e':",
            format_matrix(self.Sigma),
        ]
        if not self.exact:
            lines.append(f"wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class MonteCarloBatch:
    """Monte Carlo costs of a batch of policy pairs simulated with common random numbers.

    The samples are per path (or per stretch of time, see ``ci_method``), in the same order for every
    pair, so a difference of two pairs' samples is a sample of the difference of their costs.

    Attributes
    ----------
    pairs : tuple of (SchedulingPolicy, SchedulingPolicy)
    J1_samples, J2_samples : ndarray
        ``B × S`` samples of each pair's costs.
    rate_samples : ndarray
        ``B × 2 × S`` samples of both players' rates.
    estimation_samples : ndarray
        ``B × S`` samples of ``J̃* + tr(Λ̃ e e')``.
    Sigma : ndarray
        ``B × 2n × 2n`` mean post-reset error covariances.
    paths, steps, burn_in, block_paths : int
    seed : int
    ci_method : str
    wall_time_s : float
    """

    pairs: tuple
    J1_samples: np.ndarray
    J2_samples: np.ndarray
    rate_samples: np.ndarray
    estimation_samples: np.ndarray
    Sigma: np.ndarray
    paths: int
    steps: int
    burn_in: int
    block_paths: int
    seed: int
    ci_method: str
    wall_time_s: float

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def J1(self) -> np.ndarray:
        """Every pair's ``J1``."""
        return self.J1_samples.mean(axis=1)

    @property
    def J2(self) -> np.ndarray:
        """Every pair's ``J2``."""
        return self.J2_samples.mean(axis=1)

    def estimate(self, k: int) -> PolicyEstimate:
        """Pair ``k``'s costs, rates and intervals.

        Parameters
        ----------
        k : int
            The pair's index in the batch.

        Returns
        -------
        PolicyEstimate
        """
        pol1, pol2 = self.pairs[k]
        r = self.rate_samples[k]
        return PolicyEstimate(
            policy1=pol1,
            policy2=pol2,
            J1=float(self.J1_samples[k].mean()),
            J2=float(self.J2_samples[k].mean()),
            J1_ci=_interval(self.J1_samples[k]),
            J2_ci=_interval(self.J2_samples[k]),
            estimation=float(self.estimation_samples[k].mean()),
            rate1=float(r[0].mean()),
            rate2=float(r[1].mean()),
            rate1_ci=_interval(r[0]),
            rate2_ci=_interval(r[1]),
            Sigma=self.Sigma[k],
            exact=False,
            method="monte carlo",
            paths=self.paths,
            steps=self.steps,
            burn_in=self.burn_in,
            seed=self.seed,
            ci_method=self.ci_method,
            wall_time_s=self.wall_time_s,
        )

    def difference(self, k: int, j: int, player: int) -> tuple[float, tuple[float, float]]:
        """``J_player(pair k) − J_player(pair j)`` with its 99 % interval (common random numbers).

        Parameters
        ----------
        k, j : int
            Indices of two pairs of the batch.
        player : {1, 2}

        Returns
        -------
        (float, (float, float))
            The difference and its interval.
        """
        if player not in (1, 2):
            raise OptionError(f"player must be 1 or 2, got {player!r}")
        s = self.J1_samples if player == 1 else self.J2_samples
        d = s[k] - s[j]
        return float(d.mean()), _interval(d)

    def to_dict(self) -> dict[str, Any]:
        """The batch as JSON-ready values: ``pairs`` (each :meth:`PolicyEstimate.to_dict` without ``Sigma``)
        and the settings.

        Returns
        -------
        dict
        """
        rows = []
        for k in range(len(self)):
            d = self.estimate(k).to_dict()
            d.pop("Sigma")
            rows.append(d)
        return {
            "pairs": rows,
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "block_paths": self.block_paths,
            "seed": self.seed,
            "confidence": CONFIDENCE,
            "ci_method": self.ci_method,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """One line per pair: policies, both costs with intervals, both rates.

        Returns
        -------
        str
        """
        lines = [
            (
                f"{len(self)} pair(s), {self.paths} path(s) x {self.steps} steps (burn-in {self.burn_in}), seed "
                f"{self.seed}, common random numbers; SIMULATED, {CONFIDENCE:.0%} intervals {self.ci_method}"
            )
        ]
        for k in range(len(self)):
            est = self.estimate(k)
            lines.append(
                f"  {est.policy1.label()} vs {est.policy2.label()}: J1 = {est.J1:.8g} "
                f"[{est.J1_ci[0]:.8g}, {est.J1_ci[1]:.8g}], J2 = {est.J2:.8g} [{est.J2_ci[0]:.8g}, "
                f"{est.J2_ci[1]:.8g}], rates {est.rate1:.5f}, {est.rate2:.5f}"
            )
        return "\n".join(lines)


def batch_bytes(n: int, pairs: int, paths: int, block_paths: int) -> int:
    """Bytes a batch takes: a block's working arrays and every pair's stored per-path sums.

    Parameters
    ----------
    n : int
        Plant dimension.
    pairs, paths, block_paths : int

    Returns
    -------
    int
    """
    N = 2 * n
    K = N * (N + 1) // 2
    batches = 1 if paths >= MIN_PATHS_ACROSS else TIME_BATCHES
    per_path = batches * (K + 2)
    block = min(block_paths, paths)
    working = pairs * block * (2 * N + per_path + 4) * 8
    stored = pairs * paths * per_path * 8
    return working + stored


def _spec(
    em: ErrorModel,
    pairs: Sequence[tuple[SchedulingPolicy, SchedulingPolicy]],
    steps: int,
    burn_in: int,
    seed: int,
    batches: int,
) -> BlockSpec:
    n = em.n
    B = len(pairs)
    kind = np.zeros((2, B), dtype=np.int64)
    p = np.zeros((2, B))
    period = np.ones((2, B), dtype=np.int64)
    offset = np.zeros((2, B), dtype=np.int64)
    delta2 = np.zeros((2, B))
    weights = []
    for i in range(2):
        groups: dict[Any, list[int]] = {}
        for k, pair in enumerate(pairs):
            pol = pair[i]  # a threshold of 0 or inf stays one: the threshold test transmits always or never
            if isinstance(pol, Bernoulli):
                kind[i, k], p[i, k] = _BERNOULLI, pol.p
            elif isinstance(pol, Periodic):
                kind[i, k], period[i, k], offset[i, k] = _PERIODIC, pol.period, pol.offset
            elif isinstance(pol, Threshold):
                kind[i, k], delta2[i, k] = _THRESHOLD, pol.delta**2
                groups.setdefault(pol.weight, []).append(k)
            else:
                raise PolicyError(f"the Monte Carlo does not know the policy class of {pol.label()}")
        if not groups or set(groups) == {None}:
            weights.append(((None, np.arange(B)),))
        else:
            weights.append(
                tuple(
                    (None if S is None else np.array(S, dtype=float), np.array(members))
                    for S, members in groups.items()
                )
            )
    w, V = np.linalg.eigh(0.5 * (em.W + em.W.T))
    root = V * np.sqrt(np.clip(w, 0.0, None))
    return BlockSpec(
        Phi=np.ascontiguousarray(em.Phi),
        root=root,
        n=n,
        steps=steps,
        burn_in=burn_in,
        batches=batches,
        seed=seed,
        kind=kind,
        p=p,
        period=period,
        offset=offset,
        delta2=delta2,
        weights=tuple(weights),
    )


def _run_blocks(spec: BlockSpec, sizes: list[int], executor: Any, progress: bool | None) -> list[BlockResult]:
    """Every block, here or on ``executor``; the results in block order."""
    import sys

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    total = len(sizes) * (spec.burn_in + spec.steps)
    if executor is None:
        with tqdm(total=total, disable=not show, unit="step", desc="monte carlo", leave=False) as bar:
            return [run_block(spec, b, m, bar.update) for b, m in enumerate(sizes)]
    if hasattr(executor, "map_tasks"):
        return list(executor.map_tasks(run_block, [(spec, b, m) for b, m in enumerate(sizes)]))
    futures = [executor.submit(run_block, spec, b, m) for b, m in enumerate(sizes)]
    with tqdm(total=len(sizes), disable=not show, unit="block", desc="monte carlo", leave=False) as bar:
        out = []
        for f in futures:
            out.append(f.result())
            bar.update(1)
    return out


def monte_carlo_batch(
    cm: CostModel,
    pairs: Sequence[tuple[Any, Any]],
    paths: int = DEFAULT_PATHS,
    steps: int = DEFAULT_STEPS,
    burn_in: int | None = None,
    seed: int | None = None,
    block_paths: int = BLOCK_PATHS,
    executor: Any = None,
    progress: bool | None = None,
) -> MonteCarloBatch:
    """Monte Carlo costs of every pair of ``pairs`` with common random numbers (see the module docstring).

    A best-response search over a batch of thresholds is one call: ``pairs = [(Threshold(d), other) for d
    in grid]``, then :meth:`MonteCarloBatch.difference` compares any two with their interval.

    Parameters
    ----------
    cm : CostModel
        The game's cost model (error model and prices).
    pairs : sequence of (policy, policy)
        Player 1's and player 2's policies; a probability stands for its Bernoulli policy.
    paths : int
        Independent paths (each pair sees the same ones).
    steps : int
        Measured steps per path, after the burn-in.
    burn_in : int, optional
        Steps discarded at the start of every path (default ``steps // 10``).
    seed : int, optional
        The seed; ``None`` draws one (reported in the result, so the run can be repeated).
    block_paths : int
        Paths per block (the unit of work and of seeding).
    executor : optional
        Where the blocks run: ``None`` here; an object with ``map_tasks(fn, args)`` (the executors of
        :mod:`nash.sweeps.execution`) or with ``submit(fn, *args)`` (a ``concurrent.futures`` executor, a
        ``dask.distributed.Client``).
    progress : bool, optional
        A progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    MonteCarloBatch

    Raises
    ------
    OptionError
        Zero paths, steps or pairs, a negative burn-in or seed, fewer than :data:`TIME_BATCHES` steps with
        fewer than :data:`MIN_PATHS_ACROSS` paths, or a batch above :data:`MAX_MONTE_CARLO_BYTES` (the
        message gives the estimate).
    PolicyError
        A threshold weight whose size is not the game's.
    InadmissibleError
        A pair whose error has no stationary second moment (:func:`check_divergence`), or a path that blew up.
    """
    t0 = time.perf_counter()
    em = cm.error_model
    n = em.n
    if len(pairs) == 0:
        raise OptionError("pairs must hold at least one pair of policies, got none")
    checked = []
    for k, pair in enumerate(pairs):
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
            raise PolicyError(f"pairs[{k}] must be a pair (policy1, policy2), got {pair!r}")
        pol = tuple(as_policy(v, f"pairs[{k}].policy{i}") for i, v in enumerate(pair, start=1))
        for i, v in enumerate(pol, start=1):
            if isinstance(v, Threshold):
                v.weight_matrix(n, f"pairs[{k}].policy{i}.weight" if len(pairs) > 1 else f"policy{i}.weight")
        checked.append(pol)
    paths = check_int("paths", paths)
    steps = check_int("steps", steps)
    block_paths = check_int("block_paths", block_paths)
    burn_in = steps // 10 if burn_in is None else check_int("burn_in", burn_in, 0)
    if paths < MIN_PATHS_ACROSS and steps < TIME_BATCHES:
        raise OptionError(
            f"with fewer than {MIN_PATHS_ACROSS} paths the intervals are batch means over {TIME_BATCHES} stretches "
            f"of time: steps must be at least {TIME_BATCHES}, got {steps} (or give more paths)"
        )
    seed = int(np.random.SeedSequence().entropy % 2**63) if seed is None else check_int("seed", seed, 0)
    need = batch_bytes(n, len(checked), paths, block_paths)
    if need > MAX_MONTE_CARLO_BYTES:
        raise OptionError(
            f"the Monte Carlo of {len(checked)} pair(s) x {paths} paths would take about {need / 1024**2:.0f} MiB "
            f"(limit {MAX_MONTE_CARLO_BYTES / 1024**2:.0f} MiB): use fewer paths or pairs, or a smaller "
            "block_paths"
        )
    for k, (pol1, pol2) in enumerate(checked):
        _refuse_divergent(em, pol1, pol2, f"pairs[{k}]: " if len(checked) > 1 else "")
    batches = 1 if paths >= MIN_PATHS_ACROSS else TIME_BATCHES
    spec = _spec(em, checked, steps, burn_in, seed, batches)
    sizes = [min(block_paths, paths - s) for s in range(0, paths, block_paths)]
    results = sorted(_run_blocks(spec, sizes, executor, progress), key=lambda r: r.block)
    vech = np.concatenate([r.vech for r in results], axis=3)  # batches × K × B × paths
    counts = np.concatenate([r.counts for r in results], axis=3)  # batches × 2 × B × paths
    N = 2 * n
    rows, cols = np.triu_indices(N)
    Lt = em.Lambda_tilde
    ell = np.where(rows == cols, 1.0, 2.0) * Lt[rows, cols]
    lam11, lam12, lam21, lam22, c = (float(v) for v in cm.theta)
    if batches == 1:
        scale: Any = float(steps)
        v_s, c_s = vech[0], counts[0]  # K × B × paths, 2 × B × paths
        method = "across paths"
    else:
        scale = np.bincount(np.arange(steps) * batches // steps, minlength=batches).astype(float)
        v_s = np.moveaxis(vech.mean(axis=3), 0, 2)  # K × B × batches
        c_s = np.moveaxis(counts.mean(axis=3), 0, 2)  # 2 × B × batches
        method = f"by batch means over {batches} stretches of time"
    quad = np.tensordot(ell, v_s, axes=(0, 0)) / scale
    rates = np.moveaxis(c_s / scale, 0, 1)  # B × 2 × S
    estimation = em.J_tilde_star + quad
    J1 = estimation + c * (lam11 * rates[:, 0] + lam12 * rates[:, 1])
    J2 = estimation - c * (lam21 * rates[:, 0] + lam22 * rates[:, 1])
    pooled = vech.sum(axis=(0, 3)) / (steps * paths)  # K × B
    Sigma = np.zeros((len(checked), N, N))
    Sigma[:, rows, cols] = pooled.T
    Sigma[:, cols, rows] = pooled.T
    return MonteCarloBatch(
        pairs=tuple(checked),
        J1_samples=J1,
        J2_samples=J2,
        rate_samples=rates,
        estimation_samples=estimation,
        Sigma=Sigma,
        paths=paths,
        steps=steps,
        burn_in=burn_in,
        block_paths=block_paths,
        seed=seed,
        ci_method=method,
        wall_time_s=time.perf_counter() - t0,
    )


def _open_loop_estimate(
    cm: CostModel, pol1: SchedulingPolicy, pol2: SchedulingPolicy, shown: tuple
) -> PolicyEstimate:
    from .periodic import evaluate_policies

    ev = evaluate_policies(cm, pol1, pol2)
    if not ev.admissible:
        raise InadmissibleError(
            f"the pair {shown[0].label()}, {shown[1].label()} has no stationary error (rho = {ev.rho:.6g} >= 1: a "
            "block that is reset too rarely grows without bound), so there is no steady-state cost"
        )
    return PolicyEstimate(
        policy1=shown[0],
        policy2=shown[1],
        J1=ev.J1,
        J2=ev.J2,
        J1_ci=(ev.J1, ev.J1),
        J2_ci=(ev.J2, ev.J2),
        estimation=ev.estimation,
        rate1=ev.rate1,
        rate2=ev.rate2,
        rate1_ci=(ev.rate1, ev.rate1),
        rate2_ci=(ev.rate2, ev.rate2),
        Sigma=ev.Sigma,
        exact=True,
        method="open-loop exact",
        error_bound=0.0,
    )


def estimate_policies(
    cm: CostModel,
    policy1: Any,
    policy2: Any,
    method: str = "auto",
    paths: int = DEFAULT_PATHS,
    steps: int = DEFAULT_STEPS,
    burn_in: int | None = None,
    seed: int | None = None,
    block_paths: int = BLOCK_PATHS,
    executor: Any = None,
    progress: bool | None = None,
) -> PolicyEstimate:
    """Both players' costs under any pair of policies: exact where a route exists, else by Monte Carlo.

    Exact routes (``exact=True``): two open-loop policies (a threshold of 0 is ``Bernoulli(0)``, of inf
    ``Bernoulli(1)``) by :func:`model.periodic.evaluate_policies`; a scalar threshold player against one
    that transmits at every step by :func:`model.threshold.exact_threshold_route`.  Anything else is
    simulated (:func:`monte_carlo_batch` with one pair).

    Parameters
    ----------
    cm : CostModel
    policy1, policy2 : SchedulingPolicy or float
    method : {"auto", "exact", "montecarlo"}
        ``"exact"`` refuses a pair without an exact route; ``"montecarlo"`` simulates even where one exists.
    paths, steps, burn_in, seed, block_paths, executor, progress
        As for :func:`monte_carlo_batch` (unused by an exact answer).

    Returns
    -------
    PolicyEstimate

    Raises
    ------
    OptionError
        A bad method or Monte Carlo size (see :func:`monte_carlo_batch`).
    PolicyError
        ``method="exact"`` for a pair without an exact route; a weight of the wrong size.
    InadmissibleError
        The pair's error has no stationary second moment.

    Examples
    --------
    >>> from model import cost_model, load_game
    >>> from model.policies import Bernoulli, Threshold
    >>> cm = cost_model(load_game("examples/scalar.toml"))
    >>> est = estimate_policies(cm, Threshold(0.3), Bernoulli(0.0))
    >>> est.exact, est.method, round(est.rate1, 6)
    (True, 'fredholm', 0.477511)
    """
    from .threshold import exact_threshold_route

    if method not in ESTIMATE_METHODS:
        raise OptionError(f"method must be one of {list(ESTIMATE_METHODS)}, got {method!r}")
    pol1, pol2 = as_policy(policy1, "policy1"), as_policy(policy2, "policy2")
    for i, pol in ((1, pol1), (2, pol2)):
        if isinstance(pol, Threshold):
            pol.weight_matrix(cm.error_model.n, f"policy{i}.weight")
    if method != "montecarlo":
        eff = (effective_policy(pol1), effective_policy(pol2))
        if all(p.open_loop for p in eff):
            return _open_loop_estimate(cm, eff[0], eff[1], (pol1, pol2))
        try:
            exact = exact_threshold_route(cm, pol1, pol2)
        except OptionError as exc:
            if method == "exact":
                raise PolicyError(
                    f"the exact route for {pol1.label()}, {pol2.label()} is out of reach: {exc}"
                ) from None
            exact = None  # out of reach: simulated instead, and the answer says so
        if exact is not None:
            return exact
        if method == "exact":
            raise PolicyError(
                f"the pair {pol1.label()}, {pol2.label()} has no exact route (exact: two open-loop policies, or a "
                "scalar threshold player against one that transmits at every step); simulate it"
            )
    batch = monte_carlo_batch(
        cm, [(pol1, pol2)], paths, steps, burn_in, seed, block_paths, executor=executor, progress=progress
    )
    return batch.estimate(0)
