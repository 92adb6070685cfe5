"""The covariance recursion as a linear map: the mask, vech, the operator T, and the dense
steady-state solve, against the paper's three-term form and the reference's Kronecker solve."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from model import discretize, steady_state_covariance
from model.stein import mask, stein_reduced, unvech, vech
from tests.reference import reference

#: Dense solves of O(1)-conditioned systems of at most 36 unknowns; near the edge of D
#: the condition number grows like 1/(1 - rho) (1e3 at rho = 0.999).
SOLVE_RTOL = 1e-9

#: (player-1 probability chosen so that rho(p, 0.5) equals this level) points near the edge.
RHO_LEVELS = (0.9, 0.99, 0.999)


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


def points(ref):
    """Interior points and points where rho = 0.9, 0.99, 0.999 (player 1 against q = 0.5)."""
    pts = [(0.0, 0.0), (0.1, 0.2), (0.4, 0.5), (0.7, 0.3)]
    pts += [(ref.edge(1, 0.5, 0.5, 1.0, level), 0.5) for level in RHO_LEVELS]
    return pts


@pytest.mark.parametrize("n", [1, 2, 3])
def test_mask_is_the_block_pattern(n):
    p, q = 0.3, 0.7
    M = mask(p, q, n)
    assert M.shape == (2 * n, 2 * n)
    np.testing.assert_array_equal(M[:n, :n], p)
    np.testing.assert_array_equal(M[n:, n:], q)
    np.testing.assert_array_equal(M[:n, n:], p * q)
    np.testing.assert_array_equal(M[n:, :n], p * q)
    ps, qs = ca.SX.sym("p"), ca.SX.sym("q")
    f = ca.Function("M", [ps, qs], [mask(ps, qs, n)])
    np.testing.assert_allclose(np.array(f(p, q)), M, rtol=1e-15)


def test_vech_round_trip():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(4, 4))
    S = X + X.T
    v = vech(S)
    assert v.shape == (10,)
    np.testing.assert_array_equal(unvech(v, 4), S)


@pytest.mark.parametrize("N", [2, 4, 6])
def test_operator_T_maps_vech_X_to_vech_of_Phi_X_Phi_transpose(N):
    rng = np.random.default_rng(N)
    Phi = rng.normal(size=(N, N))
    T = stein_reduced(Phi)
    for _ in range(3):
        X = rng.normal(size=(N, N))
        X = X + X.T
        np.testing.assert_allclose(T @ vech(X), vech(Phi @ X @ Phi.T), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("p,q", [(0.0, 0.0), (0.3, 0.7), (0.9, 0.2), (1.0, 0.5), (0.5, 1.0)])
@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_compact_form_equals_papers_form(games, which, p, q):
    em = discretize(games[which])
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2 * em.n, 2 * em.n))
    S = X @ X.T
    (A1, A2, A3), Gpq = paper_operators(em, p, q)
    paper = A1 @ S @ A1.T + A2 @ S @ A2.T + A3 @ S @ A3.T + Gpq
    compact = mask(p, q, em.n) * (em.Phi @ S @ em.Phi.T + em.W)
    np.testing.assert_allclose(compact, paper, rtol=1e-12, atol=1e-12 * np.abs(paper).max())


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_steady_state_covariance_matches_the_kronecker_solve(games, which):
    game = games[which]
    em, ref = discretize(game), reference(game)
    for p, q in points(ref):
        want = ref.Sigma(p, q)
        got = steady_state_covariance(em, p, q)
        np.testing.assert_allclose(
            got, want, rtol=SOLVE_RTOL, atol=SOLVE_RTOL * np.abs(want).max(), err_msg=f"(p, q) = ({p}, {q})"
        )


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_steady_state_is_a_fixed_point_of_the_papers_recursion(games, which):
    em = discretize(games[which])
    for p, q in points(reference(games[which])):
        S = steady_state_covariance(em, p, q)
        (A1, A2, A3), Gpq = paper_operators(em, p, q)
        fixed = A1 @ S @ A1.T + A2 @ S @ A2.T + A3 @ S @ A3.T + Gpq
        np.testing.assert_allclose(fixed, S, rtol=SOLVE_RTOL, atol=SOLVE_RTOL * np.abs(S).max())
        assert np.linalg.eigvalsh(S).min() >= -1e-9 * np.abs(S).max()  # a covariance
