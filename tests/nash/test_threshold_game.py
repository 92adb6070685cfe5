"""The threshold game: best responses against a brute-force CRN grid and the exact Fredholm route, an
equilibrium's gains against deviations simulated here on fresh numbers, the JSON keys, the CLI's refusals,
and the class-pair table's bills and dominance against rules written in the test."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import t as student_t

from model import cost_model
from model.errors import PolicyError
from model.policies import Bernoulli, Periodic, Threshold
from nash.analysis import compare_policies, frontier_gap, versus_bernoulli
from nash.analysis.grid import CostGrid
from nash.schedules.threshold import best_response_search, solve_thresholds
from tests.helpers import SCALAR, one_error_line, run_cli

# Small Monte Carlo sizes: the tests check the logic, not the paper's precision.
PATHS, STEPS = 40, 400


def ci99(samples: np.ndarray) -> tuple[float, float]:
    """99 % Student-t interval of the mean of ``samples``, written here (not the package's)."""
    k = samples.size
    half = student_t.ppf(0.995, k - 1) * samples.std(ddof=1) / math.sqrt(k)
    return float(samples.mean() - half), float(samples.mean() + half)


def test_the_best_response_is_the_best_of_a_brute_force_crn_grid(scalar_game):
    cm = cost_model(scalar_game)
    opponent = Bernoulli(0.5)
    br = best_response_search(
        scalar_game, 1, "threshold", opponent, paths=PATHS, steps=STEPS, seed=4, scale=0.3, progress=False
    )
    # A dense grid over the same range, one batch, on the same seed: the pairs' numbers are the search's.
    dense = np.linspace(0.0, br.grid[-1], 181)
    batch = cm.estimate_batch(
        [(Threshold(float(d)), opponent) for d in dense] + [(br.policy, opponent)],
        paths=PATHS,
        steps=STEPS,
        seed=4,
        progress=False,
    )
    J = batch.J1_samples.mean(axis=1)
    np.testing.assert_allclose(J[-1], br.value, rtol=1e-12)
    k = int(np.argmin(J[:-1]))
    # The brute-force optimum beats the search by no more than the CRN interval of their difference.
    lo, hi = ci99(batch.J1_samples[-1] - batch.J1_samples[k])
    assert J[-1] - J[k] <= hi - lo
    assert abs(dense[k] - br.policy.delta) <= 3 * (br.grid[1] - br.grid[0])


def test_the_threshold_best_response_agrees_with_the_exact_fredholm_route(scalar_game):
    cm = cost_model(scalar_game)
    every_step = Bernoulli(0.0)
    deltas = np.linspace(0.3, 0.9, 121)
    exact = np.array(
        [cm.estimate_policies(Threshold(float(d)), every_step, method="exact").J1 for d in deltas]
    )
    best = float(deltas[np.argmin(exact)])
    br = best_response_search(
        scalar_game, 1, "threshold", every_step, paths=100, steps=1000, seed=0, scale=0.25, progress=False
    )
    J_at_br = cm.estimate_policies(br.policy, every_step, method="exact").J1
    # The simulated argmin costs at most 1e-3 relative more than the exact one (the game's epsilon) ...
    assert J_at_br - exact.min() <= 1e-3 * abs(exact.min())
    # ... and lies within a few fine spacings of it (the cost is flat near its minimum).
    assert abs(br.policy.delta - best) <= 4 * br.resolution + (deltas[1] - deltas[0])


def test_a_bernoulli_best_response_to_a_threshold_player_is_the_best_of_its_grid(scalar_game):
    cm = cost_model(scalar_game)
    opponent = Threshold(0.6)
    br = best_response_search(
        scalar_game, 2, "bernoulli", opponent, paths=PATHS, steps=STEPS, seed=2, progress=False
    )
    xs = np.concatenate([br.grid, br.fine])
    batch = cm.estimate_batch(
        [(opponent, Bernoulli(float(x))) for x in xs], paths=PATHS, steps=STEPS, seed=2, progress=False
    )
    J2 = batch.J2_samples.mean(axis=1)
    # Player 2 maximises J2: the search's value is the largest of both of its batches.
    np.testing.assert_allclose(br.value, J2.max(), rtol=1e-12)


def test_an_equilibrium_s_gains_lie_within_epsilon_on_fresh_numbers(scalar_game):
    res = solve_thresholds(scalar_game, paths=PATHS, steps=STEPS, seed=0, progress=False)
    e = res.equilibria[0]
    assert res.converged and e.certified == (
        e.gains_ci[0][1] < e.epsilon[0] and e.gains_ci[1][1] < e.epsilon[1]
    )
    assert e.policy1.kind == e.policy2.kind == "threshold"
    assert e.epsilon[0] == pytest.approx(1e-3 * abs(e.J1))
    # Deviations simulated here on numbers neither the search nor the evidence used (seed 11): no deviation
    # on a grid of the player's gains significantly more than epsilon.
    cm = cost_model(scalar_game)
    for player in (1, 2):
        own = e.policy1 if player == 1 else e.policy2
        devs = [Threshold(float(d)) for d in np.linspace(0.0, 3.0 * max(own.delta, 0.1), 31)]
        pairs = [(e.policy1, e.policy2)] + [(d, e.policy2) if player == 1 else (e.policy1, d) for d in devs]
        b = cm.estimate_batch(pairs, paths=PATHS, steps=STEPS, seed=11, progress=False)
        s = b.J1_samples if player == 1 else -b.J2_samples
        lowest = min(ci99(s[0] - s[k])[0] for k in range(1, len(pairs)))
        assert lowest < e.epsilon[player - 1]


def test_the_equilibrium_s_json_keys(scalar_game):
    res = solve_thresholds(scalar_game, ("threshold", "periodic"), paths=PATHS, steps=STEPS, progress=False)
    d = json.loads(json.dumps(res.to_dict()))
    e = d["equilibria"][0]
    for key in ("policy1", "policy2", "J1", "J2", "J1_ci", "J2_ci", "rate1", "rate2", "epsilon", "gains"):
        assert key in e
    assert {"gains_ci", "certified", "paths", "steps", "seed"} <= set(e)
    assert e["policy1"]["kind"] == "threshold" and "delta" in e["policy1"]
    assert e["policy2"]["kind"] == "periodic" and e["exact"] is False
    assert len(e["gains_ci"]) == 2 and all(len(c) == 2 for c in e["gains_ci"])
    assert d["bernoulli"] and {"p", "q", "J1", "J2"} <= set(d["bernoulli"][0])
    assert (e["paths"], e["steps"], e["seed"]) == (PATHS, STEPS, 0)


def test_a_game_without_a_threshold_player_is_refused(scalar_game):
    with pytest.raises(PolicyError, match="with a threshold player"):
        solve_thresholds(scalar_game, ("bernoulli", "periodic"))
    with pytest.raises(PolicyError, match="must be 'threshold'"):
        solve_thresholds(scalar_game, ("threshold", "random"))


def test_a_weight_scales_the_equilibrium_threshold_by_its_square_root(scalar_game):
    """``e' S e >= δ²`` with ``S = 4`` is ``e² >= (δ/2)²``: the same decisions, so with the search's
    grid scaled by ``sqrt(tr S Σ)`` the same paths give the same costs and twice the threshold (every
    scaling here is by a power of two, exact in floating point)."""
    plain = solve_thresholds(scalar_game, paths=PATHS, steps=STEPS, seed=1, progress=False)
    weighted = solve_thresholds(
        scalar_game, paths=PATHS, steps=STEPS, seed=1, progress=False, weights=([[4.0]], None)
    )
    a, b = plain.equilibria[0], weighted.equilibria[0]
    assert b.policy1.delta == 2.0 * a.policy1.delta and b.policy2.delta == a.policy2.delta
    assert (b.J1, b.J2) == (a.J1, a.J2)
    assert np.array_equal(b.policy1.weight_matrix(1), [[4.0]])


def test_weights_are_checked_against_the_classes_and_the_game(scalar_game):
    with pytest.raises(
        PolicyError, match=r"weights\[1\] applies to a threshold player; player 2 is bernoulli"
    ):
        solve_thresholds(scalar_game, ("threshold", "bernoulli"), weights=(None, [[1.0]]))
    with pytest.raises(PolicyError, match=r"weights\[0\]"):
        solve_thresholds(scalar_game, weights=(np.eye(2), None))
    with pytest.raises(PolicyError):
        solve_thresholds(scalar_game, weights=([[-1.0]], None))


def test_the_cli_solve_with_a_threshold_player(capsys):
    argv = ["solve", SCALAR, "--policy1", "threshold", "--policy2", "bernoulli"]
    code, out, _ = run_cli(
        capsys, *argv, "--paths", str(PATHS), "--steps", str(STEPS), "--seed", "3", "--json"
    )
    d = json.loads(out)
    assert code == (0 if d["success"] else 1) and d["seed"] == 3
    assert d["equilibria"][0]["policy2"]["kind"] == "bernoulli"


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--policy", "threshold", "--paths", "0"], "--paths must be an integer >= 1"),
        (["--policy", "threshold", "--method", "iterative"], "--method applies to the Bernoulli game"),
        (["--policy1", "threshold", "--policy2", "bernoulli", "--max-period", "3"], "--max-period applies"),
        (["--policy", "bernoulli", "--steps", "10"], "--paths, --steps and --weight1/--weight2 apply"),
        (["--policy", "bernoulli", "--weight1", "2"], "--paths, --steps and --weight1/--weight2 apply"),
        (["--policy", "threshold", "--weight1", "1,0;0,1"], "--weight1"),
        (["--policy1", "threshold", "--policy2", "bernoulli", "--weight2", "1"], "--weight2 applies"),
        (["--policy", "threshold", "--weight2", "-1"], "--weight2"),
        (["--policy", "thresh"], "--policy must be one of"),
    ],
)
def test_the_cli_refuses_bad_threshold_input_in_one_line(capsys, extra, match):
    code, out, err = run_cli(capsys, "solve", SCALAR, *extra)
    assert code == 2 and out == "" and match in one_error_line(err)


@pytest.mark.parametrize(
    ("J", "ci", "expected"),
    [
        ((120.0, 100.0), None, "dominates"),
        ((141.0, 100.0), None, "dominates"),  # equal J1, strictly better J2
        ((141.0, 95.0), None, "neither"),  # the Bernoulli point itself
        ((150.0, 90.0), None, "dominated"),
        ((120.0, 90.0), None, "neither"),
        ((140.0, 96.0), ((139.0, 141.5), (95.5, 96.5)), "neither"),  # better, but not beyond J1's interval
        ((140.0, 96.0), ((139.5, 140.5), (95.5, 96.5)), "dominates"),
        ((142.0, 94.0), ((141.5, 142.5), (93.5, 95.5)), "neither"),
    ],
)
def test_versus_bernoulli_on_constructed_cases(J, ci, expected):
    J1_ci, J2_ci = ci if ci is not None else (None, None)
    assert versus_bernoulli(J[0], J[1], 141.0, 95.0, J1_ci, J2_ci) == expected


def test_frontier_gap_is_the_largest_common_gain_of_the_grid():
    J1 = np.array([[10.0, 12.0], [9.0, np.nan]])
    J2 = np.array([[5.0, 9.0], [4.0, np.nan]])
    inside = np.array([[True, True], [True, False]])
    g = CostGrid(np.array([0.0, 0.5]), np.array([0.0, 1.0]), J1, J2, np.zeros((2, 2)), inside)
    # min(13 - J1, J2 - 6) over the admissible points: (-1), (1), (-2) -> 1
    assert frontier_gap(13.0, 6.0, [g]) == pytest.approx(1.0)
    assert frontier_gap(8.0, 10.0, [g]) < 0


def test_the_policy_table_rows_bill_and_dominance(scalar_game):
    res = compare_policies(
        scalar_game, paths=PATHS, steps=STEPS, pairs=[("periodic", "bernoulli"), ("threshold", "bernoulli")]
    )
    rows = {r.classes: r for r in res.rows}
    assert set(rows) == {("bernoulli", "bernoulli"), ("periodic", "bernoulli"), ("threshold", "bernoulli")}
    g = scalar_game
    B = res.bernoulli
    for r in res.rows:
        bill1 = g.lambda11 * r.rate1 + g.lambda12 * r.rate2  # c = 1: costs per step
        bill2 = g.lambda21 * r.rate1 + g.lambda22 * r.rate2
        np.testing.assert_allclose(r.bill, (bill1, bill2), rtol=1e-12)
        # J1 - J2 is the communication bill alone (the estimation part cancels), simulated or not.
        np.testing.assert_allclose(r.J1 - r.J2, bill1 + bill2, rtol=1e-9)
        beyond1 = (
            r.J1_ci[1] <= B["J1"] and r.J2_ci[0] >= B["J2"] and (r.J1_ci[1] < B["J1"] or r.J2_ci[0] > B["J2"])
        )
        assert (r.vs_bernoulli == "dominates") == beyond1
    assert rows[("bernoulli", "bernoulli")].vs_bernoulli == "neither"
    assert (
        rows[("periodic", "bernoulli")].exact
        and rows[("periodic", "bernoulli")].policy1 == Periodic(2).to_dict()
    )
    t = rows[("threshold", "bernoulli")]
    assert not t.exact and t.solution == "simulated" and t.policy1["kind"] == "threshold"
    d = json.loads(json.dumps(res.to_dict()))
    for row in d["rows"]:
        assert {"policy1", "policy2", "J1", "J2", "rate1", "rate2", "bill", "vs_bernoulli", "exact"} <= set(
            row
        )
        assert row["vs_bernoulli"] in ("dominates", "dominated", "neither")
    np.testing.assert_allclose(
        rows[("bernoulli", "bernoulli")].overpayment, (B["bill"]) / res.min_bill, rtol=1e-12
    )


def test_the_cli_analyse_policies_refuses_another_analysis_s_options(capsys):
    code, out, err = run_cli(capsys, "analyse", "policies", SCALAR, "--grid", "11")
    assert code == 2 and out == "" and "--grid applies only to analyse efficiency" in one_error_line(err)
    code, _, err = run_cli(capsys, "analyse", "efficiency", SCALAR, "--paths", "5")
    assert code == 2 and "--paths applies only to analyse policies" in one_error_line(err)


@pytest.mark.slow
def test_the_cli_analyse_policies_json_has_a_row_per_class_pair(capsys):
    code, out, _ = run_cli(capsys, "analyse", "policies", SCALAR, "--paths", "20", "--steps", "200", "--json")
    d = json.loads(out)
    assert code == 0 and len(d["rows"]) == 9
    pairs = {tuple(r["classes"]) for r in d["rows"]}
    assert ("threshold", "threshold") in pairs and ("periodic", "bernoulli") in pairs
    for r in d["rows"]:
        assert {"policy1", "policy2", "J1", "J2", "rate1", "rate2", "bill", "vs_bernoulli"} <= set(r)
        assert r["exact"] is (r["solution"] in ("exact", "mixed"))
    assert d["answer"]["verdict"] in ("shrinks", "widens")


def test_the_threshold_trade_off_curve_lies_below_the_bernoulli_one_for_player_1(scalar_game):
    from nash.schedules import tradeoff

    t = tradeoff(scalar_game, points=41, max_period=4, threshold=True, paths=40, steps=600, seed=1)
    pt = t.players[0]
    assert pt.threshold_rates is not None and pt.best_threshold is not None
    # At equal rate the threshold player's estimation part is lower (player 1 wants it low): compare the
    # curves where both are defined, interpolating the Bernoulli curve (rates increasing) in the test.
    ok = np.isfinite(pt.bernoulli_E)
    rates, E = pt.bernoulli_rates[ok][::-1], pt.bernoulli_E[ok][::-1]
    inside = (pt.threshold_rates > max(rates.min(), 0.1)) & (pt.threshold_rates < 0.95)
    assert inside.sum() >= 5
    assert np.all(pt.threshold_E[inside] < np.interp(pt.threshold_rates[inside], rates, E))
    d = pt.to_dict()
    assert d["threshold"]["exact"] is False and len(d["threshold"]["delta"]) == len(pt.threshold_deltas)
