"""The time limit: predictions from a measured-costs file, the refusal's one line, the limit's setting."""

from __future__ import annotations

import json
import math

import pytest

from model import OptionError, ProblemSizeError, budget
from tests.helpers import EXAMPLES, one_error_line, run_cli


@pytest.fixture
def costs(tmp_path, monkeypatch):
    """A measured-costs file written here: saddle point 2 s at n = 100 growing like n^3, reading 1 s per MB."""
    path = tmp_path / "measured_costs.json"
    stages = {
        "load": {"what": "reading", "n_ref": 10.0, "seconds": 10.0, "exponent": 1.0},
        "saddle_point": {"what": "the saddle point", "n_ref": 100.0, "seconds": 2.0, "exponent": 3.0},
        "simulate": {
            "what": "a Monte Carlo",
            "n_ref": 100.0,
            "seconds": 4.0,
            "exponent": 2.0,
            "units": 1000.0,
        },
    }
    path.write_text(json.dumps({"machine": "measured on a test machine", "stages": stages}))
    monkeypatch.setattr(budget, "MEASURED_COSTS", path)
    monkeypatch.delenv(budget.ENV_TIME_LIMIT, raising=False)
    return path


def test_a_prediction_scales_the_measurement_by_its_power_law_and_its_units(costs):
    stages, machine = budget.stage_costs()
    assert machine == "measured on a test machine"
    assert stages["saddle_point"].predict(200) == pytest.approx(16.0)
    assert stages["simulate"].predict(50, units=500.0) == pytest.approx(4.0 * 0.5 * 0.25)
    assert budget.check_command_time("x", 150, stages_run=["saddle_point"]) == pytest.approx(2.0 * 1.5**3)


def test_a_command_over_the_limit_is_refused_with_the_measurement(costs):
    with pytest.raises(ProblemSizeError) as err:
        budget.check_command_time(
            "check", 300, stages_run=["saddle_point", "simulate"], units={"simulate": 1000.0}
        )
    message = str(err.value)
    # 2 * 27 + 4 * 9 = 90 s; the saddle point is the larger part and is the measurement quoted.
    assert message.startswith(
        "ccgame check on a game with n = 300 would take about 90 s, more than the 30 s limit"
    )
    assert "measured on a test machine: the saddle point took 2 s at 100 states, growing like n^3" in message
    assert "CCGAME_TIME_LIMIT" in message


def test_the_limit_comes_from_the_environment(costs, monkeypatch):
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "100")
    assert budget.check_command_time("check", 300, stages_run=["saddle_point"]) == pytest.approx(54.0)
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "0")
    assert budget.time_limit() == math.inf
    assert budget.check_command_time("check", 10**4, stages_run=["saddle_point"]) > 1e6
    for bad in ("soon", "-1", "nan"):
        monkeypatch.setenv(budget.ENV_TIME_LIMIT, bad)
        with pytest.raises(OptionError, match=r"CCGAME_TIME_LIMIT must be a number of seconds >= 0"):
            budget.time_limit()


def test_a_file_too_long_to_read_is_refused_before_it_is_read(costs, tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * 4_000_000)  # 4 MB at the measured 1 s per MB
    budget.check_file_time(big)
    budget.check_file_time(tmp_path / "missing.toml")  # left to load_game to report
    big.write_bytes(b"#" * 40_000_000)
    with pytest.raises(ProblemSizeError, match=r"reading .*big.toml' \(40 MB\) would take about 40 s"):
        budget.check_file_time(big)


def test_without_measurements_nothing_is_refused(tmp_path, monkeypatch):
    broken = tmp_path / "measured_costs.json"
    broken.write_text("{not json")
    monkeypatch.setattr(budget, "MEASURED_COSTS", broken)
    assert budget.stage_costs() == ({}, "")
    assert budget.check_command_time("solve", 10**5) == 0.0


def test_the_shipped_measurements_cover_every_stage_a_command_runs():
    stages, machine = budget.stage_costs()
    declared = {s for names in budget.COMMAND_STAGES.values() for s in names}
    needed = {s for s in declared if not s.startswith("command:")} | {"load", "certified_solve"}
    assert needed <= set(stages) and machine.startswith("measured on")
    # The commands measured whole: every line the benchmark wrote belongs to a command; one it could
    # not run on its games (none finished) is predicted by its stages instead.
    whole = {s for s in stages if s.startswith("command:")}
    rows = {s for s in whole if s.startswith("command:compare ")}
    assert whole - rows <= declared and {"command:compare base", "command:analyse efficiency"} <= whole
    # A comparison's rows: both parts of every method on every backend it is measured on.
    assert budget.compare_row_stage("warm", "exhaustive", "truncated:400") in rows
    assert budget.compare_row_stage("repeat", "mcp", "structured") in rows


def test_the_command_line_reports_a_bad_limit_in_one_line(capsys, monkeypatch):
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "soon")
    code, _, err = run_cli(capsys, "check", str(EXAMPLES / "scalar.toml"))
    assert code == 2
    assert (
        "CCGAME_TIME_LIMIT must be a number of seconds >= 0 (0 for no limit), got 'soon'"
        in one_error_line(err)
    )


def test_the_command_line_reports_a_bad_worker_count_in_one_line(capsys, monkeypatch):
    # Even where the game is too small for any copy to be made: the variable is checked first.
    monkeypatch.setenv("CCGAME_WORKERS", "many")
    code, _, err = run_cli(capsys, "solve", str(EXAMPLES / "scalar.toml"))
    assert code == 2
    assert "CCGAME_WORKERS must be a whole number of processes >= 1, got 'many'" in one_error_line(err)


def test_a_command_of_many_solves_is_predicted_from_its_own_measurement(costs):
    data = json.loads(costs.read_text())
    data["stages"]["certified_solve"] = {"what": "a solve", "n_ref": 100.0, "seconds": 1.0, "exponent": 2.0}
    data["stages"]["command:analyse efficiency"] = {
        "what": "ccgame analyse efficiency as a whole process",
        "n_ref": 20.0,
        "seconds": 15.0,
        "exponent": 2.0,
    }
    costs.write_text(json.dumps(data))
    # Its own line: 15 s at 20 states, n^2.
    assert budget.check_command_time("analyse efficiency", 20) == pytest.approx(15.0)
    with pytest.raises(ProblemSizeError) as err:
        budget.check_command_time("analyse efficiency", 30)
    assert str(err.value).startswith(
        "ccgame analyse efficiency on a game with n = 30 would take about 33.8 s"
    )
    assert "ccgame analyse efficiency as a whole process took 15 s at 20 states" in str(err.value)
    # A command measured whole but missing from the file: the saddle point and one solve.
    assert budget.check_command_time("compare", 100) == pytest.approx(2.0 + 1.0)


def _with_compare_rows(costs) -> None:
    data = json.loads(costs.read_text())

    def line(what: str, seconds: float) -> dict:
        return {"what": what, "n_ref": 10.0, "seconds": seconds, "exponent": 2.0}

    data["stages"] |= {
        budget.COMPARE_BASE: line("the base", 1.0),
        budget.compare_row_stage("warm", "mcp", "exact"): line("mcp warm", 2.0),
        budget.compare_row_stage("repeat", "mcp", "exact"): line("mcp repeat", 0.5),
        budget.compare_row_stage("warm", "pgd", "exact"): line("pgd warm", 3.0),
        budget.compare_row_stage("repeat", "pgd", "exact"): line("pgd repeat", 1.0),
        budget.compare_row_stage("shared", "rows", "exact"): line("exact shared", 1.5)
        | {"measured": {"sizes": [5.0, 10.0], "seconds": [0.375, 1.5]}},
        budget.compare_row_stage("warm", "pgd", "truncated:100"): line("pgd t100 warm", 4.0),
        budget.compare_row_stage("repeat", "pgd", "truncated:100"): line("pgd t100 repeat", 2.0),
        budget.compare_row_stage("warm", "pgd", "truncated:400"): line("pgd t400 warm", 10.0),
        budget.compare_row_stage("repeat", "pgd", "truncated:400"): line("pgd t400 repeat", 8.0),
    }
    costs.write_text(json.dumps(data))


def test_a_comparison_is_predicted_row_by_row_with_its_repeats_and_shared_graphs(costs, monkeypatch):
    _with_compare_rows(costs)
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "0")
    names, units = budget.compare_stages([("mcp", "exact", None), ("pgd", "exact", None)], repeat=3)
    # base + (2 + 3·0.5) + (3 + 3·1) − 1.5 for the graphs the second row shares with the first.
    assert budget.check_command_time("compare", 10, units, names) == pytest.approx(1.0 + 3.5 + 6.0 - 1.5)
    # At twice the size every part grows like n^2; one row alone has nothing to share.
    names, units = budget.compare_stages([("pgd", "exact", None)], repeat=1)
    assert budget.check_command_time("compare", 20, units, names) == pytest.approx(4.0 * (1.0 + 3.0 + 1.0))
    # Beyond the sizes the sharing was measured at it is not credited: it could outgrow the rows.
    names, units = budget.compare_stages([("mcp", "exact", None), ("pgd", "exact", None)], repeat=1)
    assert budget.check_command_time("compare", 5, units, names) == pytest.approx(
        0.25 * (1.0 + 2.5 + 4.0) - 0.375
    )
    assert budget.check_command_time("compare", 20, units, names) == pytest.approx(4.0 * (1.0 + 2.5 + 4.0))


def test_a_truncation_not_measured_takes_the_next_measured_one_or_scales_the_largest(costs, monkeypatch):
    _with_compare_rows(costs)
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "0")
    names, units = budget.compare_stages([("pgd", "truncated", 50)], repeat=1)
    assert budget.compare_row_stage("warm", "pgd", "truncated:100") in names
    assert budget.check_command_time("compare", 10, units, names) == pytest.approx(1.0 + 4.0 + 2.0)
    names, units = budget.compare_stages([("pgd", "truncated", 800)], repeat=1)
    assert budget.check_command_time("compare", 10, units, names) == pytest.approx(1.0 + 2.0 * (10.0 + 8.0))


def test_a_row_the_file_did_not_measure_is_priced_as_the_slowest_method_on_its_backend(costs, monkeypatch):
    """A method added after the benchmark ran is not free: pgd is the slower of the two measured on
    exact (3 + 1 against 2 + 0.5 at 10 states), and on a backend with no row at all the slowest of
    any backend stands in (pgd on truncated:400, 10 + 8)."""
    _with_compare_rows(costs)
    monkeypatch.setenv(budget.ENV_TIME_LIMIT, "0")
    names, units = budget.compare_stages([("newmethod", "exact", None)], repeat=1)
    assert budget.check_command_time("compare", 10, units, names) == pytest.approx(1.0 + 3.0 + 1.0)
    names, units = budget.compare_stages([("newmethod", "structured", None)], repeat=1)
    assert budget.check_command_time("compare", 10, units, names) == pytest.approx(1.0 + 10.0 + 8.0)


def test_the_command_line_admits_the_rows_asked_for_and_refuses_the_rest(costs, capsys, monkeypatch):
    _with_compare_rows(costs)
    data = json.loads(costs.read_text())
    # Every other row of the default comparison is slow on a game of one state.
    for method in ("mcp-newton", "iterative", "exhaustive", "scipy-br"):
        for part in ("warm", "repeat"):
            data["stages"][budget.compare_row_stage(part, method, "exact")] = {
                "what": f"{method} alone",
                "n_ref": 1.0,
                "seconds": 20.0,
                "exponent": 2.0,
            }
    costs.write_text(json.dumps(data))
    code, _, err = run_cli(capsys, "compare", str(EXAMPLES / "scalar.toml"), "--backends", "exact")
    assert code == 2
    line = one_error_line(err)
    assert line.startswith("ccgame compare on a game with n = 1 would take about")
    assert "--methods and --backends choose fewer rows" in line
    code, out, _ = run_cli(
        capsys,
        "compare",
        str(EXAMPLES / "scalar.toml"),
        "--backends",
        "exact",
        "--methods",
        "mcp",
        "--repeat",
        "1",
    )
    assert code == 0 and "mcp" in out


def test_a_command_measured_whole_scales_the_work_its_options_drive(costs):
    data = json.loads(costs.read_text())
    data["stages"]["certified_solve"] = {"what": "a solve", "n_ref": 100.0, "seconds": 1.0, "exponent": 2.0}
    data["stages"]["command:plot br"] = {
        "what": "ccgame plot br as a whole process",
        "n_ref": 100.0,
        "seconds": 43.0,
        "exponent": 2.0,
    }
    costs.write_text(json.dumps(data))
    with pytest.raises(ProblemSizeError) as err:
        budget.check_command_time("plot br", 100, advice="--points draws fewer opponent values")
    assert "--points draws fewer opponent values, or set CCGAME_TIME_LIMIT" in str(err.value)
    # Its stages (saddle point 2 s, one solve 1 s) are the floor; a quarter of the rest is 10 s.
    assert budget.check_command_time("plot br", 100, share=0.25) == pytest.approx(3.0 + 40.0 * 0.25)
    assert budget.check_command_time("plot br", 100, share=0.0) == pytest.approx(3.0)


@pytest.mark.parametrize(
    ("command", "flags", "small"),
    [
        ("solve", ["--policy", "threshold"], ["--paths", "40", "--steps", "200"]),
        (
            "eval",
            ["--policy", "threshold", "--delta1", "1", "--delta2", "1"],
            ["--paths", "10", "--steps", "2000"],
        ),
    ],
)
def test_a_threshold_monte_carlo_is_priced_by_its_own_line_and_its_paths_and_steps(
    costs, capsys, command, flags, small
):
    """A threshold solve or evaluation measured at 60 s on one state is refused at its defaults, in
    one line that names the Monte Carlo's options; a hundredth of the paths x steps is admitted."""
    data = json.loads(costs.read_text())
    data["stages"][f"command:{command} threshold"] = {
        "what": f"ccgame {command} threshold as a whole process",
        "n_ref": 1.0,
        "seconds": 60.0,
        "exponent": 2.0,
    }
    costs.write_text(json.dumps(data))
    game = str(EXAMPLES / "scalar.toml")
    code, _, err = run_cli(capsys, command, game, *flags)
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(
        f"ccgame {command} with a threshold player on a game with n = 1 would take about 60"
    )
    assert "--paths and --steps choose less Monte Carlo work" in line
    code, out, _ = run_cli(capsys, command, game, *flags, *small, "--seed", "1")
    assert code in (0, 1) and "threshold" in out
