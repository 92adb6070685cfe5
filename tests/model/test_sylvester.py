"""model.sylvester: the blocked solve of S X − X Rᵀ = C against a dense Kronecker solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import model.sylvester as syl


def _schur(n: int, rng, scale: float = 1.0) -> np.ndarray:
    """A real Schur form with 2×2 bumps (a random matrix has complex eigenvalues)."""
    T, _ = sla.schur(scale * rng.standard_normal((n, n)), output="real")
    return T


def _kronecker(S: np.ndarray, R: np.ndarray, C: np.ndarray) -> np.ndarray:
    # vec(S X) = (I ⊗ S) vec X, vec(X Rᵀ) = (R ⊗ I) vec X (column-major vec).
    m, n = C.shape
    K = np.kron(np.eye(n), S) - np.kron(R, np.eye(m))
    return np.linalg.solve(K, C.reshape(-1, order="F")).reshape((m, n), order="F")


@pytest.mark.parametrize(
    ("m", "n", "leaf"),
    [(1, 1, 64), (2, 3, 64), (7, 5, 64), (65, 3, 64), (4, 130, 64), (20, 17, 4), (9, 31, 3)],
)
def test_agrees_with_the_kronecker_solve(monkeypatch, m, n, leaf):
    monkeypatch.setattr(syl, "LEAF_SIZE", leaf)
    rng = np.random.default_rng(m * 1000 + n)
    S, R = _schur(m, rng), _schur(n, rng, 0.3)
    C = rng.standard_normal((m, n))
    X, info = syl.triangular_sylvester(S, R, C)
    assert info == 0
    ref = _kronecker(S, R, C)
    assert np.abs(X - ref).max() <= 1e-11 * np.abs(ref).max()
    assert np.abs(S @ X - X @ R.T - C).max() <= 1e-11 * np.abs(C).max() * max(m, n)


def test_a_bump_at_the_middle_is_not_split(monkeypatch):
    monkeypatch.setattr(syl, "LEAF_SIZE", 2)
    rng = np.random.default_rng(1)
    # Quasi-triangular with a 2×2 bump on rows/columns 2-3 of 6, right where the split falls.
    S = np.triu(rng.standard_normal((6, 6)))
    S[3, 2] = -0.8
    S[2, 2] = S[3, 3] = 0.5
    S[2, 3] = 1.1
    R = _schur(5, rng, 0.2)
    C = rng.standard_normal((6, 5))
    X, _ = syl.triangular_sylvester(S, R, C)
    np.testing.assert_allclose(X, _kronecker(S, R, C), rtol=1e-11, atol=1e-12)


def test_small_leaves_give_the_same_answer(monkeypatch):
    rng = np.random.default_rng(2)
    S, R = _schur(50, rng), _schur(37, rng, 0.3)
    C = rng.standard_normal((50, 37))
    whole = sla.lapack.dtrsyl(S, R, C, tranb="T", isgn=-1)[0]
    monkeypatch.setattr(syl, "LEAF_SIZE", 4)
    X, _ = syl.triangular_sylvester(S, R, C)
    assert np.abs(X - whole).max() <= 1e-12 * np.abs(whole).max()


def test_a_shared_eigenvalue_is_reported_as_lapack_does():
    S = np.array([[1.0, 0.3], [0.0, 2.0]])
    R = np.array([[1.0, 0.1], [0.0, 3.0]])  # 1 is an eigenvalue of both: the equation is singular
    _, info = syl.triangular_sylvester(S, R, np.ones((2, 2)))
    assert info == sla.lapack.dtrsyl(S, R, np.ones((2, 2)), tranb="T", isgn=-1)[2] == 1


def test_a_leaf_that_scales_hands_the_whole_to_lapack(monkeypatch):
    monkeypatch.setattr(syl, "LEAF_SIZE", 2)
    rng = np.random.default_rng(3)
    S, R = _schur(6, rng), _schur(6, rng, 0.3)
    C = 1e307 * rng.standard_normal((6, 6))  # near overflow: trsyl scales its answer
    Y, scale, _ = sla.lapack.dtrsyl(S, R, C, tranb="T", isgn=-1)
    X, _ = syl.triangular_sylvester(S, R, C)
    if scale == 1.0:
        pytest.skip("LAPACK did not need to scale here")
    with np.errstate(over="ignore"):
        np.testing.assert_array_equal(X, Y / scale)
