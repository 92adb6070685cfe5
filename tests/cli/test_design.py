"""``ccgame design GAME --target-rates R1,R2``: reached, not reachable, bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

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


@pytest.mark.slow
def test_design_unreachable_exits_1_with_the_closest_rates(capsys, tmp_path):
    fig = tmp_path / "design.png"
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.001,0.999", "--plot", str(fig))
    assert code == 1 and "NOT REACHED" in out and "closest reachable rates" in out
    assert "nan" not in out.lower() and fig.stat().st_size > 10_000


def test_design_one_free_price(capsys):
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.5,0.5", "--free", "lambda11")
    assert code == 1 and "lambda11" in out and "lambda22" not in out.split("free:")[1].splitlines()[0]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--target-rates", "0,0.5"], "target rate of player 1 must be in (0, 1)"),
        (["--target-rates", "0.5,1"], "target rate of player 2 must be in (0, 1)"),
        (["--target-rates", "0.5"], "--target-rates must be two numbers"),
        (["--target-rates", "x,y"], "--target-rates must be two numbers"),
        (["--target-rates", "0.5,0.5", "--free", "lambda21"], "cannot move the rates"),
        (
            ["--target-rates", "0.5,0.5", "--free", "nope"],
            "unknown free parameter 'nope': design moves lambda11 and/or lambda22",
        ),
        (["--target-rates", "0.5,0.5", "--bounds", "10,1"], "bounds must satisfy 0 < lo < hi"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, _, err = run_cli(capsys, "design", SCALAR, *argv)
    assert code == 2 and message in one_error_line(err)


def test_design_for_a_cost(capsys):
    code, out, _ = run_cli(capsys, "design", SCALAR, "--cost", "E=1,rate1=20,rate2=20", "--json")
    d = json.loads(out)
    assert code == 0 and d["success"] is True and d["value"] < d["start_value"]


@pytest.mark.parametrize(
    "argv, message",
    [
        ([], "give exactly one of --target-rates"),
        (["--cost", "E=1", "--target-rates", "0.5,0.5"], "give exactly one of --target-rates"),
        (["--cost", "E"], "--cost must be TERM=WEIGHT"),
        (["--cost", "Z=1"], "cost term 'Z' is not one of"),
    ],
)
def test_bad_cost_is_one_line_and_exit_2(capsys, argv, message):
    code, _, err = run_cli(capsys, "design", SCALAR, *argv)
    assert code == 2 and message in one_error_line(err)


def test_free_names_only_what_design_accepts(capsys):
    code, _, err = run_cli(capsys, "design", SCALAR, "--target-rates", "0.5,0.5", "--free", "foo")
    line = one_error_line(err)
    assert code == 2 and "lambda11 and/or lambda22" in line
    assert "A[i,j]" not in line and " h," not in line and "lambda12" not in line


def test_prices_outside_the_bounds_are_said_clipped_and_no_equilibrium_exits_1(capsys, tmp_path):
    """lambda11 = lambda22 = 1e9 start at the bound 1e4, where the scalar game has no certified equilibrium:
    a valid request without an answer (exit 1, stdout), and the message says the start was clipped."""
    text = Path(SCALAR).read_text()
    text = re.sub(r"lambda11 = [0-9.]+", "lambda11 = 1e9", text)
    text = re.sub(r"lambda22 = [0-9.]+", "lambda22 = 1e9", text)
    game = tmp_path / "expensive.toml"
    game.write_text(text)
    code, out, err = run_cli(capsys, "design", str(game), "--target-rates", "0.5,0.5")
    assert code == 1 and err == "" and "NO CERTIFIED EQUILIBRIUM" in out
    assert "lambda11 = 1e+09" in out and "clipped to the price bounds [0.001, 10000]" in out
    code, out, _ = run_cli(capsys, "design", str(game), "--target-rates", "0.5,0.5", "--json")
    assert code == 1 and json.loads(out)["equilibrium"] is None


def test_a_clipped_start_that_works_is_reported(capsys, tmp_path):
    text = re.sub(r"lambda22 = [0-9.]+", "lambda22 = 60", Path(SCALAR).read_text())
    game = tmp_path / "g.toml"
    game.write_text(text)
    _, out, _ = run_cli(capsys, "design", str(game), "--target-rates", "0.5,0.5", "--bounds", "1,50")
    assert "the game's lambda22 = 60 lies outside the price bounds [1, 50]" in out
    d = json.loads(
        run_cli(capsys, "design", str(game), "--target-rates", "0.5,0.5", "--bounds", "1,50", "--json")[1]
    )
    assert d["clipped"] == ["lambda22"] and d["bounds"] == [1.0, 50.0]


def test_an_answer_held_by_a_price_bound_says_within_the_bounds(capsys):
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.001,0.999", "--bounds", "0.01,100")
    assert code == 1 and "closest reachable rates within the price bounds [0.01, 100]" in out


def test_the_figure_spans_the_bounds_the_design_used(capsys, tmp_path, monkeypatch):
    """The command computes the reachable rates over the design's own bounds, prints them and draws them."""
    import nash.analysis
    from nash.analysis import ReachableRates

    seen = []

    def fake(game, free, bounds, points=12, **kw):
        seen.append(tuple(bounds))
        return ReachableRates(
            free=tuple(free),
            bounds=tuple(bounds),
            points=points,
            prices=(),
            rates=(),
            missing=points ** len(free),
            wall_time_s=0.0,
        )

    monkeypatch.setattr(nash.analysis, "reachable_rates", fake)
    fig = tmp_path / "d.png"
    code, out, _ = run_cli(
        capsys,
        "design",
        SCALAR,
        "--target-rates",
        "0.5,0.5",
        "--bounds",
        "2,80",
        "--plot",
        str(fig),
        "--json",
    )
    d = json.loads(out)
    assert (
        code == 0 and d["reachable"]["bounds"] == d["bounds"] == [2.0, 80.0] and fig.stat().st_size > 10_000
    )
    code, out, _ = run_cli(capsys, "design", SCALAR, "--target-rates", "0.5,0.5", "--plot", str(fig))
    assert code == 0 and "reachable rates: 0 certified equilibria" in out and "figure written to" in out
    assert seen == [(2.0, 80.0), (1e-3, 1e4)]
