"""The ``ccgame`` entry point: argument parsing and the exit statuses common to every command
(0 answered, 1 no answer, 2 bad input, 3 internal error, 130 interrupted)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

import ccgame
from nash.cli import COMMANDS, build_parser, main
from nash.cli import check as check_command
from tests.helpers import ROOT, SCALAR, one_error_line, run_cli

COMMAND_NAMES = (
    "check",
    "eval",
    "solve",
    "br",
    "gradient",
    "compare",
    "simulate",
    "sweep",
    "plot",
    "analyse",
    "design",
    "cache",
)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", SCALAR, "--p", "1.5", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "nan", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--sigma", "dense"], "sigma"),
        (
            ["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--truncation", "0", "--sigma", "truncated"],
            "truncation",
        ),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--truncation", "10"], "--truncation applies only"),
        (["check", "does-not-exist.toml"], "does not exist"),
        (["frobnicate"], "invalid choice"),
        ([], "the following arguments are required: command"),
        (
            ["eval", SCALAR, "--p", "0.5"],
            re.escape("player 2 is bernoulli (--policy2 or --policy): give --q"),
        ),
        (
            ["eval", SCALAR, "--policy", "periodic", "--period1", "3"],
            re.escape("player 2 is periodic (--policy2 or --policy): give --period2"),
        ),
        (
            ["eval", SCALAR, "--policy1", "periodic", "--p", "0.5", "--q", "0.5"],
            "--p applies to a Bernoulli player 1",
        ),
        (
            ["eval", SCALAR, "--period1", "3", "--p", "0.5", "--q", "0.5"],
            "--period1 applies to a periodic player 1",
        ),
        (
            ["eval", SCALAR, "--policy", "periodic", "--period1", "3", "--offset1", "3", "--period2", "2"],
            re.escape(r"offset must be an integer in [0, 3) for period 3, got 3"),
        ),
        (
            ["eval", SCALAR, "--policy", "periodic", "--period1", "0", "--period2", "2"],
            "--period1 must be an integer >= 1",
        ),
        (
            ["eval", SCALAR, "--policy", "random", "--p", "0.5", "--q", "0.5"],
            r"--policy must be one of \['bernoulli', 'periodic', 'threshold'\], got 'random'",
        ),
        (
            ["eval", SCALAR, "--policy", "periodic", "--period1", "3", "--period2", "2", "--sigma", "exact"],
            "--sigma and --truncation choose how Sigma_inf of a Bernoulli pair",
        ),
        (
            ["solve", SCALAR, "--runs"],
            "--runs adds every start's run to the JSON output: give --json with it",
        ),
        (["analyse", "no-equilibrium", SCALAR, "--grid", "9"], "--grid applies only to analyse efficiency"),
        (
            ["analyse", "efficiency", SCALAR, "--points", "9", "--mixed-grids", "5"],
            "--points, --mixed-grids apply only to analyse no-equilibrium",
        ),
        (
            ["sweep", SCALAR, "--param", "lambda11=1,2", "--out", "x.csv", "--resume", "--overwrite"],
            "--overwrite: not allowed with argument --resume",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert re.search(message, one_error_line(err))


def test_a_negative_number_is_a_range_error_not_a_missing_argument(capsys):
    code, _, err = run_cli(capsys, "eval", SCALAR, "--p", "-1e-3", "--q", "0.5")
    line = one_error_line(err)
    assert code == 2 and "--p must be a number in [0, 1]" in line and "expected one argument" not in line


def test_help_lists_every_command_and_exits_0(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert [c.__name__.rsplit(".", 1)[-1] for c in COMMANDS] == [
        "check",
        "evaluate",
        "solve",
        "br",
        "gradient",
        "compare",
        "simulate",
        "sweep",
        "plot",
        "analyse",
        "design",
        "cache",
    ]
    commands = out.index("{")  # the list of commands (``--no-cache`` comes before it)
    positions = [out.index(name, commands) for name in COMMAND_NAMES]
    assert positions == sorted(positions)


def test_an_internal_error_is_one_line_and_exit_3(capsys, monkeypatch):
    def broken(args):
        raise RuntimeError("something\nwent wrong")

    monkeypatch.setattr(check_command, "run", broken)
    code, out, err = run_cli(capsys, "check", SCALAR)
    line = one_error_line(err)
    assert code == 3 and out == ""
    assert (
        "internal error in check" in line
        and "a bug in ccgame" in line
        and "RuntimeError: something went wrong" in line
    )


def test_an_interrupt_exits_130(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(check_command, "run", interrupted)
    code, _, err = run_cli(capsys, "check", SCALAR)
    assert code == 130 and "interrupted" in one_error_line(err)


def test_main_reads_sys_argv_without_arguments(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["ccgame", "check", SCALAR, "--json"])
    assert main() == 0
    assert '"gare_stabilising": true' in capsys.readouterr().out


#: Libraries that the parser, its help and its refusals must not load.
HEAVY = ("casadi", "numpy", "scipy", "control", "matplotlib")


def _heavy_modules_after(argv: list[str]) -> tuple[int, list[str]]:
    """Run ``main(argv)`` in a fresh interpreter: its exit status and the heavy libraries it loaded."""
    probe = (
        "import json, sys\n"
        "from nash.cli.main import main\n"
        "try:\n    code = main(sys.argv[1:])\nexcept SystemExit as exc:\n    code = exc.code\n"
        f"heavy = sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))\n"
        "print(json.dumps([code, heavy]), file=sys.stderr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe, *argv],
        check=False,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    code, heavy = json.loads(out.stderr.strip().splitlines()[-1])
    return code, heavy


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["--version"],
        *[[name, "--help"] for name in COMMAND_NAMES],
        ["solve", "x.toml", "--starts", "0"],
        ["solve", SCALAR, "--method", "simplex"],
        ["eval", SCALAR, "--p", "2", "--q", "0.5"],
        ["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--sigma", "dense"],
        ["solve", SCALAR, "--runs"],
        ["analyse", "no-equilibrium", SCALAR, "--grid", "9"],
        ["cache", "info"],
    ],
    ids=" ".join,
)
def test_help_and_refused_arguments_import_no_numerical_library(argv):
    code, heavy = _heavy_modules_after(argv)
    assert code in (0, 2) and heavy == []


def test_the_parser_is_complete():
    # Every command with all its arguments, as the generated reference pages need it.
    ap = build_parser()
    commands = next(a for a in ap._actions if a.dest == "command").choices
    assert list(commands) == list(COMMAND_NAMES)
    assert {"--method", "--sigma", "--truncation", "--starts", "--seed", "--screen", "--runs", "--json"} <= {
        opt for action in commands["solve"]._actions for opt in action.option_strings
    }


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out == f"ccgame {ccgame.__version__}\n"


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly_with_status_0():
    # The reader is gone before the command writes: every write fails with EPIPE.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        out = subprocess.run(
            [sys.executable, "-m", "ccgame", "check", SCALAR],
            check=False,
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            timeout=300,
        )
    finally:
        os.close(write_end)
    assert out.returncode == 0 and out.stderr == ""


@pytest.mark.slow
def test_a_reader_that_stops_early_ends_the_command_quietly():
    pipeline = f"set -o pipefail; {sys.executable} -m ccgame check {SCALAR} | head -2"
    out = subprocess.run(
        ["bash", "-c", pipeline], check=False, capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert out.returncode == 0 and out.stderr == ""
    assert out.stdout.splitlines()[0] == f"game: {SCALAR}  (n = 1, m1 = 1, m2 = 1, h = 0.01)"


_BROKEN_ELSEWHERE = """
import sys
import nash.cli.check as command
from nash.cli import main

def run(args):
    raise BrokenPipeError(32, "Broken pipe (a worker's pipe)")

command.run = run
sys.exit(main(["check", sys.argv[1]]))
"""


def test_a_broken_pipe_that_is_not_stdout_is_a_bug_not_a_reader_leaving(tmp_path):
    """stdout is a file that is still open: the BrokenPipeError came from elsewhere, so it is reported (exit 3)."""
    with open(tmp_path / "out.txt", "w") as out:
        proc = subprocess.run(
            [sys.executable, "-c", _BROKEN_ELSEWHERE, SCALAR],
            check=False,
            stdout=out,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            timeout=300,
        )
    assert (
        proc.returncode == 3 and "internal error in check" in proc.stderr and "BrokenPipeError" in proc.stderr
    )
