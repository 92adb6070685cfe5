"""Σ∞(p, q): the compact form, both backends, ρ and the truncation bound."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_game
from hypothesis import given, settings
from hypothesis import strategies as st

from model import (
    InadmissibleError,
    OptionError,
    cost_model,
    discretize,
    make_sigma_backend,
    spectral_radius,
    steady_state_covariance,
    truncation_bound,
)
from model import admissible_intervals, mask

SOLVE_RTOL = 1e-10


def paper_operators(em, p, q):
    """The paper's Prop. 1 form: A1, A2, A3 and G(p, q)."""
    n = em.n
    P11, P12, P21, P22 = (em.Phi_block(i, j) for i, j in ((1, 1), (1, 2), (2, 1), (2, 2)))
    Z = np.zeros((n, n))
    A1 = np.block([[p * P11, p * P12], [q * P21, q * P22]])
    A2 = np.sqrt(p * (1 - p)) * np.block([[P11, P12], [Z, Z]])
    A3 = np.sqrt(q * (1 - q)) * np.block([[Z, Z], [P21, P22]])
    Gpq = np.block([[p * em.W11, p * q * em.W12], [p * q * em.W12.T, q * em.W22]])
    return (A1, A2, A3), Gpq


def kron_solve(em, p, q):
    """Independent dense solve on all (2n)^2 entries, column-major vec this time."""
    N = 2 * em.n
    M = mask(p, q, em.n)
    K = np.diag(M.ravel(order="F")) @ np.kron(em.Phi, em.Phi)
    v = np.linalg.solve(np.eye(N * N) - K, (M * em.W).ravel(order="F"))
    return v.reshape((N, N), order="F"), max(abs(np.linalg.eigvals(K)))


@pytest.mark.parametrize("p,q", [(0.0, 0.0), (0.3, 0.7), (0.9, 0.2), (1.0, 0.5), (0.5, 1.0)])
def test_compact_form_equals_papers_form(scalar_game, pe_game, p, q):
    for game in (scalar_game, pe_game, random_game(3, n=3)):
        em = discretize(game)
        rng = np.random.default_rng(0)
        X = rng.normal(size=(2 * em.n, 2 * em.n))
        S = X @ X.T
        (A1, A2, A3), Gpq = paper_operators(em, p, q)
        paper = A1 @ S @ A1.T + A2 @ S @ A2.T + A3 @ S @ A3.T + Gpq
        compact = mask(p, q, em.n) * (em.Phi @ S @ em.Phi.T + em.W)
        np.testing.assert_allclose(compact, paper, rtol=1e-12, atol=1e-12 * np.abs(paper).max())


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_exact_backend_matches_dense_kronecker_solve(which, scalar_game, pe_game):
    game = {"scalar": scalar_game, "pe": pe_game, "n3": random_game(5, n=3)}[which]
    cm = cost_model(game, "exact")
    em = cm.error_model
    for p, q in [(0.1, 0.2), (0.4, 0.5), (0.7, 0.3), (0.85, 0.85)]:
        ref, rho = kron_solve(em, p, q)
        if rho >= 1:
            continue
        np.testing.assert_allclose(np.array(cm.Sigma(p, q)), ref, rtol=SOLVE_RTOL, atol=1e-12)
        np.testing.assert_allclose(steady_state_covariance(em, p, q), ref, rtol=SOLVE_RTOL, atol=1e-12)
        np.testing.assert_allclose(spectral_radius(em, p, q), rho, rtol=1e-9)
        # Sigma_inf is a fixed point of the paper's recursion.
        (A1, A2, A3), Gpq = paper_operators(em, p, q)
        fixed = A1 @ ref @ A1.T + A2 @ ref @ A2.T + A3 @ ref @ A3.T + Gpq
        np.testing.assert_allclose(fixed, ref, rtol=1e-9, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), p=st.floats(0, 1), q=st.floats(0, 1))
def test_exact_backend_on_random_games(seed, p, q):
    game = random_game(seed % 7)  # a few cached graphs, many points
    cm = cost_model(game, "exact")
    ref, rho = kron_solve(cm.error_model, p, q)
    if rho >= 0.999:
        return
    np.testing.assert_allclose(np.array(cm.Sigma(p, q)), ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_truncated_converges_to_exact_within_bound(which, scalar_game, pe_game):
    game = {"scalar": scalar_game, "pe": pe_game}[which]
    em = discretize(game)
    for p, q in [(0.4, 0.5), (0.8, 0.85), (0.88, 0.6)]:
        exact = steady_state_covariance(em, p, q)
        rho = spectral_radius(em, p, q)
        if rho >= 1:
            continue
        errors = []
        for t in (5, 25, 100, 400):
            trunc = np.array(cost_model(game, "truncated", t).Sigma(p, q))
            err = np.linalg.norm(trunc - exact)
            bound = truncation_bound(em, p, q, t)
            assert err <= bound * (1 + 1e-9) + 1e-13, (t, err, bound)
            assert bound >= truncation_bound(em, p, q, t, kind="paper") * (1 - 1e-12)
            errors.append(err)
        assert errors[-1] <= errors[0]
        assert errors[-1] < 1e-9 * np.linalg.norm(exact) or errors[-1] <= truncation_bound(em, p, q, 400)


def test_truncated_is_the_partial_neumann_sum(scalar_game):
    em = discretize(scalar_game)
    p, q, t = 0.6, 0.4, 7
    M = mask(p, q, em.n)
    Y = M * em.W
    total = Y.copy()
    for _ in range(t):
        Y = M * (em.Phi @ Y @ em.Phi.T)
        total += Y
    np.testing.assert_allclose(np.array(cost_model(scalar_game, "truncated", t).Sigma(p, q)), total,
                               rtol=1e-13)


def test_rho_at_least_one_is_detected(scalar_game):
    cm = cost_model(scalar_game, "exact")
    _, rho = kron_solve(cm.error_model, 0.95, 0.5)
    assert rho >= 1  # independent check that this point really is outside D
    ev = cm.evaluate(0.95, 0.5)
    assert not ev.admissible and np.isnan(ev.J1) and np.isnan(ev.J2) and ev.rho >= 1
    with pytest.raises(InadmissibleError, match=r"rho\(p, q\) = 1\.0\d+ >= 1"):
        cm.evaluate(0.95, 0.5, strict=True)
    tr = cost_model(scalar_game, "truncated").evaluate(0.95, 0.5)
    assert not tr.admissible and tr.truncation_bound == float("inf")


def test_admissible_set_shapes(scalar_game, pe_game):
    # Spec §4: unstable scalar A -> roughly p < 0.91; pursuit-evasion excludes the corner (1, 1).
    em = discretize(scalar_game)
    (lo, hi), = admissible_intervals(em, 1, 0.5)
    assert lo == 0.0 and 0.90 < hi < 0.92
    assert spectral_radius(em, hi, 0.5) < 1 <= spectral_radius(em, hi + 1e-9, 0.5)
    em2 = discretize(pe_game)
    assert spectral_radius(em2, 1.0, 1.0) >= 1
    assert spectral_radius(em2, 0.9, 0.9) < 1
    assert admissible_intervals(em2, 2, 0.5) == [(0.0, 1.0)]


def test_unknown_backend_and_bad_truncation():
    with pytest.raises(OptionError, match=r"sigma must be one of \['exact', 'truncated'\], got 'kron'"):
        make_sigma_backend("kron")
    with pytest.raises(OptionError, match="truncation must be an integer >= 1, got 0"):
        make_sigma_backend("truncated", 0)
    with pytest.raises(OptionError, match="truncation applies only to sigma='truncated'"):
        make_sigma_backend("exact", 10)
