"""``ccgame eval`` with threshold players: exact or simulated (said so), the JSON keys, and every refusal."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from tests.helpers import PURSUIT_EVASION, SCALAR, one_error_line, run_cli
from tests.model.test_threshold import extrapolated_law
from tests.reference import reference


def test_a_threshold_against_a_player_transmitting_every_step_is_exact(capsys, scalar_game):
    code, out, _ = run_cli(
        capsys,
        "eval",
        SCALAR,
        "--policy1",
        "threshold",
        "--delta1",
        "0.3",
        "--policy2",
        "bernoulli",
        "--q",
        "0",
    )
    assert code == 0 and "EXACT" in out and "Fredholm" in out and "SIMULATED" not in out
    code, out, _ = run_cli(
        capsys, "eval", SCALAR, "--policy", "threshold", "--delta1", "0.3", "--delta2", "0", "--json"
    )
    d = json.loads(out)
    ref = reference(scalar_game)
    rate, m = extrapolated_law(ref.Phi[0, 0], math.sqrt(ref.W[0, 0]), 0.3)
    g = scalar_game
    assert d["exact"] is True and d["method"] == "fredholm"
    np.testing.assert_allclose(
        [d["J1"], d["rate1"]],
        [ref.J_tilde_star + ref.Lambda_tilde[0, 0] * m + g.lambda11 * rate + g.lambda12, rate],
        rtol=1e-9,
    )
    assert d["J1_ci"] == [d["J1"], d["J1"]] and d["rate2"] == 1.0
    assert d["policy1"] == {"kind": "threshold", "delta": 0.3, "weight": None}
    assert d["policy2"] == {"kind": "threshold", "delta": 0.0, "weight": None}


def test_a_threshold_pair_is_simulated_and_says_so(capsys):
    argv = ["eval", SCALAR, "--policy", "threshold", "--delta1", "0.3", "--delta2", "0.4"]
    argv += ["--paths", "20", "--steps", "500", "--seed", "3"]
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0 and "SIMULATED" in out and "20 path(s) x 500 steps" in out and "seed 3" in out
    code, out, _ = run_cli(capsys, *argv, "--json")
    d = json.loads(out)
    for key in ("J1", "J2", "rate1", "rate2", "paths", "steps", "seed", "policy1", "policy2"):
        assert key in d
    assert d["exact"] is False and (d["paths"], d["steps"], d["seed"]) == (20, 500, 3)
    assert len(d["J1_ci"]) == 2 and d["J1_ci"][0] < d["J1"] < d["J1_ci"][1]
    assert len(d["J2_ci"]) == 2 and d["J2_ci"][0] < d["J2"] < d["J2_ci"][1]
    _, again, _ = run_cli(capsys, *argv, "--json")
    assert json.loads(again)["J1"] == d["J1"]


def test_mixed_classes_and_a_weight_on_two_states(capsys, pe_game):
    argv = ["eval", PURSUIT_EVASION, "--policy1", "threshold", "--delta1", "0.5", "--weight1", "2,0.3;0.3,1"]
    argv += [
        "--policy2",
        "periodic",
        "--period2",
        "3",
        "--paths",
        "10",
        "--steps",
        "300",
        "--seed",
        "1",
        "--json",
    ]
    code, out, _ = run_cli(capsys, *argv)
    d = json.loads(out)
    assert code == 0 and d["policy1"]["weight"] == [[2.0, 0.3], [0.3, 1.0]]
    assert (
        d["policy2"] == {"kind": "periodic", "period": 3, "offset": 0} and abs(d["rate2"] - 1 / 3) <= 1 / 300
    )


def test_a_divergent_pair_is_a_question_without_an_answer(capsys):
    code, out, _ = run_cli(
        capsys, "eval", SCALAR, "--policy", "threshold", "--delta1", "inf", "--delta2", "0"
    )
    assert code == 1 and "NO ANSWER" in out and "no stationary error" in out
    code, out, _ = run_cli(
        capsys,
        "eval",
        SCALAR,
        "--policy1",
        "bernoulli",
        "--p",
        "0.95",
        "--policy2",
        "threshold",
        "--delta2",
        "0.3",
    )
    assert code == 1 and "rho = 1.0" in out


@pytest.mark.parametrize(
    "extra, match",
    [
        (
            ["--delta1", "-1", "--delta2", "0"],
            r"--delta1 must be a number >= 0 \(or inf: never transmit\), got '-1'",
        ),
        (["--delta1", "nan", "--delta2", "0"], "--delta1 must be a number >= 0"),
        (
            ["--delta1", "1", "--delta2", "1", "--weight1", "1,0;0,1"],
            "--weight1 must be 1x1 for a game with n = 1",
        ),
        (
            ["--delta1", "1", "--delta2", "1", "--weight2", "-2"],
            "--weight2: weight must be positive definite",
        ),
        (
            ["--delta1", "1", "--delta2", "1", "--weight1", "1,x"],
            "--weight1 must be a matrix written by rows",
        ),
        (["--delta1", "1", "--delta2", "1", "--paths", "0"], "--paths must be an integer >= 1, got 0"),
        (["--delta1", "1", "--delta2", "1", "--steps", "0"], "--steps must be an integer >= 1, got 0"),
        # The time limit refuses it first; without one, the memory guard does.
        (
            ["--delta1", "1", "--delta2", "1", "--paths", "1000000000"],
            r"eval with a threshold player on a game with n = 1 would take about .* s, more than",
        ),
        (["--delta1", "1"], "player 2 is threshold .*: give --delta2"),
        (["--delta1", "1", "--delta2", "1", "--p", "0.3"], "--p applies to a Bernoulli player 1"),
        (["--delta1", "1", "--delta2", "1", "--sigma", "exact"], "--sigma and --truncation"),
        (["--delta1", "1", "--delta2", "1", "--estimator", "exact"], "has no exact route"),
    ],
)
def test_bad_threshold_input_is_one_line_exit_2(capsys, extra, match):
    code, out, err = run_cli(capsys, "eval", SCALAR, "--policy", "threshold", *extra)
    assert code == 2 and out == ""
    assert re.search(match, one_error_line(err))


def test_without_a_time_limit_the_memory_guard_refuses_a_huge_batch(capsys, monkeypatch):
    monkeypatch.setenv("CCGAME_TIME_LIMIT", "0")
    code, out, err = run_cli(
        capsys,
        "eval",
        SCALAR,
        "--policy",
        "threshold",
        "--delta1",
        "1",
        "--delta2",
        "1",
        "--paths",
        "1000000000",
    )
    assert code == 2 and out == ""
    assert re.search(r"would take about \d+ MiB \(limit 1024 MiB\)", one_error_line(err))


def test_monte_carlo_flags_are_refused_where_nothing_is_simulated(capsys):
    code, _, err = run_cli(capsys, "eval", SCALAR, "--p", "0.4", "--q", "0.5", "--seed", "1")
    assert code == 2 and "--seed applies only to a pair with a threshold player" in one_error_line(err)
    code, _, err = run_cli(
        capsys, "eval", SCALAR, "--policy", "bernoulli", "--p", "0.4", "--q", "0.5", "--delta1", "1"
    )
    assert code == 2 and "--delta1 applies to a threshold player 1" in one_error_line(err)


def test_simulate_keeps_its_open_loop_classes(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--policy", "threshold")
    assert code == 2 and "--policy must be one of ['bernoulli', 'periodic']" in one_error_line(err)


def test_the_monte_carlo_on_a_local_pool_gives_the_same_numbers(capsys):
    argv = ["eval", SCALAR, "--policy", "threshold", "--delta1", "0.3", "--delta2", "0.4"]
    argv += ["--paths", "20", "--steps", "300", "--seed", "2", "--json"]
    _, here, _ = run_cli(capsys, *argv)
    code, pool, _ = run_cli(capsys, *argv, "--workers", "2")
    assert code == 0 and json.loads(pool)["J1"] == json.loads(here)["J1"]
    code, _, err = run_cli(capsys, *argv, "--scheduler", "tcp://127.0.0.1:1")
    assert code == 2 and "cannot reach the Dask scheduler" in one_error_line(err)
