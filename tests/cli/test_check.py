"""``ccgame check``: the saddle point and the well-posedness report, text and JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from model import Game
from tests.helpers import SCALAR, one_error_line, run_cli, scalar_kwargs, write_game
from tests.reference import reference


def test_check_json_reports_riccati_and_thm2_warning(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "check", SCALAR, "--json")
    assert code == 0
    d = json.loads(out)
    np.testing.assert_allclose(d["P"], [[3 + math.sqrt(17)]], rtol=1e-12)
    # J* = tr(P G G') with G = 4.
    np.testing.assert_allclose(d["J_star"], 16 * (3 + math.sqrt(17)), rtol=1e-12)
    ref = reference(scalar_game)
    np.testing.assert_allclose(d["K1"], ref.K1, rtol=1e-12)
    np.testing.assert_allclose(d["K2"], ref.K2, rtol=1e-12)
    assert d["checks"]["thm2_hypothesis"] is False
    assert d["checks"]["gare_stabilising"] is True
    assert d["ok"] is True and d["warnings"] == ["thm2_hypothesis"]
    assert "thm2_hypothesis" in d["details"]


def test_check_text_lists_every_check_and_the_verdict(capsys):
    code, out, _ = run_cli(capsys, "check", SCALAR)
    assert code == 0
    assert "P (GARE solution):" in out and "[WARN] thm2_hypothesis" in out
    assert "[pass] gare_stabilising" in out and "verdict: well posed (warnings: thm2_hypothesis)" in out


def test_check_of_a_game_that_fails_an_assumption_still_answers(capsys, tmp_path):
    """Q = 0 with A = 1.5: the report runs (P = 6) and says the game is not well posed."""
    path = write_game(tmp_path, Game(**scalar_kwargs(Q=0.0)))
    code, out, _ = run_cli(capsys, "check", path)
    assert code == 0
    assert "[FAIL] observable_A_Qhalf" in out and "verdict: NOT well posed" in out


def test_game_without_saddle_point_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(SCALAR).read_text().replace("R2 = [[0.5]]", "R2 = [[0.01]]"))
    code, out, err = run_cli(capsys, "check", str(bad))
    assert code == 2 and "no saddle point" in one_error_line(err) and out == ""
