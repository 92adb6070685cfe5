"""``ccgame solve``: equilibria with certificates, against the reference equilibrium; exit 1
when there is none; the installed console script."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from model import Game, load_game
from tests.helpers import ROOT, SCALAR, one_error_line, run_cli, scalar_kwargs, write_game
from tests.reference import reference_equilibrium

#: The text output prints p*, q* with 10 decimals.
PRINTED_ATOL = 1e-9


def test_cli_solve_json(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--json")
    d = json.loads(out)
    assert code == 0 and d["method"] == "mcp" and d["sigma"] == "exact-symbolic" and d["success"] is True
    (e,) = d["equilibria"]
    assert e["certified"] is True and len(e["deviation_gain"]) == 2
    np.testing.assert_allclose([e["p"], e["q"]], reference_equilibrium(scalar_game), atol=1e-8)
    assert e["policy1"] == {"kind": "bernoulli", "p": e["p"]} and e["policy2"] == {
        "kind": "bernoulli",
        "p": e["q"],
    }
    np.testing.assert_allclose([e["rate1"], e["rate2"]], [1 - e["p"], 1 - e["q"]], rtol=1e-15)
    assert "wall_time_s" in d and "runs" not in d


def test_cli_solve_json_with_runs(capsys):
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--json", "--runs", "--starts", "2")
    d = json.loads(out)
    assert code == 0 and d["runs"] and {"start", "p", "q", "success", "status"} <= set(d["runs"][0])


def test_cli_solve_human_readable(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "solve", SCALAR)
    assert code == 0 and "CERTIFIED" in out
    m = re.search(r"p\* = ([0-9.]+)\s+q\* = ([0-9.]+)", out)
    assert m, out
    np.testing.assert_allclose(
        [float(m[1]), float(m[2])], reference_equilibrium(scalar_game), atol=PRINTED_ATOL
    )


def test_cli_solve_truncated_says_what_it_certifies(capsys):
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--sigma", "truncated", "--truncation", "25")
    assert code == 0 and "CERTIFIED (for the t_p = 25 costs)" in out and "truncation bound" in out


def test_cli_solve_without_equilibrium_exits_1(capsys, tmp_path):
    """Costs per unit time: the only KKT point is not an equilibrium (test_equilibrium checks why)."""
    path = write_game(tmp_path, Game(**scalar_kwargs(cost_per="time")))
    code, out, err = run_cli(capsys, "solve", path)
    assert code == 1 and err == ""
    assert "no equilibrium found" in out and "CERTIFIED" not in out
    code, out, _ = run_cli(capsys, "solve", path, "--json")
    d = json.loads(out)
    assert code == 1 and d["success"] is False and d["equilibria"] == [] and d["rejected"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", SCALAR, "--method", "simplex"], "--method must be one of"),
        (["solve", SCALAR, "--sigma", "dense"], "sigma must be one of"),
        (["solve", SCALAR, "--truncation", "10"], "--truncation applies only"),
        (["solve", SCALAR, "--starts", "0"], "--starts must be an integer >= 1"),
        (["solve", SCALAR, "--seed", "-1"], "--seed must be an integer >= 0"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and message in one_error_line(err) and out == "", err


def _console_script() -> str:
    """The installed ``ccgame`` entry point (next to this Python first, then on PATH)."""
    here = Path(sys.executable).with_name("ccgame")
    found = str(here) if here.exists() else shutil.which("ccgame")
    assert found, "the ccgame console script is not installed (pip install -e '.[test]')"
    return found


def test_console_script_solves_the_scalar_example(scalar_game):
    proc = subprocess.run(
        [_console_script(), "solve", "examples/scalar.toml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "CERTIFIED" in proc.stdout and proc.stderr == ""
    m = re.search(r"p\* = ([0-9.]+)\s+q\* = ([0-9.]+)", proc.stdout)
    assert m, proc.stdout
    np.testing.assert_allclose(
        [float(m[1]), float(m[2])], reference_equilibrium(scalar_game), atol=PRINTED_ATOL
    )


def test_a_methods_own_option_is_passed_through_and_checked_by_the_method(capsys):
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--method", "exhaustive", "--option", "grid=11", "--json")
    d = json.loads(out)
    assert code == 0 and d["options"]["grid"] == 11 and d["success"]
    np.testing.assert_allclose(
        (d["equilibria"][0]["p"], d["equilibria"][0]["q"]),
        reference_equilibrium(load_game(SCALAR)),
        atol=1e-8,
    )


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--option", "grid=abc"], "method 'mcp' has no option 'grid'; its options: none"),
        (["--method", "exhaustive", "--option", "grid=abc"], "grid must be an integer >= 3, got 'abc'"),
        (["--method", "exhaustive", "--option", "grid=2"], "grid must be an integer >= 3, got 2"),
        (["--method", "pgd", "--option", "eta=0"], "eta must be a positive number"),
        (["--option", "grid"], "--option must be NAME=VALUE"),
    ],
)
def test_a_bad_method_option_is_one_line_naming_the_option(capsys, argv, fragment):
    code, out, err = run_cli(capsys, "solve", SCALAR, *argv)
    assert code == 2 and out == "" and fragment in one_error_line(err)


def test_solve_with_periodic_players_prints_the_equilibria_beside_the_bernoulli_one(capsys):
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--policy1", "periodic", "--max-period", "4")
    assert code == 0 and "policies: player 1 periodic, player 2 bernoulli" in out
    assert "CERTIFIED" in out and "beside it, the Bernoulli equilibrium: p* = 0.392127" in out
    code, out, _ = run_cli(capsys, "solve", SCALAR, "--policy", "periodic", "--max-period", "4", "--json")
    d = json.loads(out)
    assert code == 0 and d["equilibria"] == [] and d["mixed"]["player1"] and d["max_periods"] == [4, 4]
    assert {"kind", "period", "offset", "weight"} <= set(d["mixed"]["player2"][0])


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--policy", "periodic", "--method", "pgd"], "--method applies to the Bernoulli game"),
        (["--policy", "periodic", "--starts", "3"], "--starts applies to the Bernoulli game"),
        (["--policy", "periodic", "--option", "grid=3"], "--option applies to the Bernoulli game"),
        (["--max-period", "4"], "--max-period applies to a periodic player"),
        (["--policy", "periodic", "--max-period", "0"], "--max-period must be an integer >= 1"),
        (["--policy", "periodic", "--max-period", "500"], "floating-point operations at n = 1"),
    ],
)
def test_a_bad_request_of_the_schedules_game_is_one_line(capsys, argv, fragment):
    code, out, err = run_cli(capsys, "solve", SCALAR, *argv)
    assert code == 2 and out == "" and fragment in one_error_line(err)
