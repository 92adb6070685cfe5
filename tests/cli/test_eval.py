"""``ccgame eval``: costs, rho and Sigma_inf at one point, against the reference."""

from __future__ import annotations

import json

import numpy as np
import pytest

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
    # The pair as every policy class writes it.
    assert d["policy1"] == {"kind": "bernoulli", "p": 0.5} and d["policy2"] == {"kind": "bernoulli", "p": 0.6}
    assert (d["rate1"], d["rate2"]) == pytest.approx((0.5, 0.4))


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


def test_a_pair_with_a_periodic_player_is_evaluated_exactly(capsys):
    """The exact periodic costs, in text and JSON, against the recursion iterated on the reference's matrices."""
    from model import load_game
    from model.policies import Periodic

    code, out, _ = run_cli(
        capsys,
        "eval",
        SCALAR,
        "--policy",
        "periodic",
        "--period1",
        "3",
        "--period2",
        "2",
        "--offset2",
        "1",
        "--json",
    )
    d = json.loads(out)
    assert (
        code == 0
        and d["L"] == 6
        and d["admissible"]
        and d["policy2"] == {"kind": "periodic", "period": 2, "offset": 1}
    )
    game = load_game(SCALAR)
    ref = reference(game)
    sigmas = ref.periodic_covariances(Periodic(3), Periodic(2, 1), 6)
    E = ref.J_tilde_star + np.mean([np.sum(ref.Lambda_tilde * S) for S in sigmas])
    np.testing.assert_allclose(d["J1"], E + 25.0 / 3 + 17.0 / 2, rtol=1e-10)
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--policy1", "periodic", "--period1", "3", "--q", "0.5")
    assert code == 0 and "player 1: periodic(3)   player 2: Bernoulli(p=0.5)" in out


def test_a_periodic_pair_outside_the_admissible_set_exits_1(capsys):
    code, out, _ = run_cli(capsys, "eval", SCALAR, "--policy1", "periodic", "--period1", "50", "--q", "0.999")
    assert code == 1 and "NOT ADMISSIBLE" in out


def test_rho_that_does_not_converge_in_its_share_of_the_limit_is_printed_as_a_proved_bound(
    capsys, monkeypatch, tmp_path
):
    from nash.cli import evaluate
    from tests.helpers import formation_game

    path = tmp_path / "ring10.toml"
    path.write_text(formation_game(10).to_toml())
    monkeypatch.setattr(evaluate, "RHO_SHARE", 0.0)  # no time for ρ at all
    # Points no other test asks ρ at: a ρ already known is returned at once, deadline or not.
    code, out, _ = run_cli(capsys, "eval", str(path), "--p", "0.55", "--q", "0.65")
    assert code == 0
    assert "rho(p, q) <= " in out and "note: rho did not converge within 0 s (0 of the time limit)" in out
    assert "J1 = " in out
    code, out, _ = run_cli(capsys, "eval", str(path), "--p", "0.45", "--q", "0.65", "--json")
    d = json.loads(out)
    assert code == 0 and d["rho"] is None and d["rho_upper"] > 0.45 and d["admissible"] is True
    assert d["rho_converged"] is False
