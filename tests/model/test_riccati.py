"""Saddle-point controllers: the GARE solution against the paper's closed forms and an
independent Hamiltonian (Schur) solve, and the refusal of games without a saddle point."""

from __future__ import annotations

import numpy as np
import pytest

from model import Game, GameError, saddle_point
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference

#: GARE residual relative to max(1, |P|^2): rounding of a few products of O(|P|) matrices.
RES_TOL = 1e-10
#: Agreement of the package's P (and what is built from it) with the Hamiltonian solve.
P_RTOL = 1e-9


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
    np.testing.assert_allclose(
        s.Lambda2, s.P @ game.B2 @ np.linalg.solve(game.R2, game.B2.T) @ s.P, atol=1e-12
    )
    Pinv = np.linalg.inv(s.P)
    np.testing.assert_allclose(s.A_tilde, game.A - Pinv @ s.Lambda1 + Pinv @ s.Lambda2, atol=1e-10)


@pytest.mark.parametrize("seed", range(6))
def test_saddle_point_matches_the_hamiltonian_stable_subspace(seed):
    game = random_game(seed)
    s, ref = saddle_point(game), reference(game)
    scale = np.abs(ref.P).max()
    np.testing.assert_allclose(s.P, ref.P, rtol=P_RTOL, atol=P_RTOL * scale)
    for name in ("Lambda1", "Lambda2", "K1", "K2", "A_tilde"):
        want = getattr(ref, name)
        np.testing.assert_allclose(
            getattr(s, name), want, rtol=P_RTOL, atol=P_RTOL * max(1.0, np.abs(want).max()), err_msg=name
        )
    np.testing.assert_allclose(s.J_star, ref.J_star, rtol=P_RTOL)


def test_no_saddle_point_is_a_clear_error():
    # R2 = 0.01: player 2's control is so cheap that the zero-sum game has no value.
    game = Game(**scalar_kwargs(R2=0.01))
    with pytest.raises(GameError, match="zero-sum game has no saddle point with these weights"):
        saddle_point(game)


def test_singular_P_is_a_clear_error():
    # Q = 0 on a stable system: the GARE solution is P = 0, and P^-1 is needed.
    game = Game(**scalar_kwargs(A=-1.0, Q=0.0))
    with pytest.raises(GameError, match=r"P is singular.*\(A, Q\^1/2\) must be observable"):
        saddle_point(game)


@pytest.fixture
def sign_function_first(monkeypatch):
    """Every game is large: the sign function of the Hamiltonian is the only GARE solver."""
    from model import riccati
    from model.cache import CACHE

    monkeypatch.setattr(riccati, "SIGN_MIN_N", 1)
    monkeypatch.setattr(riccati, "QZ_MAX_N", 0)
    monkeypatch.setenv("CCGAME_NO_CACHE", "1")
    CACHE.clear()
    yield
    CACHE.clear()


@pytest.mark.parametrize("seed", range(6))
def test_sign_function_solve_matches_the_hamiltonian_stable_subspace(seed, sign_function_first):
    game = random_game(seed)
    s, ref = saddle_point(game), reference(game)
    scale = np.abs(ref.P).max()
    np.testing.assert_allclose(s.P, ref.P, rtol=P_RTOL, atol=P_RTOL * scale)
    assert np.linalg.norm(gare_residual(game, s.P)) <= RES_TOL * max(1.0, np.linalg.norm(s.P) ** 2)


def test_sign_function_solve_of_the_scalar_and_extreme_scales(sign_function_first):
    np.testing.assert_allclose(saddle_point(Game(**scalar_kwargs())).P, [[3 + np.sqrt(17)]], rtol=1e-12)
    # Q = 4e150, R1 = 1e-150: the scaled problem has coefficients of order one.
    big = saddle_point(Game(**scalar_kwargs(Q=4e150, R1=1e-150, R2=0.5e-150, B2=0.5)))
    # The scalar GARE 2AP + Q - S P^2 = 0 with S = B1^2/R1 - B2^2/R2 = 0.5e150.
    S, Q = 0.5e150, 4e150
    np.testing.assert_allclose(big.P, [[(3.0 + np.sqrt(9.0 + 4.0 * S * Q)) / (2.0 * S)]], rtol=1e-12)


def test_sign_function_refuses_a_game_without_saddle_point(sign_function_first):
    with pytest.raises(GameError, match="zero-sum game has no saddle point with these weights"):
        saddle_point(Game(**scalar_kwargs(R2=0.01)))
