"""Costs J1, J2: structure, conventions, AD derivatives against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_game

from model import CostModel, ProbabilityError, cost_model, discretize, steady_state_covariance

FD_STEP = 1e-5
GRAD_RTOL = 1e-6
HESS_RTOL = 1e-5


def fd_grad(f, p, q, h=FD_STEP):
    return np.array([(f(p + h, q) - f(p - h, q)) / (2 * h), (f(p, q + h) - f(p, q - h)) / (2 * h)])


def dense_costs(game, p, q):
    """J1, J2 from a numpy solve, independent of the CasADi graph."""
    em = discretize(game)
    S = steady_state_covariance(em, p, q)
    base = em.J_tilde_star + np.trace(em.Lambda_tilde @ S)
    c = game.cost_scale
    return (base + c * (game.lambda11 * (1 - p) + game.lambda12 * (1 - q)),
            base - c * (game.lambda21 * (1 - p) + game.lambda22 * (1 - q)))


@pytest.mark.parametrize("sigma,t", [("exact", None), ("truncated", 400)])
@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_gradients_and_hessians_match_finite_differences(sigma, t, which, scalar_game, pe_game):
    game = {"scalar": scalar_game, "pe": pe_game, "n3": random_game(2, n=3)}[which]
    cm = cost_model(game, sigma, t)
    for p, q in [(0.3, 0.6), (0.5, 0.5), (0.7, 0.2)]:
        ev = cm.evaluate(p, q, derivatives=True)
        if not ev.admissible:
            continue
        for k, J in ((1, lambda a, b: dense_costs(game, a, b)[0]), (2, lambda a, b: dense_costs(game, a, b)[1])):
            grad = getattr(ev, f"grad_J{k}")
            ref = fd_grad(J, p, q)
            np.testing.assert_allclose(grad, ref, rtol=GRAD_RTOL, atol=1e-6 * max(1, np.abs(ref).max()))
            hess = getattr(ev, f"hess_J{k}")
            gfun = getattr(cm, f"grad_J{k}")
            Href = np.column_stack(fd_grad(lambda a, b, g=gfun: np.array([float(v) for v in g(a, b)]), p, q))
            np.testing.assert_allclose(hess, Href, rtol=HESS_RTOL, atol=1e-5 * max(1, np.abs(Href).max()))
            np.testing.assert_allclose(hess, hess.T, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_costs_match_dense_computation(which, scalar_game, pe_game):
    game = {"scalar": scalar_game, "pe": pe_game}[which]
    cm = cost_model(game)
    for p, q in [(0.2, 0.3), (0.4, 0.5), (0.8, 0.8)]:
        ev = cm.evaluate(p, q)
        ref1, ref2 = dense_costs(game, p, q)
        np.testing.assert_allclose([ev.J1, ev.J2], [ref1, ref2], rtol=1e-12)


def test_cost_difference_is_the_transmission_terms(scalar_game):
    cm = cost_model(scalar_game)
    p, q = 0.3, 0.6
    ev = cm.evaluate(p, q)
    g = scalar_game
    expected = g.lambda11 * (1 - p) + g.lambda12 * (1 - q) + g.lambda21 * (1 - p) + g.lambda22 * (1 - q)
    np.testing.assert_allclose(ev.J1 - ev.J2, expected, rtol=1e-12)


def test_cost_per_time_scales_transmission_costs_by_one_over_h(scalar_game):
    step = cost_model(scalar_game).evaluate(0.3, 0.6)
    timed_game = scalar_game.replace(cost_per="time")
    timed = cost_model(timed_game).evaluate(0.3, 0.6)
    g = scalar_game
    extra = (1 / g.h - 1) * (g.lambda11 * 0.7 + g.lambda12 * 0.4)
    np.testing.assert_allclose(timed.J1 - step.J1, extra, rtol=1e-10)
    np.testing.assert_allclose(timed.Sigma, step.Sigma, rtol=1e-14)


def test_cross_costs_change_values_not_derivatives_in_own_variable(scalar_game):
    a = cost_model(scalar_game).evaluate(0.3, 0.6, derivatives=True)
    b = cost_model(scalar_game.replace(lambda12=-40.0, lambda21=3.0)).evaluate(0.3, 0.6, derivatives=True)
    np.testing.assert_allclose(a.grad_J1[0], b.grad_J1[0], rtol=1e-12)
    np.testing.assert_allclose(a.grad_J2[1], b.grad_J2[1], rtol=1e-12)
    assert a.J1 != b.J1


def test_monte_carlo_error_covariance_matches_sigma(scalar_game):
    """Simulate the randomised schedules on the discretised error model."""
    em = discretize(scalar_game)
    p, q = 0.5, 0.6
    rng = np.random.default_rng(1)
    chains, steps = 4000, 300
    # W is rank-deficient (both errors see the same noise, Ḡ = [G; G]): use a symmetric square root.
    w, V = np.linalg.eigh(em.W)
    L = V * np.sqrt(np.clip(w, 0.0, None))
    e = np.zeros((chains, 2))
    for _ in range(steps):
        e = e @ em.Phi.T + rng.standard_normal((chains, 2)) @ L.T
        e[:, 0] *= rng.random(chains) < p   # player 1 transmits with probability 1 - p
        e[:, 1] *= rng.random(chains) < q
    emp = e.T @ e / chains
    ref = steady_state_covariance(em, p, q)
    # Standard error of a second moment of 4000 samples is about 2.5% of its size.
    np.testing.assert_allclose(emp, ref, rtol=0.12)


@pytest.mark.parametrize("value", [-0.1, 1.01, float("nan"), float("inf"), "x", None, True])
def test_probabilities_outside_unit_interval_are_rejected(scalar_game, value):
    cm = cost_model(scalar_game)
    with pytest.raises(ProbabilityError, match="p must be a number in \\[0, 1\\]"):
        cm.evaluate(value, 0.5)
    with pytest.raises(ProbabilityError, match="q must be a number in \\[0, 1\\]"):
        cm.evaluate(0.5, value)


def test_functions_are_named_with_named_io(scalar_game):
    cm = CostModel(scalar_game)
    assert cm.J1.name() == "J1" and cm.J1.name_in() == ["p", "q"] and cm.J1.name_out() == ["J1"]
    assert cm.grad_J2.name_out() == ["dJ2_dp", "dJ2_dq"]
    assert cm.hess_J1.size_out(0) == (2, 2)
    # The first-order map is in the complementarity problem's sign: F = [dJ1/dp, -dJ2/dq].
    F, _JF = cm.kkt(0.4, 0.5)
    np.testing.assert_allclose(np.array(F).ravel(),
                               [float(cm.grad_J1(0.4, 0.5)[0]), -float(cm.grad_J2(0.4, 0.5)[1])])
