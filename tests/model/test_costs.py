"""Costs J1, J2: against the reference's formulas (docs/model.md §5, §6), conventions, AD derivatives
against finite differences, the first-order map's sign, and the admissibility flag."""

from __future__ import annotations

import json

import numpy as np
import pytest

from model import CostModel, InadmissibleError, ProbabilityError, cost_model
from tests.reference import reference

#: Costs from the graph and from the reference: both are a dense solve of an
#: O(1)-conditioned system plus a trace; rounding only.
COST_RTOL = 1e-10
#: AD derivatives against the reference's docs/model.md §6 formula (the derivative of Σ∞ from a
#: second solve with another right-hand side): rounding only.
GRAD_RTOL = 1e-9
#: Central differences of the reference costs with step 1e-5: truncation h^2 |J'''| / 6
#: and rounding eps |J| / h, both about 1e-9 relative to |J'| ~ 10-100.
FD_STEP = 1e-5
FD_GRAD_RTOL = 1e-6
FD_HESS_RTOL = 1e-5

POINTS = [(0.3, 0.6), (0.5, 0.5), (0.7, 0.2)]


def fd_grad(f, p, q, h=FD_STEP):
    return np.array([(f(p + h, q) - f(p - h, q)) / (2 * h), (f(p, q + h) - f(p, q - h)) / (2 * h)])


@pytest.mark.slow
@pytest.mark.parametrize(
    "which, sigma, t",
    [
        ("scalar", "exact", None),
        ("pe", "exact", None),
        ("n3", "exact", None),
        ("scalar", "truncated", 400),
        ("pe", "truncated", 400),
        # n3 with t_p = 400 is left out: its graph has about 4e5 instructions (8 s to build and
        # differentiate) and the series' derivatives are those of the same code at n = 1 and 2.
    ],
)
def test_gradients_and_hessians_match_finite_differences(sigma, t, which, games):
    game = games[which]
    cm, ref = cost_model(game, sigma, t), reference(game)
    for p, q in POINTS:
        assert ref.rho(p, q) < 0.9  # the t_p = 400 series is exact to rounding here
        ev = cm.evaluate(p, q, derivatives=True)
        assert ev.admissible
        for k in (1, 2):
            grad = getattr(ev, f"grad_J{k}")
            want = fd_grad(lambda a, b, k=k: ref.costs(a, b)[k - 1], p, q)
            np.testing.assert_allclose(grad, want, rtol=FD_GRAD_RTOL, atol=1e-6 * max(1, np.abs(want).max()))
            hess = getattr(ev, f"hess_J{k}")
            gfun = getattr(cm, f"grad_J{k}")
            Href = np.column_stack(
                fd_grad(lambda a, b, g=gfun: np.array([float(v) for v in g(a, b, cm.theta)]), p, q)
            )
            np.testing.assert_allclose(hess, Href, rtol=FD_HESS_RTOL, atol=1e-5 * max(1, np.abs(Href).max()))
            np.testing.assert_allclose(hess, hess.T, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_gradients_match_the_derivative_of_the_stein_equation(games, which):
    game = games[which]
    cm, ref = cost_model(game), reference(game)
    for p, q in POINTS:
        ev = cm.evaluate(p, q, derivatives=True)
        want = ref.gradients(p, q)
        np.testing.assert_allclose(
            np.vstack([ev.grad_J1, ev.grad_J2]), want, rtol=GRAD_RTOL, atol=GRAD_RTOL * np.abs(want).max()
        )


@pytest.mark.parametrize("sigma,t", [("exact", None), ("truncated", 400)])
@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_costs_match_the_reference(games, which, sigma, t):
    game = games[which]
    cm, ref = cost_model(game, sigma, t), reference(game)
    # Points with rho < 0.95: there the t_p = 400 series equals the limit to rounding
    # (near the edge it does not; the exact backend is tested there below).
    points = [(p, q) for p, q in [(0.2, 0.3), (0.4, 0.5), (0.8, 0.8), (0.0, 1.0)] if ref.rho(p, q) < 0.95]
    assert len(points) >= 3
    for p, q in points:
        ev = cm.evaluate(p, q)
        np.testing.assert_allclose([ev.J1, ev.J2], ref.costs(p, q), rtol=COST_RTOL)


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_exact_costs_match_the_reference_near_the_edge(games, which):
    game = games[which]
    cm, ref = cost_model(game), reference(game)
    for level in (0.99, 0.999):
        p = ref.edge(1, 0.5, 0.5, 1.0, level)
        ev = cm.evaluate(p, 0.5)
        # Conditioning 1/(1 - rho) = 1e3 at most.
        np.testing.assert_allclose([ev.J1, ev.J2], ref.costs(p, 0.5), rtol=1e3 * COST_RTOL)


@pytest.mark.parametrize("cost_per", ["step", "time"])
def test_cost_difference_is_the_transmission_terms(scalar_game, cost_per):
    game = scalar_game.replace(cost_per=cost_per)
    c = 1.0 if cost_per == "step" else 1.0 / game.h
    p, q = 0.3, 0.6
    ev = cost_model(game).evaluate(p, q)
    g = game
    expected = c * (g.lambda11 * (1 - p) + g.lambda12 * (1 - q) + g.lambda21 * (1 - p) + g.lambda22 * (1 - q))
    np.testing.assert_allclose(ev.J1 - ev.J2, expected, rtol=1e-12)


def test_cost_per_time_scales_transmission_costs_by_one_over_h(scalar_game):
    step = cost_model(scalar_game).evaluate(0.3, 0.6)
    timed_game = scalar_game.replace(cost_per="time")
    timed = cost_model(timed_game).evaluate(0.3, 0.6)
    g = scalar_game
    extra = (1 / g.h - 1) * (g.lambda11 * 0.7 + g.lambda12 * 0.4)
    np.testing.assert_allclose(timed.J1 - step.J1, extra, rtol=1e-10)
    np.testing.assert_allclose(timed.Sigma, step.Sigma, rtol=1e-14)
    np.testing.assert_allclose([timed.J1, timed.J2], reference(timed_game).costs(0.3, 0.6), rtol=COST_RTOL)


def test_cross_costs_change_values_not_derivatives_in_own_variable(scalar_game):
    a = cost_model(scalar_game).evaluate(0.3, 0.6, derivatives=True)
    b = cost_model(scalar_game.replace(lambda12=-40.0, lambda21=3.0)).evaluate(0.3, 0.6, derivatives=True)
    np.testing.assert_allclose(a.grad_J1[0], b.grad_J1[0], rtol=1e-12)
    np.testing.assert_allclose(a.grad_J2[1], b.grad_J2[1], rtol=1e-12)
    assert abs(a.J1 - b.J1) > 1.0 and abs(a.J2 - b.J2) > 1.0


def test_monte_carlo_error_covariance_matches_sigma(scalar_game):
    """Simulate the randomised schedules on the reference's discretised error model."""
    ref = reference(scalar_game)
    p, q = 0.5, 0.6
    rng = np.random.default_rng(1)
    chains, steps = 4000, 300
    # W is rank-deficient (both errors see the same noise, Ḡ = [G; G]): use a symmetric square root.
    w, V = np.linalg.eigh(ref.W)
    L = V * np.sqrt(np.clip(w, 0.0, None))
    e = np.zeros((chains, 2))
    for _ in range(steps):
        e = e @ ref.Phi.T + rng.standard_normal((chains, 2)) @ L.T
        e[:, 0] *= rng.random(chains) < p  # player 1 transmits with probability 1 - p
        e[:, 1] *= rng.random(chains) < q
    emp = e.T @ e / chains
    got = cost_model(scalar_game).evaluate(p, q).Sigma
    # Standard error of a second moment of 4000 samples is about 2.5% of its size.
    np.testing.assert_allclose(emp, got, rtol=0.12)


@pytest.mark.parametrize("value", [-0.1, 1.01, float("nan"), float("inf"), "x", None, True])
def test_probabilities_outside_unit_interval_are_rejected(scalar_game, value):
    cm = cost_model(scalar_game)
    with pytest.raises(ProbabilityError, match="p must be a number in \\[0, 1\\]"):
        cm.evaluate(value, 0.5)
    with pytest.raises(ProbabilityError, match="q must be a number in \\[0, 1\\]"):
        cm.evaluate(0.5, value)


def test_rho_at_least_one_is_detected(scalar_game):
    cm = cost_model(scalar_game, "exact")
    assert reference(scalar_game).rho(0.95, 0.5) >= 1  # independent check: outside D
    ev = cm.evaluate(0.95, 0.5, derivatives=True)
    assert not ev.admissible and np.isnan(ev.J1) and np.isnan(ev.J2) and ev.rho >= 1
    assert np.isnan(ev.Sigma).all() and np.isnan(ev.grad_J1).all() and np.isnan(ev.hess_J2).all()
    with pytest.raises(InadmissibleError, match=r"rho\(p, q\) = 1\.0\d+ >= 1"):
        cm.evaluate(0.95, 0.5, strict=True)
    tr = cost_model(scalar_game, "truncated").evaluate(0.95, 0.5)
    assert not tr.admissible and tr.truncation_bound == float("inf")
    d = ev.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["admissible"] is False and d["J1"] is None and d["Sigma"] is None
    assert "NOT ADMISSIBLE" in ev.format()


def test_evaluation_text_and_dict(scalar_game):
    ev = cost_model(scalar_game, "truncated", 25).evaluate(0.4, 0.5)
    text = ev.format(J_tilde_star=reference(scalar_game).J_tilde_star)
    assert "J1 =" in text and "J2 =" in text and "truncation bound" in text and "Sigma_inf" in text
    d = ev.to_dict()
    json.dumps(d, allow_nan=False)
    np.testing.assert_allclose(d["Sigma"], reference(scalar_game).Sigma(0.4, 0.5), rtol=1e-8)


def test_functions_are_named_with_named_io(scalar_game):
    cm = CostModel(scalar_game)
    assert cm.J1.name() == "J1" and cm.J1.name_in() == ["p", "q", "theta"] and cm.J1.name_out() == ["J1"]
    assert cm.grad_J2.name_out() == ["dJ2_dp", "dJ2_dq"]
    assert cm.hess_J1.size_out(0) == (2, 2)


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_first_order_map_is_in_the_complementarity_sign(games, which):
    """cm.kkt returns F = [dJ1/dp, -dJ2/dq] (player 1 minimises J1, player 2 minimises -J2)
    and its Jacobian; checked against the reference's derivatives and finite differences."""
    game = games[which]
    cm, ref = cost_model(game), reference(game)
    for p, q in POINTS:
        F, JF = (np.array(v) for v in cm.kkt(p, q, cm.theta))
        G = ref.gradients(p, q)
        np.testing.assert_allclose(
            F.ravel(), [G[0, 0], -G[1, 1]], rtol=GRAD_RTOL, atol=GRAD_RTOL * np.abs(G).max()
        )

        def Fref(a, b):
            g = ref.gradients(a, b)
            return np.array([g[0, 0], -g[1, 1]])

        JF_fd = np.column_stack(
            [
                (Fref(p + FD_STEP, q) - Fref(p - FD_STEP, q)) / (2 * FD_STEP),
                (Fref(p, q + FD_STEP) - Fref(p, q - FD_STEP)) / (2 * FD_STEP),
            ]
        )
        np.testing.assert_allclose(JF, JF_fd, rtol=FD_HESS_RTOL, atol=FD_HESS_RTOL * np.abs(JF_fd).max())
