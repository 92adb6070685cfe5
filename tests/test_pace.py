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
    clock(limit=1.0)
    pace = Pace("the test loop", 1000, "unit", "fewer units")
    time.sleep(0.5)
    pace.tick(1)  # the first unit pays the warm-up: it sets the mark, it refuses nothing...
    time.sleep(0.01)
    pace.tick(2)  # ...one unit measured in 0.01 s is not a pace yet...
    time.sleep(0.01)
    pace.tick(3)
    time.sleep(0.01)
    with pytest.raises(ProblemSizeError) as info:
        pace.tick(4)  # ...three are: 0.01 s a unit, 996 left, about 10 s
    msg = str(info.value)
    assert msg.startswith("the test loop would take about ")
    assert "more than the 0.75 s of the 1 s limit a loop may use" in msg
    assert "ms a unit over the 3 after the first 1, 4 of 1000 done" in msg
    assert "fewer units, or set CCGAME_TIME_LIMIT=SECONDS" in msg


def test_the_first_tick_only_sets_the_mark(clock):
    clock(limit=10.0, started=time.monotonic() - 12.0)
    pace = Pace("a loop", 10)
    pace.tick(1)  # already past the limit, but the first tick only sets the mark
    time.sleep(0.3)
    with pytest.raises(ProblemSizeError, match="a loop would take about 1[2-9]"):
        pace.tick(2)  # one unit measured over more than MIN_WINDOW_S is a pace


def test_within_the_limit_nothing_is_refused(clock):
    clock(limit=10.0)
    pace = Pace("a loop", 20)
    for done in range(1, 20):
        time.sleep(0.001)
        pace.tick(done)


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
    with pytest.raises(
        ProblemSizeError, match=r"mcp's 6 starts would pass .* [0-9] starts of 6 took .*fewer --starts"
    ):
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


def test_a_loop_of_unknown_length_is_refused_before_its_next_unit_would_pass(clock):
    clock(limit=1.0)
    pace = Pace("an outer optimiser", None, "evaluation", "a smaller --max-iter")
    pace.tick(1)
    time.sleep(0.3)
    pace.tick(2)  # 0.3 s measured, the next would end near 0.6 s: within 0.75 s
    time.sleep(0.3)
    with pytest.raises(ProblemSizeError) as info:
        pace.tick(3)  # the next would end near 0.9 s
    msg = str(info.value)
    assert msg.startswith(
        "an outer optimiser would pass the 0.75 s of the 1 s limit a loop may use: 3 evaluations"
    )
    assert "ms each after the first 1, and more were still needed; a smaller --max-iter" in msg


def test_a_design_whose_outer_iterations_pass_the_limit_is_refused_not_failed(clock):
    from nash import design_for_cost

    game = load_game("examples/scalar.toml")
    # Raised inside the outer solver's callback, the refusal would reach the caller as CasADi's
    # RuntimeError, or as a failed design: it is kept and raised once the solver returns.
    clock(limit=0.02, started=time.monotonic() - 0.05)
    with pytest.raises(ProblemSizeError, match="the design's outer iterations would pass"):
        design_for_cost(game, {"E": 1.0, "rate1": 20.0, "rate2": 20.0}, max_iter=50)


def test_a_grid_in_chunks_under_the_clock_has_the_values_of_one_call(clock):
    import numpy as np

    from model import cost_model
    from nash.kkt import GRID_CHUNK, kkt_system

    system = kkt_system(cost_model(load_game("examples/scalar.toml")))
    rng = np.random.default_rng(3)
    ps, qs = rng.uniform(0.0, 0.9, 2 * GRID_CHUNK + 7), rng.uniform(0.0, 0.9, 2 * GRID_CHUNK + 7)
    whole = system.costs_at(ps, qs)
    clock(limit=1e6)
    chunked = system.costs_at(ps, qs)  # three chunks, the last one padded
    np.testing.assert_array_equal(chunked, whole)


def test_an_unlimited_clock_evaluates_a_grid_in_one_call_as_python_does(clock, monkeypatch):
    """With the limit lifted (CCGAME_TIME_LIMIT=0 starts an infinite clock) there is nothing to pace:
    the grid is one mapped call, as from Python, not chunks."""
    import numpy as np

    from model import CostModel, cost_model
    from nash.kkt import GRID_CHUNK, kkt_system

    system = kkt_system(cost_model(load_game("examples/scalar.toml")))
    sizes = []
    prefetch = CostModel.prefetch

    def counted(self, points, order):
        points = list(points)
        sizes.append(len(points))  # each mapped call tells the backend its points first
        return prefetch(self, points, order)

    monkeypatch.setattr(CostModel, "prefetch", counted)
    ps = qs = np.linspace(0.0, 0.5, 2 * GRID_CHUNK + 7)
    clock(limit=float("inf"))
    system.costs_at(ps, qs)
    clock(limit=1e6)
    system.costs_at(ps, qs)
    assert sizes == [len(ps), GRID_CHUNK, GRID_CHUNK, GRID_CHUNK]


def test_a_first_unit_of_a_second_is_a_measurement_and_a_repeated_tick_is_none(clock, monkeypatch):
    import model.pace

    monkeypatch.setattr(model.pace, "FIRST_UNIT_S", 0.1)  # stands for a first unit of a second
    clock(limit=4.0)
    pace = Pace("a slow loop", 100, "unit")
    time.sleep(0.15)
    with pytest.raises(
        ProblemSizeError, match=r"a slow loop would take about 1[0-9](\.\d)? s .* over the first 1 of 100"
    ):
        pace.tick(1)
    pace = Pace("a loop", 10)
    time.sleep(0.01)
    pace.tick(1)
    time.sleep(0.3)
    pace.tick(1)  # the same count again: nothing measured, nothing refused (no division by zero)


@pytest.mark.parametrize("refused_call", [1, 3])
def test_a_refusal_inside_the_designs_inner_solve_is_raised_after_ipopt(clock, monkeypatch, refused_call):
    from nash import design_for_cost
    from nash.analysis import price_map

    game = load_game("examples/scalar.toml")
    real, calls = price_map.solve, []

    def solve(*args, **kwargs):
        calls.append(1)
        if len(calls) == refused_call:
            raise ProblemSizeError("the inner solve's loop would take about 99 s in all")
        return real(*args, **kwargs)

    # Inside IPOPT's callback the refusal would come back as CasADi's RuntimeError: it is kept and
    # raised once IPOPT returns; a refused starting solve is not a game without an equilibrium.
    monkeypatch.setattr(price_map, "solve", solve)
    with pytest.raises(ProblemSizeError, match="the inner solve's loop would take about 99 s"):
        design_for_cost(game, {"E": 1.0, "rate1": 20.0, "rate2": 20.0}, max_iter=50)
