"""Van Loan block exponentials against numerical quadrature."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from conftest import random_game, scalar_kwargs
from scipy.integrate import quad, quad_vec

from model import Game, discretize, saddle_point
from model import error_drift

QUAD_RTOL = 1e-9


def quadrature_model(game):
    A_bar, G_bar, Lam = error_drift(game)
    GG = G_bar @ G_bar.T
    h = game.h

    def W_of(t):
        return quad_vec(lambda s: sla.expm(A_bar * s) @ GG @ sla.expm(A_bar.T * s), 0.0, t,
                        epsabs=1e-14, epsrel=1e-12)[0]

    W = W_of(h)
    Lbar = quad_vec(lambda s: sla.expm(A_bar.T * s) @ Lam @ sla.expm(A_bar * s), 0.0, h,
                    epsabs=1e-14, epsrel=1e-12)[0]
    phi = quad(lambda t: np.trace(Lam @ W_of(t)), 0.0, h, epsabs=1e-14, epsrel=1e-11)[0]
    return sla.expm(A_bar * h), W, Lbar, phi


@pytest.mark.parametrize("which", ["scalar", "pe", "random"])
def test_van_loan_matches_quadrature(which, scalar_game, pe_game):
    game = {"scalar": scalar_game, "pe": pe_game, "random": random_game(11, n=2)}[which]
    if which == "random":
        game = game.replace(h=0.2)  # a longer step makes the integrals less trivial
    em = discretize(game)
    Phi, W, Lbar, phi = quadrature_model(game)
    np.testing.assert_allclose(em.Phi, Phi, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(em.W, W, rtol=QUAD_RTOL, atol=1e-13 * np.abs(W).max())
    np.testing.assert_allclose(em.Lambda_bar, Lbar, rtol=QUAD_RTOL, atol=1e-13 * np.abs(Lbar).max())
    np.testing.assert_allclose(em.phi, phi, rtol=1e-7, atol=1e-14)
    np.testing.assert_allclose(em.Lambda_tilde, Lbar / game.h, rtol=QUAD_RTOL)
    np.testing.assert_allclose(em.J_tilde_star, saddle_point(game).J_star + phi / game.h, rtol=1e-10)


def test_blocks_are_the_papers_G_tilde(scalar_game):
    em = discretize(scalar_game)
    n = em.n
    assert em.W11.shape == (n, n)
    np.testing.assert_array_equal(em.W12, em.W[:n, n:])
    np.testing.assert_array_equal(em.Phi_block(2, 1), em.Phi[n:, :n])


def test_limits_as_h_goes_to_zero():
    # The paper: phi(h)/h -> 0 and Lambda_bar(h)/h -> Lambda.
    game = Game(**scalar_kwargs(h=1e-6))
    em = discretize(game)
    np.testing.assert_allclose(em.Lambda_tilde, em.Lambda, atol=1e-5 * np.abs(em.Lambda).max())
    assert abs(em.phi_over_h) < 1e-3


def test_euler_option(scalar_game):
    game = scalar_game.replace(discretization="euler")
    em = discretize(game)
    exact = discretize(scalar_game)
    h = game.h
    np.testing.assert_allclose(em.Phi, np.eye(2) + h * em.A_bar)
    np.testing.assert_allclose(em.W, h * em.G_bar @ em.G_bar.T)
    np.testing.assert_allclose(em.Lambda_tilde, em.Lambda)
    # First-order approximations: close to the exact ones for small h.
    # Euler: Phi is off by O((h|A_bar|)^2), W relatively by O(h|A_bar|).
    err_scale = (h * np.linalg.norm(em.A_bar)) ** 2
    np.testing.assert_allclose(em.Phi, exact.Phi, atol=err_scale)
    np.testing.assert_allclose(em.W, exact.W, atol=h * np.linalg.norm(em.A_bar) * np.abs(exact.W).max())
    np.testing.assert_allclose(em.phi_over_h, exact.phi_over_h, rtol=0.05)
