"""The structured Σ∞ backend against independent computations: the reference's dense
Kronecker solve (tests/reference.py), finite differences, the dense LAPACK ρ; its
behaviour outside D; the size guard and the automatic choice of backend."""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from model import (
    Game,
    InadmissibleError,
    NumericalRangeError,
    ProblemSizeError,
    admissible_intervals,
    choose_sigma,
    cost_model,
    discretize,
    spectral_radius,
)
from model.admissible import DENSE_MAX_N, EDGE_MARGIN, admissible_points
from model.krylov import Preconditioners
from model.perron import SUBSPACE_SOLVE_RTOL, PerronRoot, RhoDeadline
from model.sigma import AUTO_EXACT_MAX_N, AUTO_SYMBOLIC_MAX_N, check_size, make_sigma_backend
from model.sigma.structured import StructuredSigma, sigma_function
from model.stein import mask_vech, stein_matrix
from model.structured_stein import StructuredStein, structured_stein
from tests.helpers import NEAR_ONE_GAME, formation_game, random_game
from tests.reference import reference

#: Structured and Kronecker solves agree to rounding times the condition ~1/(1 − ρ):
#: GMRES stops at a relative residual of 1e-13, so 1e-10 at ρ = 0.999.
SIGMA_RTOL = 1e-10
#: Central differences with step 1e-6 on costs of size 1e2..1e3: truncation ~1e-12 H''',
#: rounding ~1e-16 J / 1e-6; relative 1e-6 of the derivative covers both.
FD_RTOL = 1e-6
FD_STEP = 1e-6
#: ρ from Arnoldi iteration against the dense LAPACK eigenvalues of the vech operator.
RHO_RTOL = 1e-10
SEEDS_N = [(11, 2), (12, 4), (13, 6), (14, 8)]
RHO_LEVELS = (0.5, 0.9, 0.99, 0.999)


def _points(game):
    """Interior points and points along q = 0.5 where ρ = 0.5 ... 0.999 (located with the package's
    dense ρ; only the values of Σ∞ there are compared with the reference)."""
    em = discretize(game)
    pts = [(0.0, 0.0), (0.2, 0.7), (0.6, 0.3)]
    r0, r1 = spectral_radius(em, 0.0, 0.5), spectral_radius(em, 1.0, 0.5)
    for level in RHO_LEVELS:
        if r0 < level < r1:
            pts.append(
                (brentq(lambda x, r=level: spectral_radius(em, x, 0.5) - r, 0.0, 1.0, xtol=1e-14), 0.5)
            )
    return pts


@pytest.mark.parametrize("seed, n", SEEDS_N)
def test_structured_sigma_equals_the_kronecker_solve_up_to_rho_0999(seed, n):
    game = random_game(seed, n)
    ref = reference(game)
    f = sigma_function(discretize(game))
    pts = _points(game)
    assert max(spectral_radius(discretize(game), p, q) for p, q in pts) > 0.998
    for p, q in pts:
        want = ref.Sigma(p, q)
        np.testing.assert_allclose(
            np.array(f(p, q)),
            want,
            rtol=SIGMA_RTOL,
            atol=SIGMA_RTOL * np.abs(want).max(),
            err_msg=f"n = {n}, (p, q) = ({p}, {q}), rho = {ref.rho(p, q)}",
        )


def test_structured_sigma_near_p_q_one():
    """The game on which the former symbolic exact solve lost digits (rho = 0.998 at (1, 1))."""
    game = Game(**NEAR_ONE_GAME)
    ref = reference(game)
    f = sigma_function(discretize(game))
    want = ref.Sigma(1.0, 1.0)
    np.testing.assert_allclose(
        np.array(f(1.0, 1.0)), want, rtol=SIGMA_RTOL, atol=SIGMA_RTOL * np.abs(want).max()
    )


@pytest.mark.parametrize("method", ["eig", "schur"])
def test_both_factorisations_solve_the_same_equation(method):
    game = random_game(13, 6)
    em = discretize(game)
    s = StructuredStein(em.Phi, em.W, method=method)
    assert s.method == method
    ref = reference(game)
    for p, q in [(0.3, 0.8), (0.9, 0.6)]:
        X, info = s.solve(p, q, s.mask(p, q) * em.W)
        assert info.success, info.message
        want = ref.Sigma(p, q)
        np.testing.assert_allclose(X, want, rtol=SIGMA_RTOL, atol=SIGMA_RTOL * np.abs(want).max())


def test_gmres_needs_far_fewer_iterations_than_the_splitting_fixed_point():
    """The regular splitting converges at a rate near ρ (iterations ~ 1/(1 − ρ)); GMRES
    preconditioned by it needs tens."""
    game = random_game(12, 4)
    em, ref = discretize(game), reference(game)
    s = StructuredStein(em.Phi, em.W)
    p = ref.edge(1, 0.5, 0.0, 1.0, 0.99)
    C = s.mask(p, 0.5) * em.W
    X, info = s.solve(p, 0.5, C)
    Xf, k = s.fixed_point(p, 0.5, C, rtol=1e-13, maxiter=20_000)
    assert info.success and info.nit < 100 < k
    np.testing.assert_allclose(X, Xf, rtol=1e-9, atol=1e-9 * np.abs(X).max())


@pytest.mark.parametrize("seed, n", SEEDS_N[:3])
def test_rho_equals_the_dense_eigenvalues(seed, n):
    em = discretize(random_game(seed, n))
    s = StructuredStein(em.Phi, em.W)
    T = stein_matrix(em)
    for p, q in [(0.3, 0.4), (0.9, 0.8), (0.0, 0.7), (1.0, 1.0), (0.5, 0.0)]:
        want = float(np.max(np.abs(np.linalg.eigvals(mask_vech(p, q, n)[:, None] * T))))  # dense, by numpy
        np.testing.assert_allclose(s.rho(p, q), want, rtol=RHO_RTOL, err_msg=f"(p, q) = ({p}, {q})")


def test_derivatives_through_the_callback_match_finite_differences_and_the_reference():
    game = random_game(12, 4)
    ref = reference(game)
    em = discretize(game)
    p, q = ca.MX.sym("p"), ca.MX.sym("q")
    S = StructuredSigma().build(em, p, q)
    tr = ca.sum1(ca.sum2(ca.DM(em.Lambda_tilde) * S))
    x = ca.vertcat(p, q)
    f = ca.Function("f", [p, q], [tr, ca.gradient(tr, x), ca.hessian(tr, x)[0]])
    for a, b in [(0.3, 0.6), (0.8, 0.4)]:
        _val, grad, hess = (np.array(v) for v in f(a, b))
        G = ref.gradients(a, b)
        lam = game.cost_scale * np.array([game.lambda11, game.lambda12])
        np.testing.assert_allclose(grad.ravel(), G[0] + lam, rtol=SIGMA_RTOL * 10)
        gp = (np.array(f(a + FD_STEP, b)[1]) - np.array(f(a - FD_STEP, b)[1])).ravel() / (2 * FD_STEP)
        gq = (np.array(f(a, b + FD_STEP)[1]) - np.array(f(a, b - FD_STEP)[1])).ravel() / (2 * FD_STEP)
        np.testing.assert_allclose(
            hess, np.column_stack([gp, gq]), rtol=FD_RTOL, atol=FD_RTOL * np.abs(hess).max()
        )


def test_structured_cost_model_agrees_with_exact_through_every_function():
    game = random_game(13, 3)
    a, b = cost_model(game, "structured"), cost_model(game, "exact")
    assert a.sigma == "structured" and b.sigma == "exact"
    for p, q in [(0.2, 0.5), (0.7, 0.9)]:
        ea, eb = a.evaluate(p, q, derivatives=True), b.evaluate(p, q, derivatives=True)
        for name in ("J1", "J2", "grad_J1", "grad_J2", "hess_J1", "hess_J2"):
            want = np.asarray(getattr(eb, name))
            np.testing.assert_allclose(
                getattr(ea, name), want, rtol=1e-9, atol=1e-9 * np.abs(want).max(), err_msg=name
            )


def test_outside_d_the_callback_returns_nan_and_a_status_naming_rho():
    game = random_game(11, 2)
    ref = reference(game)
    em = discretize(game)
    p = 1.0
    assert ref.rho(p, 1.0) > 1.0  # the premise: (1, 1) is outside D
    S = np.array(sigma_function(em)(p, 1.0))
    assert np.isnan(S).all()
    info = structured_stein(em).last_info
    assert not info.success and "rho = " in info.message and "outside the admissible set" in info.message
    with pytest.raises(InadmissibleError, match="rho"):
        cost_model(game, "structured").evaluate(p, 1.0, strict=True)


def test_the_solve_never_runs_past_its_iteration_cap():
    game = random_game(11, 2)
    em = discretize(game)
    s = StructuredStein(em.Phi, em.W)
    _X, info = s.solve(1.0, 1.0, s.mask(1.0, 1.0) * em.W, maxiter=5)
    assert info.nit <= 5


def test_spectral_radius_above_the_dense_size_uses_the_structured_route():
    game = random_game(3, DENSE_MAX_N + 1)
    em = discretize(game)
    assert spectral_radius(em, 0.4, 0.6) == structured_stein(em).rho(0.4, 0.6)


def test_auto_chooses_by_size_and_never_a_backend_that_cannot_fit():
    assert choose_sigma(1) == choose_sigma(AUTO_SYMBOLIC_MAX_N) == "exact-symbolic"
    assert choose_sigma(AUTO_SYMBOLIC_MAX_N + 1) == choose_sigma(AUTO_EXACT_MAX_N) == "exact"
    assert choose_sigma(AUTO_EXACT_MAX_N + 1) == choose_sigma(50) == "structured"
    for n in (1, 5, 30, 50):
        check_size(make_sigma_backend(choose_sigma(n)), n)
    with pytest.raises(ProblemSizeError, match=r"n = 700 is too large for every|no backend serves"):
        choose_sigma(700)


def test_size_guard_refuses_before_building_naming_the_estimate_and_the_backend_that_would_serve():
    with pytest.raises(
        ProblemSizeError,
        match=r"n = 30 is too large for sigma='exact': it would need about .* "
        r"sigma='structured' would serve it",
    ):
        check_size(make_sigma_backend("exact"), 30)
    # The t_p = 400 series' MX graph is bounded by its work per evaluation, which grows as n⁴.
    with pytest.raises(
        ProblemSizeError,
        match=r"n = 30 is too large for sigma='truncated\(t_p=400\)': it would need about .* operations",
    ):
        check_size(make_sigma_backend("truncated"), 30)
    with pytest.raises(ProblemSizeError, match="no backend serves it"):
        check_size(make_sigma_backend("structured"), 700)


@pytest.mark.parametrize("seed, y", [(0, 0.3), (3, 0.9)])
def test_edges_of_D_above_the_dense_size_match_the_reference(seed, y):
    """Above DENSE_MAX_N the edges come from a root-finder on the exact definiteness test: checked against the
    reference's dense rho (Kronecker eigenvalues) on both sides of the edge."""
    from scipy.optimize import brentq

    game = random_game(seed, DENSE_MAX_N + 1)
    em, ref = discretize(game), reference(game)
    ((lo, hi),) = admissible_intervals(em, 1, y)
    assert lo == 0.0
    want = brentq(lambda x: ref.rho(x, y) - (1.0 - EDGE_MARGIN), 0.0, 1.0, xtol=1e-14)
    # Inside, and by little: right at the level the test's solve converges too slowly for its
    # iteration cap and counts as a failure, so the end can sit up to ~1e-9 inside.
    assert want - 1e-8 <= hi <= want + 1e-12
    assert ref.rho(hi, y) < 1.0 - EDGE_MARGIN + 1e-12


def test_an_edge_where_the_solves_converge_slowly_is_still_placed_at_rho_one():
    """The formation game's edge in p (q = 0.7) lies where player 1's block of Phi turns unstable and
    the Stein-preconditioned solves need hundreds of iterations; an iteration cap counted as a failure
    once put this edge where rho = 0.998.  Checked on both sides with the reference's dense rho."""
    game = formation_game(16)
    em, ref = discretize(game), reference(game)
    ((lo, hi),) = admissible_intervals(em, 1, 0.7)
    assert lo == 0.0 and hi < 1.0
    assert ref.rho(hi, 0.7) < 1.0 - EDGE_MARGIN + 1e-12
    assert ref.rho(hi + 1e-8, 0.7) > 1.0 - EDGE_MARGIN


@pytest.mark.parametrize("scale", [1e100, 1e140, 1e160])
def test_an_operator_that_overflows_gives_an_answer_or_a_failed_solve_never_a_traceback(scale):
    rng = np.random.default_rng(4)
    Phi = scale * rng.standard_normal((6, 6))
    s = StructuredStein(Phi, np.eye(6))
    with np.errstate(all="ignore"):
        X, info = s.solve(0.5, 0.5, s.mask(0.5, 0.5))
        assert info.success == bool(np.isfinite(X).all())
        assert s.admissible(0.5, 0.5)[0] is False  # rho is astronomically above 1
        assert s.level_test(0.5, 0.5)[0] is False
        d = s.derivatives(0.5, 0.5, 1)
    assert all(np.isnan(v).all() for v in d.values())
    assert "outside the admissible set" in s.last_info.message or "could not be shown" in s.last_info.message


@pytest.mark.parametrize("seed, n, q, level", [(6, 7, 0.7, 0.998), (1, 8, 0.7, 0.999)])
def test_a_stalled_block_preconditioner_hands_over_instead_of_accepting_few_digits(seed, n, q, level):
    """Points where GMRES under the block preconditioner stalls (found by review): the solve must go
    on with the Stein preconditioner and reach the Kronecker solve, not stop at its stalled residual."""
    game = random_game(seed, n)
    em, ref = discretize(game), reference(game)
    p = brentq(lambda x: spectral_radius(em, x, q) - level, 0.0, 1.0, xtol=1e-15)
    s = StructuredStein(em.Phi, em.W)
    X, info = s.solve(p, q, s.mask(p, q) * em.W)
    want = ref.Sigma(p, q)
    assert info.success
    # The Stein preconditioner reaches 7e-14 and 1.4e-13 here; stopping at the stall left 1.3e-10, 4.4e-11.
    assert np.abs(X - want).max() <= 1e-11 * np.abs(want).max()


@pytest.mark.parametrize("n", [3, 13])
@pytest.mark.parametrize("layout", ["whole", "blockwise"])
def test_the_block_preconditioner_solves_its_block_equations_in_either_layout(monkeypatch, n, layout):
    """P⁻¹(Y) for symmetric Y satisfies X_ij − M_ij Φ_ii X_ij Φ_jj' = Y_ij block by block (checked with
    plain products), whichever layout serves; the map is non-singular on antisymmetric Y too."""
    from model import krylov

    monkeypatch.setattr(krylov, "BLOCK_WHOLE_MAX_N", 100 if layout == "whole" else 0)
    em = discretize(random_game(20 + n, n))
    pre = krylov.Preconditioners(em.Phi)
    assert pre.block_layout == layout
    rng = np.random.default_rng(n)
    Y = rng.standard_normal((2 * n, 2 * n))
    Y = Y + Y.T
    for p, q in [(0.3, 0.8), (0.9, 0.45)]:
        apply, kind = pre.get(p, q)
        assert kind == "block"
        X = apply(Y)
        weights = {(0, 0): p, (0, 1): p * q, (1, 0): p * q, (1, 1): q}
        for (i, j), w in weights.items():
            bi, bj = slice(i * n, (i + 1) * n), slice(j * n, (j + 1) * n)
            got = X[bi, bj] - w * em.Phi[bi, bi] @ X[bi, bj] @ em.Phi[bj, bj].T
            np.testing.assert_allclose(got, Y[bi, bj], atol=1e-11 * np.abs(Y).max())
        # A non-symmetric input: the whole transform solves all four blocks; block by block the
        # antisymmetric part passes unchanged (either keeps the map non-singular).
        K = rng.standard_normal((2 * n, 2 * n))
        K = K - K.T
        Z = apply(K)
        if layout == "blockwise":
            np.testing.assert_allclose(Z, K, atol=1e-13 * np.abs(K).max())
        else:
            for (i, j), w in weights.items():
                bi, bj = slice(i * n, (i + 1) * n), slice(j * n, (j + 1) * n)
                got = Z[bi, bj] - w * em.Phi[bi, bi] @ Z[bi, bj] @ em.Phi[bj, bj].T
                np.testing.assert_allclose(got, K[bi, bj], atol=1e-11 * np.abs(K).max())
        # A stack of right-hand sides gives each one's answer.
        np.testing.assert_allclose(
            apply(np.stack([Y, 2 * Y])), np.stack([X, 2 * X]), atol=1e-12 * np.abs(X).max()
        )


def test_structured_sigma_above_the_whole_transform_size_equals_a_dense_kronecker_solve():
    """n = 13: the block preconditioner works block by block.  Σ∞ against a dense solve of the
    (2n)²-unknown vec equation built here from Φ and W, at points up to ρ = 0.99."""
    n = 13
    em = discretize(random_game(31, n))
    N = 2 * n
    KP = np.kron(em.Phi, em.Phi)

    def mask(p, q):
        M = np.full((N, N), p * q)
        M[:n, :n], M[n:, n:] = p, q
        return M

    def operator(p, q):
        # vec(M ∘ (Φ X Φ')) = diag(vec M) (Φ ⊗ Φ) vec X, column-major vec
        return mask(p, q).reshape(-1, order="F")[:, None] * KP

    def rho(p, q):
        return float(np.abs(np.linalg.eigvals(operator(p, q))).max())

    s = StructuredStein(em.Phi, em.W)
    pts = [(0.2, 0.7), (0.6, 0.3)]
    if rho(0.0, 0.5) < 0.99 < rho(1.0, 0.5):
        pts.append((brentq(lambda x: rho(x, 0.5) - 0.99, 0.0, 1.0, xtol=1e-12), 0.5))
    assert len(pts) == 3
    for p, q in pts:
        M = mask(p, q)
        want = np.linalg.solve(np.eye(N * N) - operator(p, q), (M * em.W).reshape(-1, order="F")).reshape(
            (N, N), order="F"
        )
        got, info = s.solve(p, q, M * em.W)
        assert info.success, info.message
        np.testing.assert_allclose(got, want, rtol=SIGMA_RTOL, atol=SIGMA_RTOL * np.abs(want).max())


def test_the_callback_writes_casadis_column_major_buffers_and_answers_a_direct_eval(monkeypatch):
    """Through CasADi the Callback fills its output buffers (column-major); an array that is not
    symmetric must come out unchanged, not transposed.  ``cb.eval`` called directly still works."""
    em = discretize(random_game(12, 2))
    cb = sigma_function(em)
    N = 4
    A = np.arange(N * N, dtype=float).reshape(N, N)
    monkeypatch.setattr(cb.family.solver, "derivatives", lambda p, q, k: {(0, 0): A})
    np.testing.assert_array_equal(np.array(cb(0.3, 0.4)), A)
    x = ca.MX.sym("x")
    f = ca.Function("f", [x], [cb(x, 0.4)[0, 1]])
    assert float(f(0.3)) == A[0, 1]
    np.testing.assert_array_equal(np.array(cb.eval([ca.DM(0.3), ca.DM(0.4)])[0]), A)


@pytest.mark.slow
@pytest.mark.parametrize(
    "scale_q, points",
    [
        (1.0, [(0.5, 0.5), (0.9, 0.3), (0.391619, 0.890274)]),
        # Weak controllers: Φ nearly block diagonal, and the Perron root ties in modulus (to 1e-10) with
        # complex pairs; near (1, 1) with several.  One ARPACK eigenvalue did not converge there (NaN).
        (1e-6, [(0.5, 0.5), (1.0, 1.0), (0.999998, 0.9999998)]),
    ],
)
@pytest.mark.parametrize("route", ["subspace", "arnoldi"])
def test_rho_above_the_dense_size_equals_the_dense_eigenvalues(scale_q, points, route):
    """n = 16, the shift-and-invert subspace iteration (what ``StructuredStein.rho`` takes) and Arnoldi
    (ARPACK, its fallback) against numpy's eigenvalues of the dense 528-square vech operator.  On the
    plain game a single ARPACK eigenvalue converged to a neighbour 1.3e-8 below ρ at (0.5, 0.5), four
    to one 1.7e-6 below it at (0.39, 0.89), where six eigenvalues lie within 4e-6 of ρ."""
    game = formation_game(16)
    em = discretize(game.replace(Q=game.Q * scale_q))
    s = StructuredStein(em.Phi, em.W)
    plain = PerronRoot(em.Phi)
    T = stein_matrix(em)
    for p, q in points:
        want = float(np.max(np.abs(np.linalg.eigvals(mask_vech(p, q, 16)[:, None] * T))))
        got = s.rho(p, q) if route == "subspace" else plain.rho(p, q, s.mask(p, q))
        np.testing.assert_allclose(got, want, rtol=1e-12, err_msg=f"(p, q) = ({p}, {q})")


def _short_step_chain(n: int) -> Game:
    """A chain of n mildly unstable agents with neighbour coupling at h = 0.01: thousands of eigenvalues
    of L lie within a fraction of a percent of ρ (Φ ≈ I + hĀ)."""
    rng = np.random.default_rng(5)
    c = rng.uniform(0.1, 0.4, n - 1)
    A = np.diag(rng.uniform(0.05, 0.3, n)) + np.diag(c, 1) - 0.5 * np.diag(c, -1)
    return Game(
        A=A,
        B1=np.eye(n),
        B2=0.5 * np.eye(n)[:, ::3],
        G=4.0 * rng.normal(size=(n, n)) / np.sqrt(n),
        Q=np.eye(n),
        R1=np.eye(n),
        R2=4.0 * np.eye(len(range(0, n, 3))),
        lambda11=25.0,
        lambda12=17.0,
        lambda21=25.0,
        lambda22=15.0,
        h=0.01,
    )


def test_the_subspace_iteration_finds_rho_in_a_tight_cluster_without_arnoldi():
    """n = 12 (the dense operator is 576 square, numpy's eigenvalues the reference), points in and out
    of D and on the box's edges, where the Perron vector is singular (q = 0: player 2 resets its block
    at every step) or its neighbours lie within 1e-5 of it (q = 1).  Each ρ must come from the subspace
    iteration itself, not from its ARPACK fallback."""
    em = discretize(_short_step_chain(12))
    s = StructuredStein(em.Phi, em.W)
    K = np.kron(em.Phi, em.Phi)
    for p, q in [(0.3, 0.0), (0.0, 0.5), (0.3, 0.5), (0.9, 0.5), (0.9, 1.0), (1.0, 0.0), (1.0, 1.0)]:
        M = s.mask(p, q)
        want = float(np.max(np.abs(np.linalg.eigvals(M.ravel()[:, None] * K))))

        def solve(C, level, p=p, q=q):
            X, info = s.solve(p, q, C, rtol=SUBSPACE_SOLVE_RTOL, level=level)
            return X, info.success

        got = s.perron.subspace(M, solve)
        assert got is not None, f"(p, q) = ({p}, {q}): the subspace iteration gave way to ARPACK"
        np.testing.assert_allclose(got, want, rtol=1e-10, err_msg=f"(p, q) = ({p}, {q})")


@pytest.mark.parametrize("game", [_short_step_chain(12), formation_game(10)], ids=["chain", "ring"])
def test_rho_on_the_edges_of_the_box_is_the_closed_form_and_equals_the_dense_eigenvalues(game):
    """At p = 0 or q = 0 above the dense size, ρ comes from one n×n block (``PerronRoot.edge_rho``);
    the reference is numpy's eigenvalues of the dense N²-square operator ``diag(vec M) (Φ ⊗ Φ)``."""
    em = discretize(game)
    s = StructuredStein(em.Phi, em.W)
    K = np.kron(em.Phi, em.Phi)
    for p, q in [(0.0, 0.4), (0.7, 0.0), (0.0, 1.0), (1.0, 0.0), (0.0, 0.0)]:
        want = float(np.max(np.abs(np.linalg.eigvals(s.mask(p, q).ravel()[:, None] * K))))
        np.testing.assert_allclose(s.rho(p, q), want, rtol=1e-12, atol=1e-300, err_msg=f"(p, q) = ({p}, {q})")


def _long_chain(n: int) -> Game:
    """A stable chain whose coupling (c above the diagonal, −c/2 below) is strongly non-normal: the
    eigenvectors of Φ and of its diagonal blocks have condition numbers growing as about 2^(n/2)."""
    rng = np.random.default_rng(0)
    c = rng.uniform(0.1, 0.4, n - 1)
    A = -np.diag(rng.uniform(0.1, 0.5, n)) + np.diag(c, 1) - 0.5 * np.diag(c, -1)
    return _short_step_chain(n).replace(A=A)


def test_the_schur_block_preconditioner_solves_the_block_equations_and_equals_the_eigenbasis_one():
    """Where both serve (n = 20) the two block routes give the same map; on a long chain (n = 100),
    where an eigenbasis of a diagonal block is too ill-conditioned, the Schur route serves and solves
    X_ij − w_ij Φ_ii X_ij Φ_jj' = Y_ij for each block, checked by substitution."""
    em = discretize(_short_step_chain(20))
    eig, schur = Preconditioners(em.Phi), Preconditioners(em.Phi)
    schur._blocks = schur._schur_block_factors()
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(2, 40, 40))
    for p, q in [(0.5, 0.7), (0.9, 0.95)]:
        (f, kf), (g, kg) = eig.get(p, q), schur.get(p, q)
        assert kf == kg == "block"
        np.testing.assert_allclose(g(Y), f(Y), rtol=0, atol=1e-11 * np.abs(f(Y)).max())

    em = discretize(_long_chain(100))
    pre = Preconditioners(em.Phi)
    assert pre.block_layout == "schur"
    p, q = 0.5, 0.7
    f, kind = pre.get(p, q)
    assert kind == "block"
    Y = rng.normal(size=(200, 200))
    Y = Y + Y.T
    X = f(Y)
    Phi, n = em.Phi, 100
    for (i, j), w in [((0, 0), p), ((0, 1), p * q), ((1, 1), q)]:
        r, c = slice(i * n, (i + 1) * n), slice(j * n, (j + 1) * n)
        residual = X[r, c] - w * Phi[r, r] @ X[r, c] @ Phi[c, c].T - Y[r, c]
        assert np.abs(residual).max() <= 1e-12 * np.abs(Y).max(), (i, j)


def test_the_stein_inverse_by_sylvester_equals_the_column_recursion_and_solves_the_equation():
    """Φ's eigenbasis ill-conditioned (a long chain): ``S⁻¹`` by LAPACK's Sylvester solver on
    real Schur forms, against the column recursion on the complex one and by substitution (n = 100)."""
    em = discretize(_long_chain(100))
    pre = Preconditioners(em.Phi)
    assert pre.method == "schur"
    rng = np.random.default_rng(4)
    C = rng.normal(size=(2, 200, 200))
    C = C + np.swapaxes(C, 1, 2)
    c = 0.3
    X = pre.stein_inverse(c, C)
    np.testing.assert_allclose(X, pre._stein_schur(c, C), rtol=0, atol=1e-11 * np.abs(X).max())
    for k in range(2):
        residual = X[k] - c * em.Phi @ X[k] @ em.Phi.T - C[k]
        assert np.abs(residual).max() <= 1e-12 * np.abs(C).max()


def test_admissible_points_above_the_dense_size_agree_with_the_dense_eigenvalues():
    """n = 12: ``admissible_points`` (the structured solver's positive-definiteness test) against
    numpy's eigenvalues of the dense operator, on points well inside and well outside D."""
    em = discretize(_short_step_chain(12))
    s = StructuredStein(em.Phi, em.W)
    K = np.kron(em.Phi, em.Phi)
    pts = [(0.3, 0.5), (0.9, 0.5), (1.0, 1.0), (0.95, 0.95), (0.2, 0.99), (1.0, 0.3)]
    rho = [float(np.max(np.abs(np.linalg.eigvals(s.mask(a, b).ravel()[:, None] * K)))) for a, b in pts]
    assert min(abs(r - 1.0) for r in rho) > 1e-3  # the premise: no point at the edge
    got = admissible_points(em, [a for a, _ in pts], [b for _, b in pts])
    assert got.tolist() == [r < 1.0 for r in rho]


def test_prefetched_points_give_what_a_serial_solve_gives_bit_for_bit(monkeypatch):
    # From FORK_MIN_N states on, a batch is solved in forked copies (two here); each value must be
    # the one derivatives() computes itself, and a point outside D keeps its NaN and its reason.
    from model.parallel import ENV_WORKERS, FORK_MIN_N

    monkeypatch.setenv(ENV_WORKERS, "2")
    em = discretize(_short_step_chain(FORK_MIN_N))  # unstable agents: p = 1 is outside D
    points = [(0.1, 0.2), (0.5, 0.5), (0.9, 0.1), (0.3, 0.95), (1.0, 0.9)]
    serial = StructuredStein(em.Phi, em.W)
    want = [dict(serial.derivatives(p, q, 1)) for p, q in points]
    outside = [not np.isfinite(w[(0, 0)]).all() for w in want]
    reason = serial.last_info.message
    s = StructuredStein(em.Phi, em.W)
    s.prefetch(points, 1)
    for (p, q), w in zip(points, want):
        got = s.derivatives(p, q, 1)
        for ij in w:
            np.testing.assert_array_equal(got[ij], w[ij])
    assert outside == [False, False, False, False, True]
    assert s.last_info.message == reason and not s.last_info.success
    # A point asked for again, and a higher order on a prefetched point, are still right.
    np.testing.assert_array_equal(s.derivatives(*points[0], 1)[(1, 0)], want[0][(1, 0)])
    np.testing.assert_array_equal(s.derivatives(*points[1], 2)[(0, 1)], want[1][(0, 1)])
    assert np.isfinite(s.derivatives(*points[1], 2)[(1, 1)]).all()


def test_ctrl_c_inside_the_structured_callback_stops_the_evaluation(monkeypatch):
    # CasADi turns an exception inside a Callback into a RuntimeError, which the solvers take for a
    # failed evaluation; a KeyboardInterrupt there must come out as one.
    from nash.kkt import kkt_system

    game = random_game(3, 9)
    system = kkt_system(cost_model(game, sigma="structured"))
    assert system.at(0.3, 0.4).finite

    def interrupted(self, p, q, order):
        raise KeyboardInterrupt

    monkeypatch.setattr(StructuredStein, "derivatives", interrupted)
    with pytest.raises(KeyboardInterrupt):
        system.at(0.35, 0.45)
    # Afterwards a failure is a failure again, not an interrupt.
    monkeypatch.setattr(StructuredStein, "derivatives", lambda self, p, q, order: 1 / 0)
    with pytest.raises(RuntimeError):
        system.at(0.36, 0.46)


def test_rho_past_its_deadline_gives_a_proved_upper_bound_and_the_costs_still_come():
    """ρ asked with no time left: :class:`RhoDeadline` with a bound above the dense eigenvalues; an
    evaluation then decides admissibility without ρ and returns the same costs as one that waited."""
    game = formation_game(10)
    em = discretize(game)
    p, q = 0.6, 0.7
    want = float(np.max(np.abs(np.linalg.eigvals(mask_vech(p, q, 10)[:, None] * stein_matrix(em)))))
    with pytest.raises(RhoDeadline) as stop:
        StructuredStein(em.Phi, em.W).rho(p, q, deadline=time.monotonic() - 1.0)
    assert want <= stop.value.upper < np.inf
    cm = cost_model(game, "structured")
    late = cm.evaluate(p, q, rho_seconds=0.0)
    assert np.isnan(late.rho) and want <= late.rho_upper < np.inf
    assert late.admissible and late.to_dict()["rho"] is None
    assert "rho(p, q) <= " in late.format()
    waited = cm.evaluate(p, q)
    assert waited.rho_upper is None and waited.rho == pytest.approx(want, rel=1e-12)
    assert late.J1 == waited.J1 and late.J2 == waited.J2
    # Where the bound does not show the point inside, the exact test decides it, as ρ would.
    far = cm.evaluate(1.0, 1.0, rho_seconds=0.0)
    rho_far = float(np.max(np.abs(np.linalg.eigvals(mask_vech(1.0, 1.0, 10)[:, None] * stein_matrix(em)))))
    assert far.rho_upper > 1.0 and far.admissible == (rho_far < 1.0)


def test_a_value_that_overflows_past_the_deadline_names_the_bound_not_a_nan_rho(monkeypatch):
    """Past ρ's deadline the overflow message quotes the proved bound in ρ's place."""
    from model.costs import CostModel

    cm = cost_model(formation_game(10), "structured")
    monkeypatch.setattr(CostModel, "J1", property(lambda self: lambda p, q, t: math.inf))
    with pytest.raises(NumericalRangeError) as err:
        cm.evaluate(0.6137, 0.7071, rho_seconds=0.0)  # a point no other test asks rho at (none cached)
    message = str(err.value)
    assert message.startswith("J1 at (p, q) = (0.6137, 0.7071)")
    assert "rho <= " in message and "(proved bound)" in message and "nan" not in message


def test_an_edge_beside_a_stretch_the_tests_cannot_decide_closes_at_a_share_of_the_distance_shown(
    monkeypatch,
):
    """Past p = 0.52 the test cannot decide (as next to an edge of a strongly non-normal game, where
    GMRES stalls), from p = 0.58 it shows the point outside.  The edge is somewhere in between, so
    the end is placed within EDGE_UNDECIDED_SHARE of that distance of the undecided stretch, never
    past it, in fewer tests than with a share of 0 (which closes within EDGE_UNDECIDED_XTOL)."""
    from model import admissible_edges as admissible

    calls = []

    def level_test(self, p, q, level=1.0, maxiter=0):
        calls.append(p)
        if p < 0.52:
            return True, 0.58 - p
        return (False, math.nan) if p < 0.58 else (False, 0.58 - p)

    monkeypatch.setattr(StructuredStein, "level_test", level_test)
    em = discretize(random_game(0, DENSE_MAX_N + 1))
    tests, default = {}, admissible.EDGE_UNDECIDED_SHARE
    for share in (0.0, default):
        monkeypatch.setattr(admissible, "EDGE_UNDECIDED_SHARE", share)
        calls.clear()
        ((lo, hi),) = admissible_intervals(em, 1, 0.3)
        assert lo == 0.0 and hi < 0.52
        assert 0.52 - hi <= max(admissible.EDGE_UNDECIDED_XTOL, share * (0.6 - hi))
        tests[share] = len(calls)
    assert tests[default] < tests[0.0]
