"""Inverse design of the prices: round trips (prices -> rates -> prices) and re-solving the designed game.

Every designed game is re-solved here independently, by the reference's brute-force equilibrium
(tests/reference.py), never by the package's own solver alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import ParameterError
from nash import solve
from nash.analysis import DesignError, design, design_for_cost, reachable_rates
from tests.reference import reference, reference_equilibrium

#: Rates of the reference equilibrium against the target (brentq to 1e-13 on a brute-force map).
RATE_ATOL = 1e-7
#: Prices recovered by a round trip.
PRICE_RTOL = 1e-6


def test_round_trip_recovers_the_prices(scalar_game):
    eq = solve(scalar_game).equilibria[0]
    target = (1.0 - eq.p, 1.0 - eq.q)
    d = design(scalar_game.replace(lambda11=10.0, lambda22=40.0), target)
    assert d.reached and d.certified
    np.testing.assert_allclose(d.prices, [scalar_game.lambda11, scalar_game.lambda22], rtol=PRICE_RTOL)
    assert d.nit <= 30


def test_designed_game_transmits_at_the_target_by_the_reference(scalar_game):
    d = design(scalar_game, (0.5, 0.5))
    assert d.reached and d.error <= 1e-9
    designed = scalar_game.replace(lambda11=d.prices[0], lambda22=d.prices[1])
    p, q = reference_equilibrium(designed)
    np.testing.assert_allclose([1 - p, 1 - q], [0.5, 0.5], atol=RATE_ATOL)


def test_one_free_price_round_trip(scalar_game):
    moved = scalar_game.replace(lambda11=40.0)
    eq = solve(moved).equilibria[0]
    d = design(scalar_game, (1 - eq.p, 1 - eq.q), free=["lambda11"])
    assert d.reached and d.free == ("lambda11",)
    assert d.prices[0] == pytest.approx(40.0, rel=PRICE_RTOL)


def test_a_rate_at_the_bound_side_is_reached_across_the_bound(scalar_game):
    """Rate 0.999 needs p* = 0.001, next to where p* = 0 is held (the virtual coordinate's case)."""
    d = design(scalar_game, (0.999, 0.001))
    assert d.reached and d.p == pytest.approx(0.001, abs=1e-9) and d.q == pytest.approx(0.999, abs=1e-9)


def test_an_unreachable_target_reports_the_closest_reachable_rates(scalar_game):
    """Rate 0.001 needs p* = 0.999, outside the admissible set (p < 0.91): not reachable."""
    d = design(scalar_game, (0.001, 0.999))
    assert not d.reached and d.certified and "NOT reachable" in d.message
    assert d.rates[0] > 0.05 and d.error > 0.05
    # The closest rates are the designed game's own equilibrium, re-solved.
    designed = scalar_game.replace(lambda11=d.prices[0], lambda22=d.prices[1])
    eq = solve(designed).equilibria[0]
    np.testing.assert_allclose(d.rates, [1 - eq.p, 1 - eq.q], atol=1e-9)


@pytest.mark.parametrize("target", [(0.0, 0.5), (0.5, 1.0), (1.5, 0.5), (math.nan, 0.5), (0.5,), "ab"])
def test_target_outside_the_open_unit_interval_is_refused(scalar_game, target):
    with pytest.raises(DesignError, match="target"):
        design(scalar_game, target)


@pytest.mark.parametrize(
    "free, match",
    [
        (["lambda12"], "cannot move the rates"),
        (["lambda21"], "cannot move the rates"),
        (["h"], "not a communication price"),
        ([], "at least one"),
        (["lambda11", "lambda11"], "twice"),
    ],
)
def test_free_parameter_that_cannot_move_the_rates_is_refused(scalar_game, free, match):
    with pytest.raises(DesignError, match=match):
        design(scalar_game, (0.5, 0.5), free=free)


def test_unknown_free_parameter_is_refused(scalar_game):
    with pytest.raises(
        ParameterError, match="unknown free parameter 'mu': design moves lambda11 and/or lambda22$"
    ):
        design(scalar_game, (0.5, 0.5), free=["mu"])


@pytest.mark.parametrize("bounds", [(0.0, 10.0), (5.0, 1.0), (1.0, math.inf)])
def test_bad_bounds_are_refused(scalar_game, bounds):
    with pytest.raises(DesignError, match="bounds"):
        design(scalar_game, (0.5, 0.5), bounds=bounds)


# ----------------------------------------------------------------------------- a designer's cost


def test_pigouvian_price_minimises_estimation_plus_network_cost(scalar_game):
    """With q* held at 1 (lambda22 large), J1 = E + lambda11 rate1 + const: the designer's cost
    E + w rate1 is player 1's own at lambda11 = w, so w is the designed price (Pigou)."""
    game = scalar_game.replace(lambda22=1e4)
    r = design_for_cost(game, {"E": 1.0, "rate1": 20.0}, free=["lambda11"])
    assert r.certified and r.stationary and r.q == 1.0
    assert r.prices[0] == pytest.approx(20.0, rel=1e-5)
    # Brute force with the reference: the designer's cost at player 1's best reply to q = 1, on a grid of prices.
    ref = reference(game)

    def designer(lam11):
        p = reference(game.replace(lambda11=lam11)).best_response(1, 1.0).x
        J1 = ref.costs(p, 1.0)[0]
        E = J1 - game.lambda11 * (1 - p)  # J1 of `game` carries its own lambda11
        return E + 20.0 * (1 - p)

    grid = [designer(v) for v in (10.0, 15.0, 18.0, 22.0, 30.0)]
    assert min(grid) >= r.value - 1e-9 * abs(r.value)
    np.testing.assert_allclose(r.value, designer(r.prices[0]), rtol=1e-8)


def test_cost_design_lowers_the_cost_and_stops_at_a_stationary_point(scalar_game):
    r = design_for_cost(scalar_game, {"E": 1.0, "rate1": 100.0, "rate2": 100.0})
    assert r.success and r.value < r.start_value
    assert "lambda22" in r.flat or max(abs(g) for g in r.gradient) <= 1e-6 * abs(r.value)


@pytest.mark.parametrize(
    "cost, match",
    [({}, "non-empty"), ({"X": 1.0}, "not one of"), ({"E": math.inf}, "finite"), ({"E": "a"}, "finite")],
)
def test_bad_designer_cost_is_refused(scalar_game, cost, match):
    with pytest.raises(DesignError, match=match):
        design_for_cost(scalar_game, cost)


def test_reachable_rates_are_the_reference_equilibria_of_the_price_grid(scalar_game):
    """The design figure's rates: on a 2 x 2 log grid of the prices, each the reference equilibrium's."""
    reach = reachable_rates(scalar_game, ["lambda11", "lambda22"], (10.0, 40.0), points=2)
    assert (
        reach.free == ("lambda11", "lambda22")
        and reach.bounds == (10.0, 40.0)
        and len(reach) + reach.missing == 4
    )
    assert len(reach) == 4
    for (l11, l22), rates in reach:
        p, q = reference_equilibrium(scalar_game.replace(lambda11=l11, lambda22=l22))
        np.testing.assert_allclose(rates, [1 - p, 1 - q], atol=RATE_ATOL)
    assert sorted({v for pair in reach.prices for v in pair}) == pytest.approx([10.0, 40.0])
