"""Monte Carlo simulation of the closed loop: what the scheduling policies really cost.

The continuous-time loop of ``docs/model.md`` §2 is simulated on a fine grid
``dt = h/m``.  Its state ``z = [x; x̂1; x̂2]`` obeys, between transmissions, the
linear SDE

    dz = 𝒜 z dt + 𝒢 dW,   𝒜 = [[A, −B1K1, B2K2], [0, Ã, 0], [0, 0, Ã]],   𝒢 = [G; 0; 0],

(controls ``u1 = −K1 x̂1``, ``u2 = K2 x̂2`` from each player's own estimate,
estimates following ``Ã``).  Each fine step uses the exact transition ``e^{𝒜dt}``
and the exact noise covariance of the step (Van Loan), so the paths are exact
samples of the loop at the grid points.  At every scheduling step ``k`` (the
multiples of ``h``, counted from the start of the simulation, burn-in included)
each player transmits by its scheduling policy (:mod:`model.policies`): a
Bernoulli player with probability ``1 − p``, independently of everything; a
periodic one exactly when ``k mod period = offset``.  A transmission resets that
player's estimate to ``x``.  Only open-loop schedules are simulated: a policy
that depends on the estimation error is refused.

The running cost ``|x|²_Q + |u1|²_R1 − |u2|²_R2`` is integrated by the trapezoid
rule on the fine grid, with the value just after a reset starting the next
interval.  Its expectation is the trapezoid rule applied to the smooth function
``t ↦ E[c(z_t)]``, so the quadrature is the only error, of order ``dt²``
(``substeps=m`` shrinks it as ``1/m²``).  Transmissions are counted per step and
priced as in :mod:`model.costs` (``c = 1`` per step or ``1/h`` per unit time).

Statistics are streamed (memory independent of the horizon); trajectories are
kept only on request, optionally thinned.  A burn-in at the start of the
horizon (default 10 %) is discarded so that the estimates are those of the
steady state; with a schedule of period ``L > 1`` (the least common multiple of
the players' periods) it is lengthened by less than ``L`` steps so that the
measured span is a whole number of periods, whose average is the exact cost's.
What a run returns, :class:`SimulationResult` and :class:`Trajectories`, is
:mod:`model.simulation_results`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .admissible import spectral_radius
from .costs import cost_model
from .errors import InadmissibleError, OptionError, PolicyError
from .game import Game
from .pace import Pace
from .periodic import PolicyEvaluation
from .policies import Bernoulli, SchedulingPolicy, as_policy, schedule_period
from .progress import progress_bar
from .riccati import saddle_point
from .simulation_results import CONFIDENCE, SimulationResult, Trajectories, TrajectoryRecorder
from .validation import check_int, check_positive

__all__ = [
    "CONFIDENCE",
    "DEFAULT_BURN_IN_FRACTION",
    "MAX_STEPS",
    "MAX_TRAJECTORY_BYTES",
    "MIN_PATHS_ACROSS",
    "TIME_BATCHES",
    "SimulationResult",
    "Trajectories",
    "scheduling_steps",
    "simulate",
]

#: Largest memory, in bytes, that kept trajectories may take; beyond it ``simulate`` refuses.
MAX_TRAJECTORY_BYTES = 2 * 1024**3
#: From this many paths on the intervals are across paths; below it, by batch means over time.
MIN_PATHS_ACROSS = 10
#: Batches of the time after the burn-in for the batch means of a run with fewer than MIN_PATHS_ACROSS paths
#: (as many as the periods of the schedule measured, if fewer: each batch is a whole number of periods).
TIME_BATCHES = 20
#: Share of the horizon discarded as burn-in by default.
DEFAULT_BURN_IN_FRACTION = 0.1
#: Scheduling steps a run may be asked for at most (far past what any run can take: the refusal
#: of a horizon like 1e308 s is one line, not an overflow).
MAX_STEPS = 1e15
#: Updates of the progress bar over a run.
PROGRESS_UPDATES = 200


def scheduling_steps(horizon: float, h: float) -> int:
    """The scheduling steps of ``h`` in ``horizon`` seconds (at least 1).

    Parameters
    ----------
    horizon : float
        Seconds, positive.
    h : float
        The scheduling step, seconds.

    Returns
    -------
    int

    Raises
    ------
    OptionError
        More than :data:`MAX_STEPS` steps (a horizon no run could cover).
    """
    steps = horizon / h
    if not steps <= MAX_STEPS:
        raise OptionError(
            f"horizon {horizon:g} s is {steps:.3g} scheduling steps of h = {h:g}, more than the {MAX_STEPS:.0e} "
            "a run can take: give a shorter horizon"
        )
    return max(1, round(steps))


def _loop_matrices(game: Game, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``e^{𝒜dt}``, a square root of the step's noise covariance, and the running-cost weight."""
    s = saddle_point(game)
    n, nw = game.n, game.G.shape[1]
    Z = np.zeros
    A = np.block(
        [
            [game.A, -game.B1 @ s.K1, game.B2 @ s.K2],
            [Z((n, n)), s.A_tilde, Z((n, n))],
            [Z((n, n)), Z((n, n)), s.A_tilde],
        ]
    )
    Gz = np.vstack([game.G, Z((2 * n, nw))])
    N = 3 * n
    vl = sla.expm(np.block([[-A, Gz @ Gz.T], [Z((N, N)), A.T]]) * dt)
    Phi = vl[N:, N:].T
    Qd = Phi @ vl[:N, N:]
    w, V = np.linalg.eigh(0.5 * (Qd + Qd.T))
    root = V * np.sqrt(np.clip(w, 0.0, None))
    weight = sla.block_diag(game.Q, s.K1.T @ game.R1 @ s.K1, -s.K2.T @ game.R2 @ s.K2)
    return Phi, root, weight


def _block_propagators(Phi: np.ndarray, root: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Row-vector maps of ``m`` fine steps: ``[z_1 … z_m] = z_0 · powers + ξ · noise_map``.

    ``ξ`` holds ``m`` standard normal vectors side by side; the state after
    fine step ``j`` is ``z_0 Φ'^j + Σ_{i<j} ξ_i R' Φ'^{j−1−i}`` (``R`` the square
    root of the step's noise covariance).
    """
    N = Phi.shape[0]
    PT = [np.linalg.matrix_power(Phi.T, j) for j in range(m + 1)]
    powers = np.hstack(PT[1:])
    noise_map = np.zeros((m * N, m * N))
    for i in range(m):
        for j in range(i, m):
            noise_map[i * N : (i + 1) * N, j * N : (j + 1) * N] = root.T @ PT[j - i]
    return powers, noise_map


def _interval(samples: np.ndarray) -> tuple[float, float]:
    from scipy.stats import t as student_t  # slow to import: only a simulation pays for it

    k = len(samples)
    half = student_t.ppf(0.5 + CONFIDENCE / 2, k - 1) * samples.std(ddof=1) / math.sqrt(k)
    mean = float(samples.mean())
    return float(mean - half), float(mean + half)


@dataclass(frozen=True, eq=False)
class _Plan:
    """What the stepping needs: the validated request, the schedule, the grid of steps and the loop's matrices.

    ``keep`` holds each player's probability of not transmitting at the steps ``0 … L−1`` of the
    schedule's period (``L × 2``); ``drawn`` says which players draw their schedule at random.
    ``exact`` is the exact evaluation of a pair that is not Bernoulli–Bernoulli (``None`` for one that is).
    """

    game: Game
    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    L: int
    keep: np.ndarray
    drawn: np.ndarray
    exact: PolicyEvaluation | None
    paths: int
    substeps: int
    seed: int | None
    steps: int
    first: int
    dt: float
    powers: np.ndarray
    noise_map: np.ndarray
    weight: np.ndarray
    batches: int
    batch_of: np.ndarray
    record: TrajectoryRecorder


@dataclass(eq=False)
class _Sums:
    """What the stepping adds up after the burn-in, per path (and per batch of time when batched)."""

    running: np.ndarray
    count1: np.ndarray
    count2: np.ndarray
    zz: np.ndarray
    batch_running: np.ndarray
    batch_counts: np.ndarray


def simulate(
    game: Game,
    p: SchedulingPolicy | float,
    q: SchedulingPolicy | float,
    horizon: float = 100.0,
    paths: int = 100,
    substeps: int = 4,
    seed: int | None = 0,
    keep_trajectories: bool = False,
    thin: int = 1,
    burn_in: float | None = None,
    progress: bool | None = None,
    trajectory_paths: int | None = None,
) -> SimulationResult:
    """Simulate the closed loop under the scheduling policies ``p``, ``q`` and estimate both costs.

    Three steps: the set-up (validation, the exact costs of a pair that is not
    Bernoulli–Bernoulli, the loop's exact transition and noise maps), the
    stepping (every scheduling step of every path at once, the sums streamed)
    and the statistics (costs, intervals, covariance).

    Parameters
    ----------
    game : Game
    p, q : SchedulingPolicy or float
        Player 1's and player 2's scheduling policies (:mod:`model.policies`);
        a probability of not transmitting stands for its Bernoulli policy.  At
        scheduling step ``k`` (counted from the start of the simulation, burn-in
        included, so that a periodic policy's offset is its phase) a Bernoulli
        player transmits with probability ``1 − p``, a periodic one exactly when
        ``k mod period = offset``.  The pair must be admissible.
    horizon : float
        Simulated time per path, seconds.
    paths : int
        Independent paths, simulated together (vectorised).
    substeps : int
        Fine steps per scheduling step ``h``.
    seed : int, optional
        Seed of numpy's generator: the same seed gives the same numbers.
    keep_trajectories : bool
        Also return the paths (every ``thin``-th fine step).  Keeping them
        changes no statistic: the same seed gives the same numbers either way.
    thin : int
        Keep one fine step in ``thin``.
    burn_in : float, optional
        Discarded start of the horizon, seconds (default
        :data:`DEFAULT_BURN_IN_FRACTION` of it), lengthened by less than one
        period of the schedule so that the rest is a whole number of periods.
        Kept trajectories cover the whole horizon, burn-in included.
    progress : bool, optional
        Show a progress bar on stderr (default: when stderr is a terminal).
    trajectory_paths : int, optional
        With ``keep_trajectories``: keep the first ``trajectory_paths`` paths
        only (default all); the statistics still use every path.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ProbabilityError, PolicyError, InadmissibleError, OptionError
        Bad probabilities; a policy that depends on the estimation error (not
        simulated) or a pair whose exact costs are out of reach
        (:func:`model.periodic.check_schedule`); a pair outside the admissible
        set (the loop has no steady state there); bad sizes, a horizon shorter
        than two periods of the schedule after the burn-in, or trajectories
        that would not fit in :data:`MAX_TRAJECTORY_BYTES`.

    Examples
    --------
    >>> from model import load_game
    >>> from model.policies import Periodic
    >>> game = load_game("examples/scalar.toml")
    >>> r = simulate(game, 0.4, 0.5, horizon=10.0, paths=20)                  # doctest: +SKIP
    >>> r.J1_ci[0] <= r.J1 <= r.J1_ci[1]                                      # doctest: +SKIP
    >>> r = simulate(game, Periodic(3), Periodic(2, 1), horizon=10.0, paths=20)  # doctest: +SKIP
    >>> r.rate1 == 1 / 3                                                      # doctest: +SKIP
    """
    t0 = time.perf_counter()
    plan = _set_up(
        game, p, q, horizon, paths, substeps, seed, keep_trajectories, thin, burn_in, trajectory_paths
    )
    sums = _step(plan, progress)
    return _statistics(plan, sums, time.perf_counter() - t0)


def _policies(
    p: SchedulingPolicy | float, q: SchedulingPolicy | float
) -> tuple[SchedulingPolicy, SchedulingPolicy]:
    """Both players' policies, after refusing a closed-loop one."""
    pol1, pol2 = as_policy(p, "p"), as_policy(q, "q")
    for i, pol in ((1, pol1), (2, pol2)):
        if not pol.open_loop:
            raise PolicyError(
                f"player {i}'s policy {pol.label()} depends on the estimation error: the simulation does not "
                "yet take error-dependent schedules (only open-loop ones: bernoulli, periodic)"
            )
    return pol1, pol2


def _exact(game: Game, pol1: SchedulingPolicy, pol2: SchedulingPolicy) -> PolicyEvaluation | None:
    """The exact evaluation of a pair that is not Bernoulli–Bernoulli (``None`` for one that is), after refusing a
    pair outside the admissible set."""
    if isinstance(pol1, Bernoulli) and isinstance(pol2, Bernoulli):
        rho = spectral_radius(cost_model(game).error_model, pol1.p, pol2.p)
        if not rho < 1.0:
            raise InadmissibleError(
                f"(p, q) = ({pol1.p:g}, {pol2.p:g}) is outside the admissible set (rho = {rho:.6g} >= 1): the "
                "errors of the closed loop grow without bound there, so there is no steady-state cost to estimate"
            )
        return None
    exact = cost_model(game).evaluate_policies(pol1, pol2)
    if not exact.admissible:
        raise InadmissibleError(
            f"the pair {pol1.label()}, {pol2.label()} is outside the admissible set (rho of the period map = "
            f"{exact.rho:.6g} >= 1): the errors of the closed loop grow without bound there, so there is no "
            "steady-state cost to estimate"
        )
    return exact


def _set_up(
    game: Game,
    p: SchedulingPolicy | float,
    q: SchedulingPolicy | float,
    horizon: float,
    paths: int,
    substeps: int,
    seed: int | None,
    keep_trajectories: bool,
    thin: int,
    burn_in: float | None,
    trajectory_paths: int | None,
) -> _Plan:
    """Validate the request and build the loop's maps (the arguments are :func:`simulate`'s)."""
    pol1, pol2 = _policies(p, q)
    horizon = check_positive("horizon", horizon)
    paths, substeps, thin = (
        check_int("paths", paths),
        check_int("substeps", substeps),
        check_int("thin", thin),
    )
    if seed is not None:
        seed = check_int("seed", seed, 0)
    kept_paths = paths if trajectory_paths is None else check_int("trajectory_paths", trajectory_paths)
    if kept_paths > paths:
        raise OptionError(f"trajectory_paths must be at most paths = {paths}, got {kept_paths}")
    burn = DEFAULT_BURN_IN_FRACTION * horizon if burn_in is None else float(burn_in)
    if not (math.isfinite(burn) and 0.0 <= burn < horizon):
        raise OptionError(f"burn_in must be a number in [0, horizon = {horizon:g}), got {burn_in!r}")
    scheduling_steps(horizon, game.h)  # a horizon of more steps than any run takes: one line, before the work
    exact = _exact(game, pol1, pol2)  # the pair's exact costs also bound its period (check_schedule)
    L = schedule_period(pol1, pol2)
    h, n = game.h, game.n
    steps = scheduling_steps(horizon, h)
    # The measured span is a whole number of the schedule's periods: its time average is the period's.
    periods = (steps - round(burn / h)) // L
    first = steps - periods * L
    if periods < 2:
        unit = (
            f"scheduling steps h = {h:g}"
            if L == 1
            else f"periods of the schedule (L = {L} steps of h = {h:g})"
        )
        raise OptionError(
            f"horizon must cover at least 2 {unit} after the burn-in, got horizon {horizon:g} and burn-in {burn:g}"
        )
    kept = (steps * substeps) // thin + 1
    if keep_trajectories:
        need = kept * kept_paths * (3 * n + game.m1 + game.m2) * 8
        if need > MAX_TRAJECTORY_BYTES:
            raise OptionError(
                f"keeping the trajectories would take {need / 1024**3:.1f} GiB (limit "
                f"{MAX_TRAJECTORY_BYTES / 1024**3:.0f} GiB): use a larger thin, fewer paths or a "
                "shorter horizon"
            )
    dt = h / substeps
    Phi, root, weight = _loop_matrices(game, dt)
    powers, noise_map = _block_propagators(Phi, root, substeps)
    # Batches of whole periods (a batch's mean would otherwise depend on the phases it covers).
    batches = min(TIME_BATCHES, periods) if paths < MIN_PATHS_ACROSS else 1
    batch_of = ((np.arange(steps) - first) // L) * batches // periods
    record = TrajectoryRecorder(keep_trajectories, kept, kept_paths, n, steps, thin, saddle_point(game))
    return _Plan(
        game=game,
        policy1=pol1,
        policy2=pol2,
        L=L,
        keep=np.array([[pol1.keep(k), pol2.keep(k)] for k in range(L)]),
        drawn=np.array([[isinstance(pol, Bernoulli)] for pol in (pol1, pol2)]),
        exact=exact,
        paths=paths,
        substeps=substeps,
        seed=seed,
        steps=steps,
        first=first,
        dt=dt,
        powers=powers,
        noise_map=noise_map,
        weight=weight,
        batches=batches,
        batch_of=batch_of,
        record=record,
    )


def _step(plan: _Plan, progress: bool | None) -> _Sums:
    """Every scheduling step of every path: transmissions, resets, the fine steps, the running sums."""
    n, paths, substeps, steps, first = plan.game.n, plan.paths, plan.substeps, plan.steps, plan.first
    powers, noise_map, weight, batch_of, record = (
        plan.powers,
        plan.noise_map,
        plan.weight,
        plan.batch_of,
        plan.record,
    )
    rng = np.random.default_rng(plan.seed)
    z = np.zeros((paths, 3 * n))
    sums = _Sums(
        running=np.zeros(paths),
        count1=np.zeros(paths),
        count2=np.zeros(paths),
        zz=np.zeros((3 * n, 3 * n)),
        batch_running=np.zeros((plan.batches, paths)),
        batch_counts=np.zeros((plan.batches, 2, paths)),
    )
    record.fine(0, z)
    bar = progress_bar(steps, progress, "step", "simulating", mininterval=0.5, leave=False)
    what = f"a Monte Carlo run of {paths} path{'s' * (paths != 1)} x {steps} steps"
    pace = Pace(what, steps, "step", "fewer paths or a shorter horizon (--paths, --horizon)")
    chunk = max(1, steps // PROGRESS_UPDATES)
    L, keep_table, drawn = plan.L, plan.keep, plan.drawn
    batched = plan.batches > 1
    for k in range(steps):
        if k % chunk == 0:
            bar.update(min(chunk, steps - k))
            pace.tick(k)
        # Every player draws, so a Bernoulli player's coins do not depend on the other's policy.  A Bernoulli
        # player transmits when its draw exceeds p; any other when its draw is at least the step's
        # keep-probability, so that a step of keep-probability 0 (a periodic player's k ≡ offset) transmits
        # whatever the draw (draws lie in [0, 1)) and one of 1 never does.
        draw = rng.random((2, paths))
        keep = keep_table[k % L][:, None]
        tx = np.where(drawn, draw > keep, draw >= keep)
        tx1, tx2 = tx[0], tx[1]
        z[:, n : 2 * n] = np.where(tx1[:, None], z[:, :n], z[:, n : 2 * n])
        z[:, 2 * n :] = np.where(tx2[:, None], z[:, :n], z[:, 2 * n :])
        if record.on:
            record.schedule(k, tx1, tx2)
        on = k >= first
        if on:
            sums.count1 += tx1
            sums.count2 += tx2
            sums.zz += z.T @ z
            if batched:
                sums.batch_counts[batch_of[k], 0] += tx1
                sums.batch_counts[batch_of[k], 1] += tx2
        # All fine steps of this scheduling step at once: z_j = z_0 Φ'^j + Σ_{i<j} w_i Φ'^{j−1−i}.
        flat = z @ powers + rng.standard_normal((paths, substeps * 3 * n)) @ noise_map
        states = flat.reshape(paths, substeps, 3 * n)
        c0 = ((z @ weight) * z).sum(axis=1)
        cs = ((states @ weight) * states).sum(axis=2)
        if record.on:
            for j in range(substeps):
                record.fine(k * substeps + j + 1, states[:, j])
        z = states[:, -1].copy()
        if on:
            acc = plan.dt * (0.5 * c0 + cs[:, :-1].sum(axis=1) + 0.5 * cs[:, -1])
            sums.running += acc
            if batched:
                sums.batch_running[batch_of[k]] += acc
    bar.close()
    return sums


def _mean_keep(policy: SchedulingPolicy) -> float:
    """The probability of not transmitting averaged over the policy's period (a Bernoulli player's own ``p``)."""
    return sum(policy.keep(k) for k in range(policy.cycle)) / policy.cycle


def _statistics(plan: _Plan, sums: _Sums, wall_time_s: float) -> SimulationResult:
    """Costs per path, their intervals (across paths, or by batch means over time), the error covariance."""
    game, paths, first, batches = plan.game, plan.paths, plan.first, plan.batches
    pol1, pol2 = plan.policy1, plan.policy2
    p, q = _mean_keep(pol1), _mean_keep(pol2)
    h, n = game.h, game.n
    span = plan.steps - first
    c = game.cost_scale
    run_avg = sums.running / (span * h)
    rate1, rate2 = sums.count1 / span, sums.count2 / span
    J1_paths = run_avg + c * (game.lambda11 * rate1 + game.lambda12 * rate2)
    J2_paths = run_avg - c * (game.lambda21 * rate1 + game.lambda22 * rate2)
    if paths >= MIN_PATHS_ACROSS:
        J1_ci, J2_ci, method = _interval(J1_paths), _interval(J2_paths), "across paths"
    else:
        per_batch = np.bincount(plan.batch_of[first:], minlength=batches).astype(float)
        run_b = sums.batch_running.mean(axis=1) / (per_batch * h)
        counts = sums.batch_counts
        r1_b, r2_b = counts[:, 0].mean(axis=1) / per_batch, counts[:, 1].mean(axis=1) / per_batch
        J1_ci = _interval(run_b + c * (game.lambda11 * r1_b + game.lambda12 * r2_b))
        J2_ci = _interval(run_b - c * (game.lambda21 * r1_b + game.lambda22 * r2_b))
        whole = "" if plan.L == 1 else f" of whole schedule periods L = {plan.L}"
        method = f"batch means over time ({batches} batches{whole})"
    # The errors are linear in z: e = z D', so their covariance is D (Σ z'z) D'.
    D = np.block([[np.eye(n), -np.eye(n), np.zeros((n, n))], [np.eye(n), np.zeros((n, n)), -np.eye(n)]])
    ev = plan.exact if plan.exact is not None else cost_model(game).evaluate(p, q)
    # A Bernoulli player's rate is the mean of its paths'; any other's is its pooled count over the span (a
    # periodic player's count is span/period in every path, so this is exactly 1/period).
    rates = [
        float(r.mean()) if drawn else float(count.sum()) / (span * paths)
        for r, count, drawn in (
            (rate1, sums.count1, plan.drawn[0, 0]),
            (rate2, sums.count2, plan.drawn[1, 0]),
        )
    ]
    return SimulationResult(
        policy1=pol1,
        policy2=pol2,
        p=p,
        q=q,
        L=plan.L,
        J1=ev.J1,
        J2=ev.J2,
        J1_mc=float(J1_paths.mean()),
        J2_mc=float(J2_paths.mean()),
        J1_ci=J1_ci,
        J2_ci=J2_ci,
        rate1=rates[0],
        rate2=rates[1],
        Sigma_mc=D @ sums.zz @ D.T / (span * paths),
        Sigma=ev.Sigma,
        horizon=plan.steps * h,
        burn_in=first * h,
        h=h,
        substeps=plan.substeps,
        paths=paths,
        seed=plan.seed,
        wall_time_s=wall_time_s,
        ci_method=method,
        trajectories=plan.record.result(h, plan.dt),
    )
