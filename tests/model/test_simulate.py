"""The Monte Carlo closed loop against the analytic model: costs inside their intervals, rates,
the error covariance against the reference's Kronecker solve, and the loop's own mechanics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from model import InadmissibleError, OptionError, ProbabilityError, saddle_point, simulate
from tests.reference import reference, reference_equilibrium

#: A short seeded run: 100 paths over 40 s (h = 0.01, 4 substeps) take about a second.
SHORT = {"horizon": 40.0, "paths": 100, "substeps": 4, "seed": 3}
#: The empirical error covariance of SHORT runs, against Σ∞: relative to its largest entry.
SIGMA_RTOL = 0.03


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
    ],
)
def test_bad_input_is_one_specific_error(scalar_game, kwargs, error, match):
    args = {"p": 0.4, "q": 0.5, **kwargs}
    with pytest.raises(error, match=match):
        simulate(scalar_game, args.pop("p"), args.pop("q"), **args)
