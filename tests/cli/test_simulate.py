"""``ccgame simulate``: the closed loop at the certified equilibrium (default), a given point, or a given pair of
scheduling policies."""

from __future__ import annotations

import json

import numpy as np
import pytest

from model import load_game, simulate
from model.policies import Bernoulli, Periodic
from tests.helpers import PURSUIT_EVASION, SCALAR, one_error_line, run_cli
from tests.reference import reference, reference_equilibrium


def test_simulate_defaults_to_the_certified_equilibrium_and_prints_both_costs(capsys, scalar_game):
    code, out, err = run_cli(capsys, "simulate", SCALAR, "--horizon", "20", "--paths", "50", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    np.testing.assert_allclose([d["p"], d["q"]], reference_equilibrium(scalar_game), atol=1e-8)
    assert {"J1", "J2", "J1_mc", "J2_mc", "J1_ci", "J2_ci", "rate1", "rate2", "Sigma_mc", "Sigma"} <= set(d)
    np.testing.assert_allclose(d["J1"], reference(scalar_game).costs(d["p"], d["q"])[0], rtol=1e-10)
    code, out, _ = run_cli(capsys, "simulate", SCALAR, "--horizon", "5", "--paths", "20")
    assert code == 0 and "analytic" in out and "simulated" in out and "99% CI" in out


@pytest.mark.parametrize(
    "args",
    [
        ["--p", "0.99", "--q", "0.5"],
        ["--policy", "periodic", "--period1", "200", "--period2", "200", "--offset2", "100"],
    ],
    ids=["bernoulli", "periodic"],
)
def test_simulate_outside_D_is_a_valid_question_without_an_answer(capsys, args):
    """A pair outside D has no steady state to estimate: said on stdout, exit 1, as ccgame eval does."""
    code, out, err = run_cli(capsys, "simulate", SCALAR, *args)
    assert code == 1 and not err and "outside the admissible set" in out and "rho" in out


def test_simulate_needs_both_or_neither_probability(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--p", "0.4")
    assert code == 2 and "give both players' values (--p/--q or --period1/--period2)" in one_error_line(err)


def test_simulate_rejects_a_bad_horizon(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--horizon", "-1")
    assert code == 2 and "--horizon must be a positive number" in one_error_line(err)


def test_simulate_plot_writes_one_path(capsys, tmp_path):
    out = tmp_path / "path.png"
    code, stdout, err = run_cli(
        capsys, "simulate", SCALAR, "--horizon", "3", "--paths", "10", "--plot", str(out)
    )
    assert code == 0 and err == "" and "drawn to" in stdout
    assert out.read_bytes().startswith(b"\x89PNG")


def test_simulate_with_plot_simulates_once_and_prints_the_numbers_it_prints_without(
    capsys, tmp_path, monkeypatch
):
    """--plot keeps the first path of the one run: one call of model.simulate, and the same seed gives the
    same printed numbers with and without the figure."""
    import sys

    import model

    real = model.simulate
    calls = []

    def counting(*args, **kwargs):
        calls.append(kwargs)
        return real(*args, **kwargs)

    # Wherever the command finds simulate: the package, its module, the command's own module.
    monkeypatch.setattr(model, "simulate", counting)
    monkeypatch.setattr(sys.modules["model.simulate"], "simulate", counting)
    monkeypatch.setattr(sys.modules["nash.cli.simulate"], "simulate", counting, raising=False)
    argv = (
        "simulate",
        SCALAR,
        "--p",
        "0.4",
        "--q",
        "0.5",
        "--horizon",
        "4",
        "--paths",
        "12",
        "--seed",
        "5",
        "--json",
    )
    code, out, err = run_cli(capsys, *argv, "--plot", str(tmp_path / "path.png"))
    assert code == 0 and err == "" and len(calls) == 1 and calls[0]["keep_trajectories"] is True
    with_plot = json.loads(out)
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0 and len(calls) == 2 and calls[1]["keep_trajectories"] is False
    without = json.loads(out)
    for d in (with_plot, without):
        d.pop("wall_time_s")
    assert with_plot == without
    assert (tmp_path / "path.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize(
    "game_file, argv, policy1, policy2",
    [
        (
            SCALAR,
            ("--policy", "periodic", "--period1", "3", "--period2", "3", "--offset2", "1"),
            Periodic(3),
            Periodic(3, 1),
        ),
        (
            SCALAR,
            ("--policy1", "periodic", "--period1", "2", "--offset1", "1", "--q", "0.5"),
            Periodic(2, 1),
            0.5,
        ),
        (
            PURSUIT_EVASION,
            ("--policy2", "periodic", "--p", "0.8", "--period2", "5", "--offset2", "2"),
            0.8,
            Periodic(5, 2),
        ),
    ],
    ids=[
        "scalar, both periodic",
        "scalar, periodic against Bernoulli",
        "pursuit-evasion, Bernoulli against periodic",
    ],
)
def test_simulate_runs_the_pair_of_policies_it_is_given(capsys, game_file, argv, policy1, policy2):
    """The command simulates exactly the pair the arguments name: its JSON is model.simulate's at that pair (the
    same seed, the same numbers), with both policies, and a periodic player's rate is exactly 1/period."""
    run = ("--horizon", "3", "--paths", "12", "--seed", "4")
    code, out, err = run_cli(capsys, "simulate", game_file, *argv, *run, "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    want = simulate(load_game(game_file), policy1, policy2, horizon=3.0, paths=12, seed=4, progress=False)
    want = json.loads(json.dumps(want.to_dict()))
    for x in (d, want):
        x.pop("wall_time_s")
    assert d == want
    for key, pol in (("1", policy1), ("2", policy2)):
        if isinstance(pol, Periodic):
            assert d[f"policy{key}"] == {"kind": "periodic", "period": pol.period, "offset": pol.offset}
            assert d[f"rate{key}"] == 1 / pol.period
        else:
            assert d[f"policy{key}"] == {"kind": "bernoulli", "p": pol}
    code, out, _ = run_cli(capsys, "simulate", game_file, *argv, *run)
    labels = [p.label() if isinstance(p, Periodic) else Bernoulli(p).label() for p in (policy1, policy2)]
    assert code == 0 and all(label in out for label in labels) and "99% CI" in out


def test_simulate_plots_a_periodic_pair(capsys, tmp_path):
    out = tmp_path / "periodic.png"
    argv = ("--policy", "periodic", "--period1", "3", "--period2", "2", "--horizon", "2", "--paths", "3")
    code, stdout, err = run_cli(capsys, "simulate", SCALAR, *argv, "--plot", str(out))
    assert code == 0 and err == "" and "drawn to" in stdout and "periodic(3)" in stdout
    assert out.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize(
    "argv, message",
    [
        (("--policy1", "periodic", "--p", "0.4", "--q", "0.5"), "--p applies to a Bernoulli player 1"),
        (("--period1", "3", "--p", "0.4", "--q", "0.5"), "--period1 applies to a periodic player 1"),
        (("--policy", "periodic", "--period1", "3"), "give both players' values"),
        (
            ("--policy", "periodic", "--offset1", "3", "--period1", "3", "--period2", "2"),
            "--offset1 3: offset must be an integer in [0, 3) for period 3, got 3",
        ),
        (("--policy2", "periodic", "--period2", "2"), "give both players' values"),
    ],
)
def test_simulate_refuses_policy_values_that_do_not_fit_in_one_line(capsys, argv, message):
    code, _, err = run_cli(capsys, "simulate", SCALAR, *argv, "--horizon", "1", "--paths", "2")
    assert code == 2 and message in one_error_line(err)


def test_without_values_a_periodic_pair_is_simulated_at_its_equilibrium(capsys):
    """Player 1 periodic against a Bernoulli player 2: the certified equilibrium of that game, simulated."""
    from nash import solve

    e = solve(load_game(SCALAR), policy=("periodic", "bernoulli")).equilibria[0]
    code, out, _ = run_cli(
        capsys, "simulate", SCALAR, "--policy1", "periodic", "--horizon", "2", "--paths", "3", "--json"
    )
    d = json.loads(out)
    assert code == 0 and d["policy1"] == e.policy1.to_dict() and d["policy2"] == e.policy2.to_dict()
    # Both periodic, the scalar example has no pure equilibrium: nothing to simulate, said on stdout, exit 1.
    code, out, err = run_cli(
        capsys, "simulate", SCALAR, "--policy", "periodic", "--horizon", "2", "--paths", "3"
    )
    assert code == 1 and err == "" and "nothing to simulate at" in out and "give the policies' values" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", SCALAR, "--p", "0.5", "--q", "0.5", "--horizon", "1e308"],
        ["plot", "trajectories", SCALAR, "--p", "0.5", "--q", "0.5", "--horizon", "1e308", "--out", "t.png"],
    ],
)
def test_a_horizon_past_any_run_is_one_line_not_an_overflow(capsys, argv):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert "horizon 1e+308 s is inf scheduling steps of h = 0.01, more than the 1e+15" in one_error_line(err)


def test_a_horizon_past_any_run_is_refused_from_python():
    from model import OptionError

    with pytest.raises(OptionError, match="horizon 1e[+]16 s is 1e[+]18 scheduling steps"):
        simulate(load_game(SCALAR), 0.5, 0.5, horizon=1e16, paths=2)
