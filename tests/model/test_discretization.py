"""The discretised error model against the independent reference: its own GARE solve,
expm for Φ and adaptive quadrature for W, Λ̄(h) and φ(h) (no Van Loan blocks)."""

from __future__ import annotations

import numpy as np
import pytest

from model import Game, discretize
from model.discretization import error_drift
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference

#: Van Loan blocks and quadrature agree to rounding (measured <= 1e-15 at h = 0.01,
#: 2e-13 at h = 20, where Φ holds e^{30}); this leaves four orders of magnitude.
QUAD_RTOL = 1e-9


def _game(which, games):
    if which == "random, h = 0.2":
        return random_game(11, n=2).replace(h=0.2)  # a longer step makes the integrals less trivial
    if which == "scalar, h = 5":
        return games["scalar"].replace(h=5.0)  # long step: e^{Āh} has entries of e^{7.5}
    return games[which]


CASES = ["scalar", "pe", "n3", "random, h = 0.2", "scalar, h = 5"]


@pytest.mark.parametrize("which", CASES)
def test_error_drift_matches_the_reference(which, games):
    game = _game(which, games)
    ref = reference(game)
    A_bar, G_bar, Lam = error_drift(game)
    for got, want in ((A_bar, ref.A_bar), (G_bar, ref.G_bar), (Lam, ref.Lambda)):
        np.testing.assert_allclose(got, want, rtol=QUAD_RTOL, atol=QUAD_RTOL * np.abs(want).max())


@pytest.mark.parametrize("which", CASES)
def test_van_loan_matches_quadrature(which, games):
    game = _game(which, games)
    em, ref = discretize(game), reference(game)
    for name in ("Phi", "W", "Lambda_bar", "Lambda_tilde"):
        want = getattr(ref, name)
        np.testing.assert_allclose(
            getattr(em, name), want, rtol=QUAD_RTOL, atol=QUAD_RTOL * np.abs(want).max(), err_msg=name
        )
    np.testing.assert_allclose(em.phi, ref.phi, rtol=QUAD_RTOL)
    np.testing.assert_allclose(em.phi_over_h, ref.phi_over_h, rtol=QUAD_RTOL)
    np.testing.assert_allclose(em.J_star, ref.J_star, rtol=QUAD_RTOL)
    np.testing.assert_allclose(em.J_tilde_star, ref.J_tilde_star, rtol=QUAD_RTOL)


def test_W_is_a_covariance(games):
    for game in games.values():
        em = discretize(game)
        np.testing.assert_allclose(em.W, em.W.T, rtol=0, atol=0)
        assert np.linalg.eigvalsh(em.W).min() >= -1e-12 * np.abs(em.W).max()


def test_blocks_are_the_papers_G_tilde(scalar_game):
    em = discretize(scalar_game)
    n = em.n
    assert em.W11.shape == (n, n)
    np.testing.assert_array_equal(em.W11, em.W[:n, :n])
    np.testing.assert_array_equal(em.W12, em.W[:n, n:])
    np.testing.assert_array_equal(em.W22, em.W[n:, n:])
    np.testing.assert_array_equal(em.Phi_block(2, 1), em.Phi[n:, :n])


def test_limits_as_h_goes_to_zero():
    # The paper: phi(h)/h -> 0 and Lambda_bar(h)/h -> Lambda.
    game = Game(**scalar_kwargs(h=1e-6))
    em = discretize(game)
    Lam = reference(game).Lambda
    np.testing.assert_allclose(em.Lambda_tilde, Lam, atol=1e-5 * np.abs(Lam).max())
    assert abs(em.phi_over_h) < 1e-3


def test_euler_option_is_the_first_order_model(scalar_game):
    game = scalar_game.replace(discretization="euler")
    em, ref = discretize(game), reference(game)
    assert em.method == "euler"
    h = game.h
    # docs/model.md §3, from the reference's own drift: Φ = I + hĀ, W = hḠḠ', Λ̃ = Λ.
    np.testing.assert_allclose(em.Phi, np.eye(2) + h * ref.A_bar, rtol=1e-12)
    np.testing.assert_allclose(em.W, h * ref.G_bar @ ref.G_bar.T, rtol=1e-12)
    np.testing.assert_allclose(em.Lambda_tilde, ref.Lambda, rtol=1e-12)
    np.testing.assert_allclose(em.phi_over_h, ref.phi_over_h, rtol=1e-12)


def test_euler_is_close_to_exact_for_small_h(scalar_game):
    em = discretize(scalar_game.replace(discretization="euler"))
    exact = reference(scalar_game)
    h = scalar_game.h
    # First-order approximations: Φ is off by O((h|Ā|)^2), W relatively by O(h|Ā|).
    err_scale = (h * np.linalg.norm(exact.A_bar)) ** 2
    np.testing.assert_allclose(em.Phi, exact.Phi, atol=err_scale)
    np.testing.assert_allclose(em.W, exact.W, atol=h * np.linalg.norm(exact.A_bar) * np.abs(exact.W).max())
    np.testing.assert_allclose(em.phi_over_h, exact.phi_over_h, rtol=0.05)
