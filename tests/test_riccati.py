"""Saddle-point controllers (GARE) and the well-posedness report."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_game, scalar_kwargs

from model import Game, GameError, saddle_point, well_posedness

RES_TOL = 1e-10


def gare_residual(game, P):
    S = game.B1 @ np.linalg.inv(game.R1) @ game.B1.T - game.B2 @ np.linalg.inv(game.R2) @ game.B2.T
    return game.A.T @ P + P @ game.A + game.Q - P @ S @ P


def test_scalar_P_is_three_plus_sqrt17(scalar_game):
    s = saddle_point(scalar_game)
    np.testing.assert_allclose(s.P, [[3 + np.sqrt(17)]], rtol=1e-12)
    np.testing.assert_allclose(s.J_star, 16 * (3 + np.sqrt(17)), rtol=1e-12)


def test_pursuit_evasion_P_is_identity_over_sqrt2(pe_game):
    s = saddle_point(pe_game)
    np.testing.assert_allclose(s.P, np.eye(2) / np.sqrt(2), atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_gare_residual_vanishes_and_closed_loop_is_stable(seed):
    game = random_game(seed)
    s = saddle_point(game)
    res = gare_residual(game, s.P)
    assert np.linalg.norm(res) <= RES_TOL * max(1.0, np.linalg.norm(s.P) ** 2)
    assert np.all(np.linalg.eigvalsh(s.P) >= -1e-12)
    assert np.max(np.linalg.eigvals(s.A_tilde).real) < 0
    np.testing.assert_allclose(s.K1, np.linalg.solve(game.R1, game.B1.T @ s.P))
    np.testing.assert_allclose(s.Lambda2, s.P @ game.B2 @ np.linalg.solve(game.R2, game.B2.T) @ s.P, atol=1e-12)
    Pinv = np.linalg.inv(s.P)
    np.testing.assert_allclose(s.A_tilde, game.A - Pinv @ s.Lambda1 + Pinv @ s.Lambda2, atol=1e-10)


def test_no_saddle_point_is_a_clear_error():
    # R2 = 0.01: player 2's control is so cheap that the zero-sum game has no value.
    game = Game(**scalar_kwargs(R2=0.01))
    with pytest.raises(GameError, match="zero-sum game has no saddle point with these weights"):
        saddle_point(game)
    with pytest.raises(GameError, match="no saddle point"):
        well_posedness(game)


def test_report_on_scalar_example(scalar_game):
    r = well_posedness(scalar_game)
    names = [c.name for c in r.checks]
    assert names == ["stabilisable_A_B1", "observable_A_Qhalf", "gare_residual", "gare_psd",
                     "gare_stabilising", "P_invertible", "thm2_hypothesis", "A_tilde_hurwitz"]
    assert r.ok
    assert not r["thm2_hypothesis"].passed and r["thm2_hypothesis"].severity == "warning"
    # The roots of 0.5 X^2 + 3 X + 4 = 0 are -2 and -4: no X >= 0.
    assert "[-2]" in r["thm2_hypothesis"].detail and "[-4]" in r["thm2_hypothesis"].detail
    d = r.to_dict()
    assert d["checks"]["thm2_hypothesis"] is False and d["warnings"] == ["thm2_hypothesis"]


def test_report_on_pursuit_evasion_fails_thm2_only(pe_game):
    r = well_posedness(pe_game)
    failed = [c.name for c in r.checks if not c.passed]
    assert failed == ["thm2_hypothesis"]  # I + 2 X^2 = 0 has no real solution


def test_thm2_hypothesis_passes_when_a_psd_solution_exists():
    # A = -2, S = B2 R2^-1 B2' = 0.5, Q = 1: 0.5 X^2 - 4 X + 1 = 0 has roots 4 +- sqrt(14) > 0.
    game = Game(**scalar_kwargs(A=-2.0, Q=1.0, B2=0.5, R2=0.5))
    r = well_posedness(game)
    assert r["thm2_hypothesis"].passed


def test_unobservable_Q_is_reported():
    # Q = 0 on a stable system: the GARE solution is P = 0, which is singular.
    game = Game(**scalar_kwargs(A=-1.0, Q=0.0))
    with pytest.raises(GameError, match="singular"):
        saddle_point(game)


def test_unstabilisable_mode_is_reported():
    # The second mode (eigenvalue 0.5) is reachable only by player 2, and Q sees it.
    game = Game(A=np.diag([-1.0, 0.5]), B1=[[1.0], [0.0]], B2=[[0.0], [0.2]], G=np.eye(2),
                Q=np.eye(2), R1=1.0, R2=1.0, lambda11=1.0, lambda12=0.0, lambda21=0.0,
                lambda22=1.0, h=0.01)
    try:
        r = well_posedness(game)
    except GameError:
        return  # no stabilising GARE solution at all: also a correct refusal
    assert not r["stabilisable_A_B1"].passed and not r.ok
