"""The running command's clock (model.pace): a loop whose measured pace passes the limit is refused, one line."""

import time

import pytest

from model import ProblemSizeError, load_game
from model.pace import Pace, running_clock, start_clock, stop_clock
from nash import solve
from nash.cli.main import main


@pytest.fixture
def clock():
    """Start a clock (the test sets its limit and start); always stopped afterwards."""
    yield start_clock
    stop_clock()


def test_no_clock_nothing_is_refused():
    assert running_clock() is None
    pace = Pace("a loop", 10**9)
    for done in (1, 2, 3):
        pace.tick(done)  # however slow the loop, from Python nothing is refused on time


def test_a_pace_past_the_limit_is_refused_with_its_measurement(clock):
    clock(limit=8.0)
    pace = Pace("the test loop", 1000, "unit", "fewer units")
    time.sleep(0.01)
    pace.tick(1)  # 0.01 s a unit x 999 left: about 10 s, but the first tick allows twice the limit...
    time.sleep(0.01)
    with pytest.raises(ProblemSizeError) as info:
        pace.tick(2)  # ...the second does not
    msg = str(info.value)
    assert msg.startswith("the test loop would take about ")
    assert (
        "more than the 8 s limit" in msg and "ms a unit over the 1 after the first 1, 2 of 1000 done" in msg
    )
    assert "fewer units, or set CCGAME_TIME_LIMIT=SECONDS" in msg


def test_the_first_tick_pays_the_warm_up(clock):
    # 12 s into a command limited to 10 s: the first unit's pace (it carries the warm-up) refuses only
    # past twice the limit; from the second unit on the limit itself counts.
    clock(limit=10.0, started=time.monotonic() - 12.0)
    pace = Pace("a loop", 3)
    pace.tick(1)
    with pytest.raises(ProblemSizeError, match="a loop would take about 1[2-9]"):
        pace.tick(2)
    clock(limit=10.0, started=time.monotonic() - 25.0)
    with pytest.raises(ProblemSizeError):
        Pace("a loop", 3).tick(1)


def test_the_last_unit_and_an_unlimited_clock_refuse_nothing(clock):
    clock(limit=1.0, started=time.monotonic() - 100.0)
    Pace("a loop", 5).tick(5)  # nothing is left to refuse
    clock(limit=float("inf"), started=time.monotonic() - 100.0)
    Pace("a loop", 5).tick(1)


def test_a_fine_screening_grid_is_refused_by_its_pace(clock):
    game = load_game("examples/scalar.toml")
    clock(limit=0.05, started=time.monotonic() - 0.1)
    with pytest.raises(
        ProblemSizeError, match=r"the screening grid of 301 x 301 points would take about .*--screen"
    ):
        solve(game, screen=301)
    stop_clock()
    assert solve(game, screen=301).success  # the same solve from Python, no clock: answered


def test_an_exhaustive_grid_and_many_starts_are_paced(clock):
    game = load_game("examples/scalar.toml")
    clock(limit=0.01, started=time.monotonic() - 0.02)
    with pytest.raises(ProblemSizeError, match=r"the exhaustive method's 401-point grid .*--option grid=N"):
        solve(game, "exhaustive", options={"grid": 401})
    clock(limit=0.01, started=time.monotonic() - 0.02)
    with pytest.raises(ProblemSizeError, match=r"mcp's 6 starts would take about .*fewer --starts"):
        solve(game, starts=[(0.1 * k, 0.5) for k in range(1, 7)])


def test_the_command_line_runs_a_clock_and_prints_the_refusal(monkeypatch, capsys):
    monkeypatch.setenv("CCGAME_TIME_LIMIT", "0.05")
    assert main(["solve", "examples/scalar.toml", "--screen", "301"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the screening grid of 301 x 301 points would take about" in err[0]
    assert running_clock() is None  # stopped when the command ended


def test_a_long_monte_carlo_run_is_refused_by_its_pace(monkeypatch, capsys):
    monkeypatch.setenv("CCGAME_TIME_LIMIT", "0.5")
    argv = ["simulate", "examples/scalar.toml", "--p", "0.5", "--q", "0.5", "--paths", "1", "--quiet"]
    assert main([*argv, "--horizon", "1e5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ccgame: error: a Monte Carlo run of 1 path x 10000000 steps would take about"), err
    assert "(--paths, --horizon)" in err
