"""``ccgame gradient``: every derivative source, expressions, C code, and bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from nash.gradient import SOURCES
from tests.helpers import EXAMPLES, SCALAR, one_error_line, run_cli
from tests.reference import reference

#: Sources against each other, as in tests/nash/test_gradient.py.
EXACT_TOL = 1e-10
FD_GRAD_TOL = 1e-7


def test_cli_json_has_every_source_and_they_agree(capsys):
    code, out, err = run_cli(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--json")
    assert code == 0, err
    d = json.loads(out)
    for name in SOURCES:
        assert set(d[name]) == {"dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq"}
        assert set(d["hessian"][name]) == {"J1", "J2"}
    for key in ("p", "q", "rho", "t_p", "fd_step", "max_discrepancy", "discrepancy", "graph"):
        assert key in d
    assert d["p"] == 0.3 and d["q"] == 0.6 and d["t_p"] == 400
    assert d["max_discrepancy"] <= FD_GRAD_TOL
    np.testing.assert_allclose(d["ad"]["dJ1_dp"], d["sylvester"]["dJ1_dp"], rtol=EXACT_TOL)


def test_cli_json_derivatives_are_the_games(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--json")
    assert code == 0
    d = json.loads(out)
    G = reference(scalar_game).gradients(0.3, 0.6)
    want = dict(zip(("dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq"), G.ravel()))
    for k, v in want.items():
        np.testing.assert_allclose(d["ad"][k], v, rtol=EXACT_TOL)
        np.testing.assert_allclose(d["fd"][k], v, rtol=FD_GRAD_TOL)


def test_cli_human_readable_table(capsys):
    code, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--truncation", "50")
    assert code == 0
    assert "dJ1_dp" in out and "sylvester" in out and "truncated(t_p=50)" in out and "max" in out


def test_cli_expr_prints_expressions_and_says_which_t_p(capsys):
    code, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--expr")
    assert code == 0
    assert "J1, exact backend:" in out and "truncated backend at t_p = 3" in out
    assert "printed at t_p = 3" in out
    code, out, _ = run_cli(
        capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--expr", "--truncation", "2"
    )
    assert code == 0 and "truncated backend at t_p = 2" in out and "printed at" not in out


def test_cli_codegen_writes_files(capsys, tmp_path):
    target = tmp_path / "gen"
    code, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--codegen", str(target))
    assert code == 0
    assert (target / "ccgame_costs.c").is_file() and (target / "ccgame_costs.h").is_file()
    assert str(target / "ccgame_costs.c") in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--p", "1.5", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["--p", "0.3", "--q", "0.6", "--fd-step", "-1"], "--fd-step"),
        (["--p", "0.3", "--q", "0.6", "--codegen", "{tmp}/a_file/sub"], "cannot write C code to"),
        (["--p", "0.3", "--q", "0.6", "--expr", "--codegen", "{tmp}/a_file"], "not a directory"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(capsys, tmp_path, args, message):
    (tmp_path / "a_file").write_text("x")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code, out, err = run_cli(capsys, "gradient", SCALAR, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert re.search(message, lines[0]) and "Traceback" not in err
    assert out == ""


def test_cli_outside_the_admissible_set_exits_1_and_says_so(capsys, scalar_game):
    assert reference(scalar_game).rho(0.97, 0.5) >= 1
    code, out, err = run_cli(capsys, "gradient", SCALAR, "--p", "0.97", "--q", "0.5")
    assert code == 1 and err == "" and "NOT ADMISSIBLE" in out and "outside the admissible set" in out
    code, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.97", "--q", "0.5", "--json")
    d = json.loads(out)
    assert code == 1 and d["admissible"] is False and d["rho"] >= 1


@pytest.mark.slow
def test_cli_on_a_game_above_the_exact_size_runs_the_sources_that_fit(capsys):
    game = str(EXAMPLES / "formation_30.toml")
    code, out, err = run_cli(capsys, "gradient", game, "--p", "0.5", "--q", "0.6")
    assert code == 0, err
    assert "structured [structured]" in out and "structured values" in out
    for source in ("ad", "truncated", "sylvester"):
        assert re.search(rf"^\s+{source}\s+not run: n = 30 is too large", out, re.MULTILINE), source
    assert "graph sizes" not in out


@pytest.mark.parametrize("flag", [["--expr"], ["--codegen", "cg"]])
def test_cli_expr_and_codegen_on_a_game_too_large_for_the_symbolic_solve_refuse_at_once(
    capsys, tmp_path, flag
):
    """Both need the symbolic exact solve's SX graph (n <= 4): n = 8 fits every other source, and the
    refusal must come before the inspection runs and name that graph, not a --sigma the command lacks."""
    from tests.helpers import formation_game, write_game

    path = write_game(tmp_path, formation_game(8))
    args = [a if a != "cg" else str(tmp_path / "cg") for a in flag]
    code, out, err = run_cli(capsys, "gradient", path, "--p", "0.4", "--q", "0.7", *args)
    assert code == 2 and out == ""
    line = one_error_line(err)
    assert f"{flag[0]} needs the symbolic (SX) graph of the exact solve" in line and "n = 8" in line
    assert "would serve" not in line
    assert not (tmp_path / "cg").exists()
