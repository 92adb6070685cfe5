"""The ``check`` and ``eval`` commands, run in-process through ``nash.cli.main``."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from model import discretize, load_game
from nash.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCALAR = str(EXAMPLES / "scalar.toml")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_check_json_reports_riccati_and_thm2_warning(capsys):
    code, out, _ = run(capsys, "check", SCALAR, "--json")
    assert code == 0
    d = json.loads(out)
    np.testing.assert_allclose(d["P"], [[3 + math.sqrt(17)]], rtol=1e-12)
    # J* = tr(P G G') with G = 4.
    np.testing.assert_allclose(d["J_star"], 16 * (3 + math.sqrt(17)), rtol=1e-12)
    assert d["checks"]["thm2_hypothesis"] is False
    assert d["checks"]["gare_stabilising"] is True
    assert "thm2_hypothesis" in d["details"]


def test_eval_backends_agree_within_reported_bound(capsys):
    _, out_e, _ = run(capsys, "eval", SCALAR, "--p", "0.5", "--q", "0.6", "--json")
    _, out_t, _ = run(capsys, "eval", SCALAR, "--p", "0.5", "--q", "0.6", "--sigma", "truncated",
                      "--truncation", "30", "--json")
    e, t = json.loads(out_e), json.loads(out_t)
    assert e["truncation_bound"] is None and e["admissible"] is True
    err = np.linalg.norm(np.array(e["Sigma"]) - np.array(t["Sigma"]))
    assert 0 < err <= t["truncation_bound"]
    # The costs differ by tr(Λ̃ ΔΣ), so by at most ‖Λ̃‖_F times the same bound.
    lam = np.linalg.norm(discretize(load_game(SCALAR)).Lambda_tilde)
    assert abs(e["J1"] - t["J1"]) <= lam * t["truncation_bound"] * (1 + 1e-9) + 1e-12


def test_eval_outside_admissible_set_is_flagged(capsys):
    code, out, _ = run(capsys, "eval", SCALAR, "--p", "0.97", "--q", "0.5", "--json")
    d = json.loads(out)
    assert code == 1 and d["admissible"] is False and d["rho"] >= 1
    assert d["J1"] is None and d["Sigma"] is None


def test_eval_human_readable(capsys):
    code, out, _ = run(capsys, "eval", SCALAR, "--p", "0.4", "--q", "0.5")
    assert code == 0 and "J1 =" in out and "rho(p, q)" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", SCALAR, "--p", "1.5", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "nan", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--sigma", "dense"], "sigma"),
        (["eval", SCALAR, "--p", "0.5", "--q", "0.5", "--truncation", "0", "--sigma", "truncated"],
         "truncation"),
        (["check", "does-not-exist.toml"], "does not exist"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, _out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert re.search(message, lines[0]), lines[0]


def test_game_without_saddle_point_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(SCALAR).read_text().replace("R2 = [[0.5]]", "R2 = [[0.01]]"))
    code, _, err = run(capsys, "check", str(bad))
    assert code == 2 and "no saddle point" in err and len(err.strip().splitlines()) == 1


def test_file_that_is_not_toml(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[system\nA = 1")
    code, _, err = run(capsys, "eval", str(bad), "--p", "0.5", "--q", "0.5")
    assert code == 2 and "TOML" in err and len(err.strip().splitlines()) == 1
