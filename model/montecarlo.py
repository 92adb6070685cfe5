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

This module is the batch driver (checks, blocks, samples).  A block of paths is described and run
by :mod:`model.montecarlo_blocks`, whose step loop is compiled (:mod:`model.montecarlo_kernel`,
numba, imported when the first block runs); the results live in :mod:`model.montecarlo_results`.
Their public names are importable from here too.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .admissible import EDGE_MARGIN
from .errors import InadmissibleError, OptionError, PolicyError
from .montecarlo_blocks import STEP_CHUNK, BlockResult, BlockSpec, block_spec, run_block
from .montecarlo_results import CONFIDENCE, MonteCarloBatch, PolicyEstimate
from .names import ESTIMATE_METHODS, MONTE_CARLO_PATHS, MONTE_CARLO_STEPS
from .policies import Bernoulli, SchedulingPolicy, Threshold, as_policy
from .progress import progress_bar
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
    working = pairs * block * (N + per_path) * 8 + STEP_CHUNK * block * (N + 2) * 8  # errors, sums, numbers
    stored = pairs * paths * per_path * 8
    return working + stored


def _run_blocks(spec: BlockSpec, sizes: list[int], executor: Any, progress: bool | None) -> list[BlockResult]:
    """Every block, here or on ``executor``; the results in block order."""
    total = len(sizes) * (spec.burn_in + spec.steps)
    if executor is None:
        with progress_bar(total, progress, "step", "monte carlo", leave=False) as bar:
            return [run_block(spec, b, m, bar.update) for b, m in enumerate(sizes)]
    if hasattr(executor, "map_tasks"):
        return list(executor.map_tasks(run_block, [(spec, b, m) for b, m in enumerate(sizes)]))
    futures = [executor.submit(run_block, spec, b, m) for b, m in enumerate(sizes)]
    with progress_bar(len(sizes), progress, "block", "monte carlo", leave=False) as bar:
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
    spec = block_spec(em, checked, steps, burn_in, seed, batches)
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
