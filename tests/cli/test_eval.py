"""``ccgame eval``: costs, rho and Sigma_inf at one point, against the reference."""

from __future__ import annotations

import json

import numpy as np

from tests.helpers import SCALAR, one_error_line, run_cli
from tests.reference import reference

#: Graph against the reference's dense Kronecker solve: rounding only.
EVAL_RTOL = 1e-10


def test_eval_json_matches_the_reference(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--p", "0.5", "--q", "0.6", "--json")
    assert code == 0
    d = json.loads(out)
    ref = reference(scalar_game)
    np.testing.assert_allclose([d["J1"], d["J2"]], ref.costs(0.5, 0.6), rtol=EVAL_RTOL)
    np.testing.assert_allclose(d["Sigma"], ref.Sigma(0.5, 0.6), rtol=EVAL_RTOL)
    np.testing.assert_allclose(d["rho"], ref.rho(0.5, 0.6), rtol=1e-9)
    np.testing.assert_allclose(d["J_tilde_star"], ref.J_tilde_star, rtol=EVAL_RTOL)
    assert d["admissible"] is True and d["truncation_bound"] is None and d["sigma"] == "exact-symbolic"


def test_eval_backends_agree_within_reported_bound(capsys, scalar_game):
    _, out_t, _ = run_cli(
        capsys,
        "eval",
        SCALAR,
        "--p",
        "0.5",
        "--q",
        "0.6",
        "--sigma",
        "truncated",
        "--truncation",
        "30",
        "--json",
    )
    t = json.loads(out_t)
    ref = reference(scalar_game)
    err = np.linalg.norm(ref.Sigma(0.5, 0.6) - np.array(t["Sigma"]))
    assert t["truncation"] == 30 and 0 < err <= t["truncation_bound"]
    # The costs differ by tr(Λ̃ ΔΣ), so by at most ‖Λ̃‖_F times the same bound.
    lam = np.linalg.norm(ref.Lambda_tilde)
    assert abs(ref.costs(0.5, 0.6)[0] - t["J1"]) <= lam * t["truncation_bound"] * (1 + 1e-9) + 1e-12


def test_eval_outside_admissible_set_is_flagged(capsys, scalar_game):
    assert reference(scalar_game).rho(0.97, 0.5) >= 1
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--p", "0.97", "--q", "0.5", "--json")
    d = json.loads(out)
    assert code == 1 and d["admissible"] is False and d["rho"] >= 1
    assert d["J1"] is None and d["Sigma"] is None


def test_eval_outside_admissible_set_says_so_in_text(capsys):
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--p", "0.97", "--q", "0.5")
    assert code == 1 and "NOT ADMISSIBLE" in out and "J1 =" not in out


def test_eval_human_readable(capsys):
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--p", "0.4", "--q", "0.5")
    assert code == 0 and "J1 =" in out and "rho(p, q)" in out and "Sigma_inf:" in out


def test_file_that_is_not_toml(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[system\nA = 1")
    code, _, err = run_cli(capsys, "eval", str(bad), "--p", "0.5", "--q", "0.5")
    assert code == 2 and "TOML" in one_error_line(err)
