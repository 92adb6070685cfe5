"""The Monte Carlo closed loop against the analytic model: costs inside their intervals, rates,
the error covariance against the reference's Kronecker solve, and the loop's own mechanics; under
periodic schedules, against the reference's covariance recursion iterated to its periodic steady state."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest
import scipy.linalg as sla

from model import Game, InadmissibleError, OptionError, PolicyError, ProbabilityError, saddle_point, simulate
from model.policies import Bernoulli, Periodic, SchedulingPolicy, policy_from_dict
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference, reference_equilibrium

#: A short seeded run: 100 paths over 40 s (h = 0.01, 4 substeps) take about a second.
SHORT = {"horizon": 40.0, "paths": 100, "substeps": 4, "seed": 3}
#: The empirical error covariance of SHORT runs, against Σ∞: relative to its largest entry.
SIGMA_RTOL = 0.03
#: The package's exact costs against the reference's (quadrature and full-matrix recursion).
MODEL_RTOL = 1e-10
#: The reference's recursion is iterated until a period changes nothing at this level.
RECURSION_RTOL = 1e-13
#: The empirical covariance against the exact one, in standard errors across paths (entrywise).
SIGMA_STANDARD_ERRORS = 5.0
#: A Bernoulli player's simulated rate against 1 − p, in binomial standard deviations.
RATE_STANDARD_ERRORS = 5.0


@dataclass(frozen=True)
class ErrorTriggered(SchedulingPolicy):
    """A toy closed-loop policy: the simulation must refuse it (its schedule would depend on the error)."""

    delta: float = 1.0
    kind: ClassVar[str] = "toy-threshold"
    open_loop: ClassVar[bool] = False

    def keep(self, k: int) -> float:
        raise AssertionError("a closed-loop schedule has no keep-probability to read")

    @property
    def rate(self) -> float:
        raise AssertionError("a closed-loop schedule has no rate known in advance")

    @property
    def cycle(self) -> int:
        return 1

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "delta": self.delta}

    def label(self) -> str:
        return f"threshold(delta={self.delta:g})"


def exact_costs(game, policy1, policy2) -> tuple[float, float, np.ndarray]:
    """``(J1, J2, mean Σ_k)`` from the reference: the post-reset covariances of the periodic steady state by the
    recursion on full matrices (k counted from 0, as the simulation counts its steps), the period's mean
    running cost plus the transmissions, each player's rate counted from its schedule over the period."""
    ref = reference(game)
    L = math.lcm(policy1.cycle, policy2.cycle)
    sigmas = ref.periodic_covariances(policy1, policy2, L, RECURSION_RTOL)
    E = ref.J_tilde_star + np.mean([np.sum(ref.Lambda_tilde * S) for S in sigmas])
    r1, r2 = (1.0 - np.mean([pol.keep(k) for k in range(L)]) for pol in (policy1, policy2))
    J1 = E + ref.c * (game.lambda11 * r1 + game.lambda12 * r2)
    J2 = E - ref.c * (game.lambda21 * r1 + game.lambda22 * r2)
    return float(J1), float(J2), np.mean(sigmas, axis=0)


#: Policy pairs simulated against their exact costs: both periodic at a relative offset, periodic against
#: Bernoulli (either way round); on the scalar example, pursuit-evasion and a random two-state game.
PERIODIC_PAIRS = [
    ("scalar", Periodic(3), Periodic(3, 1), {"horizon": 40.0, "paths": 100}),
    ("scalar", Periodic(2, 1), Bernoulli(0.5), {"horizon": 40.0, "paths": 100}),
    ("pe", Periodic(4, 1), Periodic(6, 3), {"horizon": 10.0, "paths": 50}),
    ("pe", Bernoulli(0.8), Periodic(5, 2), {"horizon": 10.0, "paths": 50}),
    ("random n=2", Periodic(3), Periodic(2, 1), {"horizon": 20.0, "paths": 50}),
]


@pytest.fixture(scope="module")
def policy_games(games):
    return {"scalar": games["scalar"], "pe": games["pe"], "random n=2": random_game(5, n=2)}


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_analytic_costs_lie_in_the_simulated_intervals(games, which):
    game = games[which]
    p, q = reference_equilibrium(game)
    r = simulate(game, p, q, **SHORT)
    J1, J2 = reference(game).costs(p, q)
    assert r.J1_ci[0] <= J1 <= r.J1_ci[1] and r.J2_ci[0] <= J2 <= r.J2_ci[1], r.format()
    np.testing.assert_allclose([r.J1, r.J2], [J1, J2], rtol=1e-10)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_transmission_rates_and_error_covariance_match_the_model(games, which):
    game = games[which]
    p, q = reference_equilibrium(game)
    r = simulate(game, p, q, **SHORT)
    trials = SHORT["paths"] * round((r.horizon - r.burn_in) / game.h)
    for rate, keep in ((r.rate1, p), (r.rate2, q)):
        assert abs(rate - (1 - keep)) <= 5 * math.sqrt(keep * (1 - keep) / trials)
    S = reference(game).Sigma(p, q)
    assert np.max(np.abs(r.Sigma_mc - S)) <= SIGMA_RTOL * np.max(np.abs(S))


def test_estimates_reset_at_transmissions_and_follow_A_tilde_between(scalar_game):
    r = simulate(scalar_game, 0.5, 0.5, horizon=1.0, paths=4, substeps=2, seed=1, keep_trajectories=True)
    tr = r.trajectories
    step = sla.expm(saddle_point(scalar_game).A_tilde * (scalar_game.h / 2))
    checked = 0
    for k in range(len(tr.t_sched) - 1):
        i = 2 * k  # fine index of the scheduling instant (state before the reset)
        for xhat, sent in ((tr.xhat1, tr.transmit1), (tr.xhat2, tr.transmit2)):
            start = np.where(sent[:, k, None], tr.x[:, i], xhat[:, i])
            np.testing.assert_allclose(xhat[:, i + 1], start @ step.T, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(xhat[:, i + 2], start @ (step @ step).T, rtol=1e-12, atol=1e-12)
            checked += 1
    assert checked > 100 and tr.transmit1.any() and (~tr.transmit1).any()
    np.testing.assert_allclose(tr.u1, -tr.xhat1 @ saddle_point(scalar_game).K1.T)


def test_same_seed_same_numbers_and_few_paths_use_batch_means(scalar_game):
    a = simulate(scalar_game, 0.4, 0.5, horizon=20.0, paths=3, seed=7)
    b = simulate(scalar_game, 0.4, 0.5, horizon=20.0, paths=3, seed=7)
    assert a.J1_mc == b.J1_mc and np.array_equal(a.Sigma_mc, b.Sigma_mc)
    assert "batch means" in a.ci_method and a.J1_ci[0] < a.J1_mc < a.J1_ci[1]


def test_keeping_trajectories_changes_no_statistic_and_keeps_the_first_paths(scalar_game):
    """The same seed gives the same numbers bit for bit with or without kept paths, thinned or not, all or some."""
    args = {"horizon": 3.0, "paths": 5, "seed": 9, "progress": False}
    plain = simulate(scalar_game, 0.4, 0.5, **args)
    every = simulate(scalar_game, 0.4, 0.5, keep_trajectories=True, **args)
    first = simulate(scalar_game, 0.4, 0.5, keep_trajectories=True, thin=3, trajectory_paths=2, **args)
    for r in (every, first):
        a, b = plain.to_dict(), r.to_dict()
        a.pop("wall_time_s")
        b.pop("wall_time_s")
        assert a == b
    assert (
        plain.trajectories is None
        and every.trajectories.x.shape[0] == 5
        and first.trajectories.x.shape[0] == 2
    )
    np.testing.assert_array_equal(first.trajectories.x, every.trajectories.x[:2, ::3])
    np.testing.assert_allclose(first.trajectories.t, every.trajectories.t[::3], rtol=1e-12)
    np.testing.assert_array_equal(first.trajectories.transmit2, every.trajectories.transmit2[:2])


def test_trajectories_convert_to_a_time_response(pe_game):
    r = simulate(pe_game, 0.8, 0.85, horizon=0.5, paths=2, seed=0, keep_trajectories=True, thin=5)
    resp = r.trajectories.to_time_response(1)
    assert resp.states.shape == (6, len(r.trajectories.t))
    assert resp.state_labels[:2] == ["x[0]", "x[1]"] and resp.input_labels == [
        "u1[0]",
        "u1[1]",
        "u2[0]",
        "u2[1]",
    ]


def test_result_dict_has_the_documented_keys(scalar_game):
    d = simulate(scalar_game, 0.4, 0.5, horizon=2.0, paths=10).to_dict()
    assert {"J1", "J2", "J1_mc", "J2_mc", "J1_ci", "J2_ci", "rate1", "rate2", "Sigma_mc", "Sigma"} <= set(d)
    assert len(d["J1_ci"]) == 2 and isinstance(d["J1_ci"][0], float)


@pytest.mark.parametrize("which, policy1, policy2, run", PERIODIC_PAIRS)
def test_exact_costs_of_a_policy_pair_lie_in_the_simulated_intervals(
    policy_games, which, policy1, policy2, run
):
    game = policy_games[which]
    r = simulate(game, policy1, policy2, substeps=4, seed=3, progress=False, **run)
    J1, J2, _ = exact_costs(game, policy1, policy2)
    np.testing.assert_allclose([r.J1, r.J2], [J1, J2], rtol=MODEL_RTOL)
    assert r.J1_ci[0] <= J1 <= r.J1_ci[1] and r.J2_ci[0] <= J2 <= r.J2_ci[1], r.format()
    trials = r.paths * round((r.horizon - r.burn_in) / game.h)
    for pol, rate in ((policy1, r.rate1), (policy2, r.rate2)):
        if isinstance(pol, Periodic):
            assert rate == 1 / pol.period  # a count: span / period transmissions in every path
        else:
            assert abs(rate - (1 - pol.p)) <= RATE_STANDARD_ERRORS * math.sqrt(pol.p * (1 - pol.p) / trials)


@pytest.mark.parametrize("which, policy1, policy2, run", [PERIODIC_PAIRS[0], PERIODIC_PAIRS[3]])
def test_the_simulated_covariance_is_the_mean_post_reset_covariance_of_the_period(
    policy_games, which, policy1, policy2, run
):
    """Sigma_mc is the mean of the post-reset error outer products over the measured instants, recomputed here
    path by path from the kept trajectories; it lies within a few standard errors across paths of the exact
    mean over the period."""
    game = policy_games[which]
    r = simulate(game, policy1, policy2, substeps=1, seed=4, keep_trajectories=True, progress=False, **run)
    tr = r.trajectories
    first = round(r.burn_in / game.h)
    sched = np.arange(first, len(tr.t_sched))  # fine index = scheduling index with one substep
    errors = []
    for xhat, sent in ((tr.xhat1, tr.transmit1), (tr.xhat2, tr.transmit2)):
        e = tr.x[:, sched] - xhat[:, sched]
        errors.append(np.where(sent[:, sched, None], 0.0, e))
    e = np.concatenate(errors, axis=2)  # paths × instants × 2n, just after the resets
    per_path = np.einsum("pki,pkj->pij", e, e) / len(sched)
    np.testing.assert_allclose(r.Sigma_mc, per_path.mean(axis=0), rtol=1e-9, atol=1e-12)
    _, _, Sigma = exact_costs(game, policy1, policy2)
    np.testing.assert_allclose(r.Sigma, Sigma, rtol=MODEL_RTOL, atol=1e-14)
    se = per_path.std(axis=0, ddof=1) / math.sqrt(r.paths)
    assert np.all(np.abs(r.Sigma_mc - Sigma) <= SIGMA_STANDARD_ERRORS * se), (r.Sigma_mc - Sigma) / se


def test_a_periodic_player_transmits_exactly_at_its_offset_counted_from_the_start(scalar_game):
    """Burn-in included, so the offset is the phase; the Bernoulli player's coins are those it draws against any
    opponent; the burn-in is lengthened to leave a whole number of the pair's periods."""
    args = {"horizon": 1.37, "paths": 3, "seed": 2, "keep_trajectories": True, "progress": False}
    r = simulate(scalar_game, Periodic(4, 3), Periodic(3, 1), **args)
    k = np.arange(len(r.trajectories.t_sched))
    assert len(k) == 137
    np.testing.assert_array_equal(r.trajectories.transmit1, np.broadcast_to(k % 4 == 3, (3, len(k))))
    np.testing.assert_array_equal(r.trajectories.transmit2, np.broadcast_to(k % 3 == 1, (3, len(k))))
    measured = round((r.horizon - r.burn_in) / scalar_game.h)
    assert r.L == 12 and measured % 12 == 0 and 0 <= r.burn_in - 0.137 < 12 * scalar_game.h - 1e-12
    mixed = simulate(scalar_game, Periodic(4, 3), 0.5, **args)
    coins = simulate(scalar_game, 0.4, 0.5, **args)
    np.testing.assert_array_equal(mixed.trajectories.transmit1, r.trajectories.transmit1)
    np.testing.assert_array_equal(mixed.trajectories.transmit2, coins.trajectories.transmit2)


@pytest.mark.parametrize("paths", [12, 3])
def test_a_bernoulli_pair_given_as_policies_gives_the_numbers_of_the_same_pair_as_probabilities(
    scalar_game, paths
):
    args = {"horizon": 3.0, "paths": paths, "seed": 8, "keep_trajectories": True, "progress": False}
    numbers = simulate(scalar_game, 0.4, 0.5, **args)
    for p, q in ((Bernoulli(0.4), Bernoulli(0.5)), (0.4, Bernoulli(0.5))):
        policies = simulate(scalar_game, p, q, **args)
        a, b = numbers.to_dict(), policies.to_dict()
        a.pop("wall_time_s")
        b.pop("wall_time_s")
        assert a == b
        for name in ("x", "xhat1", "xhat2", "transmit1", "transmit2"):
            np.testing.assert_array_equal(
                getattr(policies.trajectories, name), getattr(numbers.trajectories, name)
            )
    assert numbers.policy1 == Bernoulli(0.4) and numbers.L == 1


def test_batch_means_over_time_use_whole_periods_of_the_schedule():
    """No noise (G = 0): the state stays at 0 and only the transmissions cost, so a batch's mean depends only on
    the phases it covers.  47 periods of L = 6 steps in 20 batches: batches of 14 or 15 steps would transmit 4
    or 5 times for player 1; batches of whole periods all cost the same, and the interval closes on the exact
    cost c (λ11/3 + λ12/2)."""
    game = Game(**scalar_kwargs(G=0.0))
    r = simulate(
        game, Periodic(3), Periodic(2, 1), horizon=2.82, burn_in=0.0, paths=2, seed=0, progress=False
    )
    assert r.burn_in == 0.0 and "batch means" in r.ci_method and "20 batches" in r.ci_method
    J1 = game.cost_scale * (game.lambda11 / 3 + game.lambda12 / 2)
    J2 = -game.cost_scale * (game.lambda21 / 3 + game.lambda22 / 2)
    np.testing.assert_allclose([r.J1, r.J1_mc, *r.J1_ci], J1, rtol=1e-12)
    np.testing.assert_allclose([r.J2, r.J2_mc, *r.J2_ci], J2, rtol=1e-12)


def test_few_paths_over_fewer_than_twenty_periods_take_one_batch_per_period(scalar_game):
    r = simulate(scalar_game, Periodic(5), 0.5, horizon=0.6, burn_in=0.0, paths=2, seed=0, progress=False)
    assert "12 batches of whole schedule periods L = 5" in r.ci_method
    assert all(math.isfinite(v) for v in (*r.J1_ci, *r.J2_ci)) and r.J1_ci[0] < r.J1_mc < r.J1_ci[1]


def test_a_policy_pair_result_names_its_policies(pe_game):
    r = simulate(pe_game, Periodic(4, 1), Bernoulli(0.8), horizon=0.5, paths=10, seed=0, progress=False)
    d = r.to_dict()
    assert policy_from_dict(d["policy1"]) == Periodic(4, 1) and policy_from_dict(d["policy2"]) == Bernoulli(
        0.8
    )
    assert (
        d["L"] == 4 and d["expected_rate1"] == 0.25 and d["expected_rate2"] == pytest.approx(0.2, abs=1e-15)
    )
    # p is the keep-probability averaged over the period: 1 - rate.
    assert d["p"] == pytest.approx(0.75, abs=1e-15) and d["q"] == 0.8
    text = r.format()
    assert "periodic(4, offset 1)" in text and "Bernoulli(p=0.8)" in text and "L = 4" in text


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"p": 1.5}, ProbabilityError, r"p must be a number in \[0, 1\]"),
        ({"p": 0.99, "q": 0.5}, InadmissibleError, "outside the admissible set"),
        ({"horizon": 0.0}, OptionError, "horizon must be a positive number"),
        ({"paths": 0}, OptionError, "paths must be an integer >= 1"),
        ({"substeps": 0}, OptionError, "substeps must be an integer >= 1"),
        ({"burn_in": 5.0, "horizon": 2.0}, OptionError, "burn_in must be a number in"),
        ({"horizon": 0.005}, OptionError, "at least 2 scheduling steps"),
        ({"keep_trajectories": True, "horizon": 1e5, "paths": 100}, OptionError, "GiB"),
        (
            {"keep_trajectories": True, "horizon": 1.0, "paths": 2, "trajectory_paths": 3},
            OptionError,
            "trajectory_paths must be at most paths = 2",
        ),
        ({"q": ErrorTriggered()}, PolicyError, "the simulation does not yet take error-dependent schedules"),
        ({"p": ErrorTriggered(), "q": Periodic(2)}, PolicyError, "player 1's policy threshold"),
        ({"p": "often"}, PolicyError, "p must be a scheduling policy or a probability"),
        ({"p": 0.99, "q": Periodic(2)}, InadmissibleError, r"Bernoulli\(p=0.99\), periodic\(2\) is outside"),
        (
            {"p": Periodic(30), "q": Periodic(20), "horizon": 0.5},
            OptionError,
            r"at least 2 periods of the schedule \(L = 60 steps",
        ),
    ],
)
def test_bad_input_is_one_specific_error(scalar_game, kwargs, error, match):
    args = {"p": 0.4, "q": 0.5, **kwargs}
    with pytest.raises(error, match=match) as excinfo:
        simulate(scalar_game, args.pop("p"), args.pop("q"), **args)
    assert "\n" not in str(excinfo.value)


def test_an_analytic_cost_outside_its_interval_prints_what_tells_bias_from_chance(scalar_game):
    import dataclasses

    r = simulate(scalar_game, 0.4, 0.5, horizon=5.0, paths=20, seed=0)
    hint = "a larger --substeps than 4 (or more paths) tells bias from chance"
    assert (hint in r.format()) == (
        not (r.J1_ci[0] <= r.J1 <= r.J1_ci[1] and r.J2_ci[0] <= r.J2 <= r.J2_ci[1])
    )
    outside = dataclasses.replace(r, J1_ci=(r.J1 + 1.0, r.J1 + 2.0))
    assert "(OUTSIDE)" in outside.format() and hint in outside.format()
    inside = dataclasses.replace(r, J1_ci=(r.J1 - 1.0, r.J1 + 1.0), J2_ci=(r.J2 - 1.0, r.J2 + 1.0))
    assert hint not in inside.format()
