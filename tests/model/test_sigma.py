"""Σ∞ backends: the exact graph and the truncated series against the reference's Kronecker
solve, the truncation error against its bound and its rate, and the backend registry."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from model import DEFAULT_TRUNCATION, Game, OptionError, cost_model, discretize, steady_state_covariance
from model.sigma import MAX_TRUNCATION, make_sigma_backend, resolve_truncation
from model.sigma.truncated import SX_MAX_N
from tests.helpers import NEAR_ONE_GAME, random_game
from tests.reference import reference

#: The graph's symbolic solve and the dense Kronecker solve agree to rounding times the
#: condition number of I - L, which grows like 1/(1 - rho): 1e3 at rho = 0.999.
SOLVE_RTOL = 1e-9
#: The same for random games and random points with rho < 0.999.
RANDOM_RTOL = 1e-8
#: The truncated series' error falls like rho^{t_p} (Perron mode); between t_p = 100 and
#: 400 the measured rate is within 2% of log(rho) (scalar, pursuit-evasion) and within
#: 8% for a non-normal n = 3 operator; this allows 10%.
RATE_RTOL = 0.1
RHO_LEVELS = (0.9, 0.99, 0.999)
#: The series' graphs (SX or MX) and its dense sum in the test: the same products, summed in
#: another order (vech against the full matrix), at rho < 0.9.
SERIES_RTOL = 1e-12
#: Central-difference steps on the dense series (a polynomial in p, q): truncation error
#: h^2 |third derivative| / 6 ~ 1e-10 for the gradient, rounding eps |J| / h^2 ~ 1e-6 for the Hessian.
FD_STEP, FD_HESSIAN_STEP = 1e-5, 1e-4
FD_RTOL, FD_HESSIAN_RTOL = 1e-7, 1e-5


def points(ref):
    pts = [(0.0, 0.0), (0.1, 0.2), (0.4, 0.5), (0.7, 0.3)]
    return pts + [(ref.edge(1, 0.5, 0.5, 1.0, level), 0.5) for level in RHO_LEVELS]


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_exact_backend_matches_the_kronecker_solve_up_to_rho_0999(games, which):
    game = games[which]
    cm, ref = cost_model(game, "exact"), reference(game)
    pts = points(ref)
    assert max(ref.rho(p, q) for p, q in pts) > 0.998
    for p, q in pts:
        assert ref.rho(p, q) < 1
        want = ref.Sigma(p, q)
        np.testing.assert_allclose(
            np.array(cm.Sigma(p, q, 0)),
            want,
            rtol=SOLVE_RTOL,
            atol=SOLVE_RTOL * np.abs(want).max(),
            err_msg=f"(p, q) = ({p}, {q})",
        )


def _near_one_points(ref):
    """(1, 1) (rho = 0.998) and the point of the narrow component where rho = 0.999."""
    return [(1.0, 1.0), (ref.edge(1, 1.0, 1.0, 0.9999973, 0.999), 1.0)]


def test_near_one_game_is_well_conditioned_for_a_dense_solve():
    """The premise of the next test: the package's own dense vech solve meets SOLVE_RTOL."""
    game = Game(**NEAR_ONE_GAME)
    ref = reference(game)
    for p, q in _near_one_points(ref):
        assert 0.99 < ref.rho(p, q) <= 0.999 + 1e-9
        want = ref.Sigma(p, q)
        np.testing.assert_allclose(
            steady_state_covariance(discretize(game), p, q),
            want,
            rtol=SOLVE_RTOL,
            atol=SOLVE_RTOL * np.abs(want).max(),
        )


def test_exact_backend_keeps_its_digits_near_p_q_one():
    """Near (1, 1), rho = 0.998, a plain symbolic (SX) factorisation loses digits; the numeric LU node
    pivots on values and keeps SOLVE_RTOL."""
    game = Game(**NEAR_ONE_GAME)
    cm, ref = cost_model(game, "exact"), reference(game)
    for p, q in _near_one_points(ref):
        want = ref.Sigma(p, q)
        np.testing.assert_allclose(
            np.array(cm.Sigma(p, q, 0)),
            want,
            rtol=SOLVE_RTOL,
            atol=SOLVE_RTOL * np.abs(want).max(),
            err_msg=f"(p, q) = ({p}, {q})",
        )


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), p=st.floats(0, 1), q=st.floats(0, 1))
def test_exact_backend_on_random_games(seed, p, q):
    game = random_game(seed % 7)  # a few cached graphs, many points
    ref = reference(game)
    assume(ref.rho(p, q) < 0.999)
    want = ref.Sigma(p, q)
    np.testing.assert_allclose(
        np.array(cost_model(game, "exact").Sigma(p, q, 0)),
        want,
        rtol=RANDOM_RTOL,
        atol=RANDOM_RTOL * np.abs(want).max(),
    )


@pytest.mark.parametrize("t", [1, 7, 25])
@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_truncated_is_the_partial_neumann_sum(games, which, t):
    game = games[which]
    ref = reference(game)
    for p, q in [(0.6, 0.4), (0.9, 0.9)]:
        want = ref.truncated_Sigma(p, q, t)
        np.testing.assert_allclose(
            np.array(cost_model(game, "truncated", t).Sigma(p, q, 0)),
            want,
            rtol=1e-12,
            atol=1e-13 * np.abs(want).max(),
        )


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_truncated_backend_error_is_within_its_reported_bound(games, which):
    game = games[which]
    ref = reference(game)
    for p, q in [(0.4, 0.5), (0.8, 0.85), (0.88, 0.6)]:
        assert ref.rho(p, q) < 1
        exact = ref.Sigma(p, q)
        for t in (5, 25, 100, 400):
            ev = cost_model(game, "truncated", t).evaluate(p, q)
            err = np.linalg.norm(ev.Sigma - exact)
            assert ev.truncation_bound is not None
            assert err <= ev.truncation_bound * (1 + 1e-9) + 1e-12 * np.linalg.norm(exact), (p, q, t)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_truncation_error_falls_like_rho_to_the_t_p(games, which):
    """At rho = 0.97 the error at t_p = 100 and 400 is far above rounding (1e-1, 1e-5 of a
    ~5-sized Sigma), and err(400) / err(100) must be rho^300 (up to RATE_RTOL in the exponent)."""
    game = games[which]
    ref = reference(game)
    level = 0.97
    p, q = ref.edge(1, 0.5, 0.5, 1.0, level), 0.5
    exact = ref.Sigma(p, q)
    err = {
        t: np.linalg.norm(np.array(cost_model(game, "truncated", t).Sigma(p, q, 0)) - exact)
        for t in (100, 400)
    }
    assert err[400] > 1e-9 * np.linalg.norm(exact)  # still above rounding: the rate is measurable
    rate = np.log(err[400] / err[100]) / 300
    np.testing.assert_allclose(rate, np.log(level), rtol=RATE_RTOL)


def test_truncated_evaluation_reports_its_bound_and_exact_reports_none(scalar_game):
    assert cost_model(scalar_game, "exact").evaluate(0.4, 0.5).truncation_bound is None
    ev = cost_model(scalar_game, "truncated", 25).evaluate(0.4, 0.5)
    assert ev.truncation == 25 and ev.sigma == "truncated" and 0 < ev.truncation_bound < 1e-3


def test_unknown_backend_and_bad_truncation():
    choices = r"\['auto', 'exact', 'exact-symbolic', 'structured', 'truncated'\]"
    with pytest.raises(OptionError, match=rf"sigma must be one of {choices}, got 'kron'"):
        make_sigma_backend("kron")
    with pytest.raises(OptionError, match="truncation must be an integer >= 1, got 0"):
        make_sigma_backend("truncated", 0)
    with pytest.raises(OptionError, match="truncation must be an integer >= 1, got 2.5"):
        make_sigma_backend("truncated", 2.5)
    with pytest.raises(OptionError, match="truncation must be an integer >= 1, got True"):
        make_sigma_backend("truncated", True)
    with pytest.raises(OptionError, match=f"truncation must be at most {MAX_TRUNCATION}"):
        make_sigma_backend("truncated", MAX_TRUNCATION + 1)
    with pytest.raises(OptionError, match="truncation applies only to sigma='truncated'"):
        make_sigma_backend("exact", 10)


def test_backend_defaults_and_labels():
    assert resolve_truncation("exact", None) is None
    assert resolve_truncation("truncated", None) == DEFAULT_TRUNCATION == 400
    assert make_sigma_backend("exact").label() == "exact"
    assert make_sigma_backend("truncated", 25).label() == "truncated(t_p=25)"


def _dense_series(ref, p, q, t):
    """``Σ_{j<=t} L^j(M∘W)`` on the full 2n×2n matrix, ``L(X) = M∘(Φ X Φ')``, summed here."""
    M = ref.mask(p, q)
    Y = M * ref.W
    total = Y.copy()
    for _ in range(t):
        Y = M * (ref.Phi @ Y @ ref.Phi.T)
        total = total + Y
    return total


def test_truncated_graph_is_sx_for_the_smallest_games_and_mx_above(games):
    backend = make_sigma_backend("truncated", 5)
    assert backend.graph_symbol(SX_MAX_N) is ca.SX and backend.graph_symbol(SX_MAX_N + 1) is ca.MX
    assert (games["pe"].n, games["n3"].n) == (SX_MAX_N, SX_MAX_N + 1)
    for which, kind in [("pe", "SX"), ("n3", "MX")]:
        graphs = cost_model(games[which], "truncated", 5).graphs
        assert graphs.symbol is getattr(ca, kind)
        for f in (graphs.Sigma, graphs.J1, graphs.grad_J2, graphs.hess_J1, graphs.kkt):
            assert f.is_a(f"{kind}Function"), (which, f.name())
    # The SX graph's size is bounded by its instructions; the MX graph has none, only its work.
    sx, mx = backend.estimate(SX_MAX_N), backend.estimate(SX_MAX_N + 1)
    assert sx.instructions > 0 and mx.instructions == 0 and mx.flops > sx.flops > 0


@pytest.mark.parametrize("which", ["pe", "n3"])
@pytest.mark.parametrize("symbol", [ca.SX, ca.MX])
def test_the_series_is_the_same_in_both_graph_types(games, which, symbol):
    """One loop for both types: its Σ^(t_p) in SX and in MX is the dense sum (pursuit-evasion's
    operator has exact zeros, the n = 3 game's is dense)."""
    game, t = games[which], 30
    ref = reference(game)
    p, q = symbol.sym("p"), symbol.sym("q")
    S = make_sigma_backend("truncated", t).build(discretize(game), p, q)
    assert isinstance(S, symbol) and S.shape == (2 * game.n, 2 * game.n)
    f = ca.Function("S", [p, q], [S])
    for a, b in [(0.3, 0.6), (0.8, 0.2)]:
        assert ref.rho(a, b) < 0.9
        want = _dense_series(ref, a, b, t)
        np.testing.assert_allclose(
            np.array(f(a, b)), want, rtol=SERIES_RTOL, atol=SERIES_RTOL * np.abs(want).max()
        )


def test_mx_truncated_costs_and_derivatives_match_the_dense_series(n3_game):
    """n = 3: the MX graph's Σ, J1 and J2 are the dense series', its gradients and Hessians
    the central differences of the dense J1, J2."""
    game, t = n3_game, 40
    ref = reference(game)
    cm = cost_model(game, "truncated", t)
    assert cm.graphs.symbol is ca.MX

    def costs(p, q):
        base = ref.J_tilde_star + float(np.sum(ref.Lambda_tilde * _dense_series(ref, p, q, t)))
        return np.array(
            [
                base + ref.c * (game.lambda11 * (1 - p) + game.lambda12 * (1 - q)),
                base - ref.c * (game.lambda21 * (1 - p) + game.lambda22 * (1 - q)),
            ]
        )

    h, hh = FD_STEP, FD_HESSIAN_STEP
    for p, q in [(0.3, 0.6), (0.7, 0.5)]:
        assert ref.rho(p, q) < 0.9
        ev = cm.evaluate(p, q, derivatives=True)
        want = _dense_series(ref, p, q, t)
        np.testing.assert_allclose(ev.Sigma, want, rtol=SERIES_RTOL, atol=SERIES_RTOL * np.abs(want).max())
        np.testing.assert_allclose([ev.J1, ev.J2], costs(p, q), rtol=SERIES_RTOL)
        grad = np.array(
            [(costs(p + h, q) - costs(p - h, q)) / (2 * h), (costs(p, q + h) - costs(p, q - h)) / (2 * h)]
        ).T  # rows: J1, J2
        np.testing.assert_allclose(np.array([ev.grad_J1, ev.grad_J2]), grad, rtol=FD_RTOL, atol=FD_RTOL)
        c0 = costs(p, q)
        d_pp = (costs(p + hh, q) - 2 * c0 + costs(p - hh, q)) / hh**2
        d_qq = (costs(p, q + hh) - 2 * c0 + costs(p, q - hh)) / hh**2
        d_pq = (
            costs(p + hh, q + hh) - costs(p + hh, q - hh) - costs(p - hh, q + hh) + costs(p - hh, q - hh)
        ) / (4 * hh**2)
        for i, H in enumerate((ev.hess_J1, ev.hess_J2)):
            want_H = np.array([[d_pp[i], d_pq[i]], [d_pq[i], d_qq[i]]])
            np.testing.assert_allclose(
                H, want_H, rtol=FD_HESSIAN_RTOL, atol=FD_HESSIAN_RTOL * np.abs(want_H).max()
            )
