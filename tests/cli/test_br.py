"""``ccgame br``: one best response, against the reference's brute force; exit 1 without one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers import SCALAR, one_error_line, random_game, run_cli, write_game
from tests.reference import reference


@pytest.mark.parametrize("player, against", [(1, 0.6), (2, 0.4)])
def test_cli_br_json_matches_the_reference(capsys, scalar_game, player, against):
    code, out, _ = run_cli(capsys, "br", SCALAR, "--player", str(player), "--against", str(against), "--json")
    d = json.loads(out)
    assert code == 0 and d["success"] is True and d["player"] == player
    want = reference(scalar_game).best_response(player, against)
    np.testing.assert_allclose(d["x"], want.x, atol=1e-8)
    np.testing.assert_allclose(d["J"], want.f if player == 1 else -want.f, rtol=1e-12)


def test_cli_br_human_readable(capsys):
    code, out, _ = run_cli(capsys, "br", SCALAR, "--player", "2", "--against", "0.4", "--method", "pgd")
    assert code == 0 and "best response q =" in out and "method: pgd" in out


def test_cli_br_without_best_response_exits_1(capsys, tmp_path):
    """random_game(8): against p = 1 player 2's J2 grows without bound towards the edge of D."""
    game = random_game(8)
    assert reference(game).best_response(2, 1.0).at_edge
    path = write_game(tmp_path, game)
    code, out, err = run_cli(capsys, "br", path, "--player", "2", "--against", "1")
    assert code == 1 and err == "" and "NO BEST RESPONSE" in out and "keeps improving" in out
    code, out, _ = run_cli(capsys, "br", path, "--player", "2", "--against", "1", "--json")
    d = json.loads(out)
    assert code == 1 and d["success"] is False and d["status"] == "no_minimiser" and d["edge"] is not None


def test_cli_br_without_admissible_point_exits_1(capsys, tmp_path):
    """random_game(3): rho >= 1 for every q against p = 0.5."""
    path = write_game(tmp_path, random_game(3))
    code, out, err = run_cli(capsys, "br", path, "--player", "2", "--against", "0.5", "--json")
    d = json.loads(out)
    assert code == 1 and err == "" and d["success"] is False and "no admissible q" in d["message"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["br", SCALAR, "--player", "3", "--against", "0.5"], "--player must be 1 or 2"),
        (["br", SCALAR, "--player", "1", "--against", "nan"], "--against must be a number"),
        (["br", SCALAR, "--player", "1", "--against", "-0.5"], "--against must be a number in [0, 1]"),
        (["br", SCALAR, "--player", "1", "--against", "0.5", "--method", "bfgs"], "--method must be one of"),
        (["br", SCALAR, "--player", "1"], "the following arguments are required: --against"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and message in one_error_line(err) and out == "", err


def test_the_paper_algorithm_takes_its_start_as_an_option_and_the_papers_backend(capsys):
    code, out, _ = run_cli(
        capsys,
        "br",
        SCALAR,
        "--player",
        "1",
        "--against",
        "0.5",
        "--method",
        "pgd",
        "--option",
        "x0=0.9",
        "--json",
    )
    d = json.loads(out)
    assert code == 0 and d["method"] == "pgd" and d["sigma"] == "truncated" and d["truncation"] == 400
    code, _, err = run_cli(
        capsys, "br", SCALAR, "--player", "1", "--against", "0.5", "--method", "pgd", "--option", "scan=41"
    )
    assert code == 2 and "method 'pgd' has no option 'scan'" in err
