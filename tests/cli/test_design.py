"""``ccgame design GAME --target-rates R1,R2``: reached, not reachable, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers import SCALAR, one_error_line, run_cli
from tests.reference import reference_equilibrium


def test_design_json_reaches_the_target_by_the_reference(capsys, scalar_game):
    code, out, err = run_cli(capsys, "design", SCALAR, "--target-rates", "0.5,0.5", "--json")
    d = json.loads(out)
    assert code == 0 and err == "" and d["reached"] is True and d["certified"] is True
    designed = scalar_game.replace(**d["prices"])
    p, q = reference_equilibrium(designed)
    np.testing.assert_allclose([1 - p, 1 - q], [0.5, 0.5], atol=1e-7)


def test_design_unreachable_exits_1_with_the_closest_rates(capsys, tmp_path):
    fig = tmp_path / "design.png"
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.001,0.999", "--plot", str(fig))
    assert code == 1 and "NOT REACHED" in out and "closest reachable rates" in out
    assert "nan" not in out.lower() and fig.stat().st_size > 10_000


def test_design_one_free_price(capsys):
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.5,0.5", "--free", "lambda11")
    assert code == 1 and "lambda11" in out and "lambda22" not in out.split("free:")[1].splitlines()[0]


@pytest.mark.parametrize("argv, message", [
    (["--target-rates", "0,0.5"], "target rate of player 1 must be in (0, 1)"),
    (["--target-rates", "0.5,1"], "target rate of player 2 must be in (0, 1)"),
    (["--target-rates", "0.5"], "--target-rates must be two numbers"),
    (["--target-rates", "x,y"], "--target-rates must be two numbers"),
    (["--target-rates", "0.5,0.5", "--free", "lambda21"], "cannot move the rates"),
    (["--target-rates", "0.5,0.5", "--free", "nope"], "unknown parameter 'nope'"),
    (["--target-rates", "0.5,0.5", "--bounds", "10,1"], "bounds must satisfy 0 < lo < hi"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, _, err = run_cli(capsys, "design", SCALAR, *argv)
    assert code == 2 and message in one_error_line(err)


def test_design_for_a_cost(capsys):
    code, out, _ = run_cli(capsys, "design", SCALAR, "--cost", "E=1,rate1=20,rate2=20", "--json")
    d = json.loads(out)
    assert code == 0 and d["success"] is True and d["value"] < d["start_value"]


@pytest.mark.parametrize("argv, message", [
    ([], "give exactly one of --target-rates"),
    (["--cost", "E=1", "--target-rates", "0.5,0.5"], "give exactly one of --target-rates"),
    (["--cost", "E"], "--cost must be TERM=WEIGHT"),
    (["--cost", "Z=1"], "cost term 'Z' is not one of"),
])
def test_bad_cost_is_one_line_and_exit_2(capsys, argv, message):
    code, _, err = run_cli(capsys, "design", SCALAR, *argv)
    assert code == 2 and message in one_error_line(err)
