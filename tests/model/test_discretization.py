"""The discretised error model against independent computations: the reference's own GARE
solve, expm for Φ and adaptive quadrature for W, Λ̄(h) and φ(h); Van Loan's block
exponentials, written out here, for the package's short-step series; and the eigenvalues of Ā
for the growth rate the package finds from those of A and Ã."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla

from model import Game, discretize
from model.discretization import error_drift
from model.errors import NumericalRangeError
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference

#: The package's values and quadrature agree to rounding (measured <= 1e-15 at h = 0.01,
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
def test_exact_discretisation_matches_quadrature(which, games):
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


# --------------------------------------------------------------------------
# The short-step series against Van Loan's block exponentials
# --------------------------------------------------------------------------

#: Series and block exponentials agree to rounding, amplified by the doublings
#: (about ``eps ‖Ā‖ h``; ``‖Ā‖₁ h ≤ 4`` below).
VAN_LOAN_RTOL = 1e-13

#: Largest ``‖Ā‖₁ t`` on which the test forms the block exponentials (then doubles).
VAN_LOAN_TEST_STEP = 0.25


def van_loan(A_bar, GG, Lam, h):
    """``(Φ, W, Λ̄, φ)`` at ``h``: Van Loan (1978) block exponentials on ``t = h/2^k``, then doubling.

    ``expm([[−Āt, V], [0, Ā't]])`` holds ``e^{−Āt} W(t)`` in its (1, 2) block with
    ``V = ḠḠ't``; the same with ``Ā'`` and ``Λ`` gives ``Λ̄(t)``, and the (1, 3) block
    ``H`` of ``expm([[−Ā't, Λt, 0], [0, Āt, ḠḠ't], [0, 0, −Ā't]])`` has
    ``φ(t) = tr(H e^{Ā't})``.  The weights are divided by their largest entry inside
    the exponentials so that entries of 1e±100 stay of order one.
    """
    N = A_bar.shape[0]
    Z = np.zeros((N, N))
    k = max(0, int(np.ceil(np.log2(np.linalg.norm(A_bar, 1) * h / VAN_LOAN_TEST_STEP))))
    t = h / 2.0**k
    nu_V, nu_L = np.abs(GG).max(), np.abs(Lam).max()
    X = A_bar * t
    E = sla.expm(np.block([[-X, GG / nu_V], [Z, X.T]]))
    Phi = E[N:, N:].T
    W = Phi @ E[:N, N:] * (nu_V * t)
    E = sla.expm(np.block([[-X.T, Lam / nu_L], [Z, X]]))
    Lbar = E[N:, N:].T @ E[:N, N:] * (nu_L * t)
    E = sla.expm(np.block([[-X.T, Lam / nu_L, Z], [Z, X, GG / nu_V], [Z, Z, -X.T]]))
    phi = float(np.trace(E[:N, 2 * N :] @ E[N : 2 * N, N : 2 * N].T)) * (nu_V * nu_L * t * t)
    for _ in range(k):
        phi = 2.0 * phi + float(np.trace(Lbar @ W))
        W = W + Phi @ W @ Phi.T
        Lbar = Lbar + Phi.T @ Lbar @ Phi
        Phi = Phi @ Phi
    return Phi, W, Lbar, phi


def _frobenius(X):
    """``‖X‖_F`` without overflow for entries near 1e±200."""
    big = np.abs(X).max()
    return big * np.linalg.norm(X / big) if big else 0.0


def _relative_error(got, want):
    return _frobenius(got - want) / _frobenius(want)


def _scaled(game, scale):
    """``game`` with entries of size ``scale``: noise (``G``), weights (``Q, R1, R2``) or time."""
    kind, s = scale
    if kind == "noise":  # W, φ ∝ s²
        return game.replace(G=game.G * s)
    if kind == "weights":  # P, Λ ∝ s, Ā unchanged
        return game.replace(Q=game.Q * s, R1=game.R1 * s, R2=game.R2 * s)
    # time: A, Ā ∝ s and h ∝ 1/s leave Φ and W unchanged
    r = np.sqrt(s)
    return game.replace(
        A=game.A * s, B1=game.B1 * r, B2=game.B2 * r, Q=game.Q * s, G=game.G * r, h=game.h / s
    )


SCALES = [("none", 1.0)] + [(kind, s) for kind in ("noise", "weights", "time") for s in (1e100, 1e-100)]


@pytest.mark.parametrize("scale", SCALES, ids=[f"{k}-{s:g}" for k, s in SCALES])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_series_match_van_loan_block_exponentials(n, scale):
    base = random_game(100 + n, n=n)
    A_bar, _, _ = error_drift(base)
    norm = np.linalg.norm(A_bar, 1)
    # From one short step (no doubling) to ‖Ā‖₁ h = 4 (several).
    for step_norm in (1e-6, 0.05, 0.4, 1.5, 4.0):
        game = _scaled(base.replace(h=step_norm / norm), scale)
        em = discretize(game)
        A_bar, G_bar, Lam = error_drift(game)
        Phi, W, Lbar, phi = van_loan(A_bar, G_bar @ G_bar.T, Lam, game.h)
        for name, got, want in (("Phi", em.Phi, Phi), ("W", em.W, W), ("Lambda_bar", em.Lambda_bar, Lbar)):
            assert _relative_error(got, want) <= VAN_LOAN_RTOL, (name, step_norm, _relative_error(got, want))
        # φ = ∫ tr(ΛW) with Λ indefinite is measured against h ‖Λ‖_F ‖W(h)‖_F, which bounds it.
        size = game.h * _frobenius(Lam) * _frobenius(W)
        assert abs(em.phi - phi) / size <= VAN_LOAN_RTOL, (step_norm, abs(em.phi - phi) / size)


# --------------------------------------------------------------------------
# The growth rate max Re λ(Ā), from the spectra of A and Ã
# --------------------------------------------------------------------------


@pytest.mark.parametrize("seed, n", [(0, 2), (1, 3), (4, 4), (7, 3)])
def test_spectrum_of_A_bar_is_that_of_A_and_A_tilde(seed, n):
    # In the coordinates (e1, e1 − e2) Ā is block upper triangular with diagonal blocks A and Ã.
    ref = reference(random_game(seed, n=n))
    want = np.sort_complex(np.linalg.eigvals(ref.A_bar))
    got = np.sort_complex(np.concatenate([np.linalg.eigvals(ref.game.A), np.linalg.eigvals(ref.A_tilde)]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("seed, n", [(0, 2), (1, 3), (2, 3), (5, 2)])
def test_overflow_message_gives_the_growth_rate_of_A_bar(seed, n):
    game = random_game(seed, n=n)
    mu = float(np.max(np.linalg.eigvals(reference(game).A_bar).real))
    assert mu > 0.1  # an unstable mode: e^(2 mu h) = e^2000 overflows
    with pytest.raises(
        NumericalRangeError, match=r"mu = max Re eig\(A_bar\) = (\S+) from an unstable mode"
    ) as info:
        discretize(game.replace(h=1000.0 / mu))
    found = float(re.search(r"mu = max Re eig\(A_bar\) = (\S+) from", str(info.value)).group(1))
    np.testing.assert_allclose(found, mu, rtol=1e-5)  # printed to six digits


@pytest.mark.parametrize(
    "changes", [{"Q": 1e300, "h": 1e150}, {"B1": 1e153, "h": 1e300}, {"R1": 1e-150, "h": 1e4}]
)
def test_stiff_game_with_an_unstable_mode_at_a_huge_step_is_refused_as_unreliable(changes):
    # A = 1.5 beside gains P^-1 Lambda_i ~ 1e75..1e150: the mode grows, so the model overflows too,
    # but the steps that are finite reach beyond those computed reliably, which is what limits h.
    with pytest.raises(
        NumericalRangeError,
        match=r"is too long for this game to be computed reliably.*slow mode of A beside fast estimator gains"
        r".*h up to about \S+ \(\|A_bar\| h <= 1e\+07\)",
    ):
        discretize(Game(**scalar_kwargs(**changes)))
