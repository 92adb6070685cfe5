"""The stacked first-order conditions: natural residuals, the free-coordinate Newton step
and the KKTSystem of a cost model, against the reference's derivatives and equilibrium."""

from __future__ import annotations

import numpy as np
import pytest

from model import Game, cost_model
from nash.kkt import KKT_TOL, KKTSystem, cost_scale, free_coordinates, natural_residuals, newton_step
from tests.helpers import scalar_kwargs
from tests.reference import reference, reference_equilibrium

#: First-order map from the graph against the reference's docs/model.md §6 derivatives.
F_RTOL = 1e-9


def test_natural_residual_is_zero_exactly_at_kkt_points():
    x = np.array([0.0, 1.0, 0.5])
    np.testing.assert_array_equal(natural_residuals(x, [2.0, -3.0, 0.0]), 0.0)  # outward at bounds, 0 inside
    np.testing.assert_allclose(natural_residuals(x, [-0.25, 0.5, 0.1]), [0.25, 0.5, 0.1])
    # Never larger than the distance the projected step would move, at most to the bound.
    np.testing.assert_allclose(natural_residuals([0.2], [5.0]), [0.2])


def test_free_coordinates_leave_out_bounds_held_by_F():
    x = np.array([0.0, 1.0, 0.0, 0.3])
    F = np.array([1.0, -1.0, -1.0, 2.0])  # held, held, pushed inwards, interior
    assert free_coordinates(x, F) == [2, 3]


def test_newton_step_solves_on_the_free_coordinates():
    F = np.array([1.0, 2.0])
    JF = np.array([[2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_allclose(newton_step(F, JF, [0, 1]), np.linalg.solve(JF, -F), rtol=1e-15)
    np.testing.assert_allclose(newton_step(F, JF, [1]), [0.0, -2.0 / 3.0], rtol=1e-15)
    np.testing.assert_array_equal(newton_step(F, JF, []), [0.0, 0.0])
    assert newton_step(F, np.zeros((2, 2)), [0, 1]) is None


def test_cost_scale():
    assert cost_scale(0.5, -0.2) == 1.0
    assert cost_scale(-150.0, 20.0) == 150.0
    assert cost_scale(float("nan"), 3.0) == 1.0


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_first_order_map_matches_the_reference(games, which):
    game = games[which]
    system, ref = KKTSystem(cost_model(game)), reference(game)
    ps, qs = np.array([0.3, 0.5, 0.7]), np.array([0.6, 0.5, 0.2])
    Fg, scale = system.grid(ps, qs)
    for k, (p, q) in enumerate(zip(ps, qs)):
        G = ref.gradients(p, q)
        want = np.array([G[0, 0], -G[1, 1]])
        np.testing.assert_allclose(system.F(p, q), want, rtol=F_RTOL, atol=F_RTOL * np.abs(G).max())
        np.testing.assert_allclose(Fg[:, k], want, rtol=F_RTOL, atol=F_RTOL * np.abs(G).max())
        np.testing.assert_allclose(scale[k], max(1.0, *np.abs(ref.costs(p, q))), rtol=1e-12)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_reference_equilibrium_is_a_kkt_point_and_others_are_not(games, which):
    game = games[which]
    system = KKTSystem(cost_model(game))
    p, q = reference_equilibrium(game)
    assert system.natural_residual(p, q) <= KKT_TOL
    ok, why = system.accept(p, q, True, "converged")
    assert ok, why
    assert system.natural_residual(p + 1e-3, q) > KKT_TOL
    ok, why = system.accept(p + 1e-3, q, True, "converged")
    assert not ok and "residual" in why


def test_accept_refuses_unconverged_and_inadmissible_points(scalar_game):
    system = KKTSystem(cost_model(scalar_game))
    ok, why = system.accept(0.4, 0.5, False, "Maximum_Iterations_Exceeded")
    assert not ok and "did not converge" in why
    assert reference(scalar_game).rho(0.97, 0.5) >= 1
    ok, why = system.accept(0.97, 0.5, True, "converged")
    assert not ok and "outside the admissible set" in why


@pytest.mark.parametrize("offset", [1e-3, 1e-5, 1e-7])
def test_distance_estimate_is_the_distance_to_the_equilibrium(scalar_game, offset):
    system = KKTSystem(cost_model(scalar_game))
    p, q = reference_equilibrium(scalar_game)
    # A Newton step: its error is quadratic in the distance.
    np.testing.assert_allclose(
        system.distance_estimate(p + offset, q - offset), offset, rtol=10 * offset + 1e-6
    )


def test_polish_lands_on_the_reference_equilibrium(scalar_game):
    system = KKTSystem(cost_model(scalar_game))
    p, q = reference_equilibrium(scalar_game)
    np.testing.assert_allclose(system.polish(p + 1e-6, q - 1e-6)[:2], (p, q), atol=1e-12)


def test_polish_puts_a_coordinate_held_by_its_bound_on_the_bound():
    """lambda11 = 0.5: player 1 always transmits at the equilibrium (p = 0, F1 > 0)."""
    game = Game(**scalar_kwargs(lambda11=0.5))
    system = KKTSystem(cost_model(game))
    ref = reference(game)
    q = ref.best_response(2, 0.0).x
    assert ref.best_response(1, q).x == 0.0
    p_pol, q_pol, _ = system.polish(1e-9, q + 1e-7)
    assert p_pol == 0.0
    np.testing.assert_allclose(q_pol, q, atol=1e-10)


def test_relative_residual_is_scale_invariant(scalar_game):
    """G x100 and every lambda x1e4 multiply both costs by 1e4: the same relative residual."""
    scaled = scalar_game.replace(
        G=100 * scalar_game.G, lambda11=2.5e5, lambda12=1.7e5, lambda21=2.5e5, lambda22=1.5e5
    )
    a, b = KKTSystem(cost_model(scalar_game)), KKTSystem(cost_model(scaled))
    for p, q in [(0.3, 0.6), (0.39, 0.52)]:
        np.testing.assert_allclose(b.natural_residual(p, q), a.natural_residual(p, q), rtol=1e-6)


@pytest.mark.parametrize("start", [(0.4, 0.5), (0.9, 0.0), (0.1, 0.9)])
def test_predictor_reaches_the_reference_equilibrium(scalar_game, start):
    """Projected Newton steps from grid points of the screening, including one next to the
    edge of D (p = 0.9, rho = 0.99), land on the equilibrium to rounding."""
    point = KKTSystem(cost_model(scalar_game)).predict(*start)
    assert point is not None and point.residual <= 1e-12
    np.testing.assert_allclose([point.p, point.q], reference_equilibrium(scalar_game), atol=1e-10)


def test_predictor_gives_up_instead_of_returning_a_point_outside_D():
    """h = 2 leaves a thin admissible cross along the axes and no KKT point in it: no prediction."""
    game = Game(**scalar_kwargs(h=2.0))
    system = KKTSystem(cost_model(game))
    for start in [(0.0, 0.0), (0.0, 0.002), (0.5, 0.5)]:
        assert system.predict(*start) is None


def test_kkt_point_fields_agree_with_the_first_order_map(pe_game):
    system = KKTSystem(cost_model(pe_game))
    pt = system.at(0.6, 0.7)
    ref = reference(pe_game)
    np.testing.assert_allclose(pt.F, system.F(0.6, 0.7), rtol=1e-13)
    J1, J2 = ref.costs(0.6, 0.7)
    np.testing.assert_allclose([pt.J1, pt.J2], [J1, J2], rtol=1e-11)
    d = pt.newton_step()
    np.testing.assert_allclose(d, -np.linalg.solve(pt.jacobian, pt.F), rtol=1e-12)
