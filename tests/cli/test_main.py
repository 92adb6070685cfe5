"""The ``ccgame`` entry point: argument parsing and the exit statuses common to every command
(0 answered, 1 no answer, 2 bad input, 3 internal error, 130 interrupted)."""

from __future__ import annotations

import re
import sys

import pytest

from nash.cli import COMMANDS, main
from nash.cli import check as check_command
from tests.helpers import SCALAR, one_error_line, run_cli

COMMAND_NAMES = ("check", "eval", "solve", "br", "gradient", "compare", "simulate", "sweep", "plot", "analyse",
                 "design")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", SCALAR, "--p", "1.5", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "nan", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--sigma", "dense"], "sigma"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--truncation", "0", "--sigma", "truncated"],
         "truncation"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--truncation", "10"], "--truncation applies only"),
        (["check", "does-not-exist.toml"], "does not exist"),
        (["frobnicate"], "invalid choice"),
        ([], "the following arguments are required: command"),
        (["eval", SCALAR, "--p", "0.5"], "the following arguments are required: --q"),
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
    assert [c.__name__.rsplit(".", 1)[-1] for c in COMMANDS] == ["check", "evaluate", "solve", "br", "gradient",
                                                                  "compare", "simulate", "sweep", "plot", "analyse",
                                                                  "design"]
    positions = [out.index(name) for name in COMMAND_NAMES]
    assert positions == sorted(positions)


def test_an_internal_error_is_one_line_and_exit_3(capsys, monkeypatch):
    def broken(args):
        raise RuntimeError("something\nwent wrong")

    monkeypatch.setattr(check_command, "run", broken)
    code, out, err = run_cli(capsys, "check", SCALAR)
    line = one_error_line(err)
    assert code == 3 and out == ""
    assert "internal error in check" in line and "a bug in ccgame" in line and "RuntimeError: something went wrong" in line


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
