"""Equilibria by every method, checked against computations that share nothing with the
CasADi graphs or IPOPT: the reference's numpy costs, brute-force best responses and an
equilibrium from brentq on q -> BR2(BR1(q)) - q (tests/reference.py)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from model import Game, OptionError, discretize
from nash import certify, solve
from nash.equilibrium import Equilibrium, pareto_front
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference, reference_equilibrium

EXACT_METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive")
#: Agreement with the reference equilibrium: both sides solve the first-order conditions
#: to ~1e-13 (the reference through roots of its own derivative); iterative stops once
#: the best responses move less than tol = 1e-10.
REF_ATOL = 1e-8
#: Agreement between methods on games without a reference equilibrium.
EQ_ATOL = 1e-6
#: A brute-force deviation may not beat an equilibrium by more than rounding.
GAIN_RTOL = 1e-8


def _no_profitable_deviation(game, p, q, J1, J2, n=2001):
    """Neither brute-force best response (grid of n points, refined) beats the point (up to GAIN_RTOL)."""
    ref = reference(game)
    f1, f2 = ref.best_response(1, q, n).f, ref.best_response(2, p, n).f
    assert f1 >= J1 - GAIN_RTOL * max(1, abs(J1)), ("player 1 gains", J1 - f1)
    assert f2 >= -J2 - GAIN_RTOL * max(1, abs(J2)), ("player 2 gains", -J2 - f2)


@pytest.mark.parametrize("method", EXACT_METHODS)
@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_every_method_finds_the_reference_equilibrium(which, method, games):
    game = games[which]
    res = solve(game, method)
    assert res.success and len(res.equilibria) == 1, res.message
    e = res.equilibria[0]
    assert e.certified and e.certificate.certified
    np.testing.assert_allclose([e.p, e.q], reference_equilibrium(game), atol=REF_ATOL)
    np.testing.assert_allclose([e.J1, e.J2], reference(game).costs(e.p, e.q), rtol=1e-12)
    assert res.best == 0 and res.pareto == (0,)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_no_deviation_on_a_dense_grid_beats_the_equilibrium(which, games):
    game = games[which]
    e = solve(game).equilibria[0]
    ref = reference(game)
    J1, J2 = ref.costs(e.p, e.q)
    grid = np.linspace(0, 1, 4001)
    assert ref.objectives(1, grid, e.q).min() >= J1 - 1e-9 * abs(J1)
    assert ref.objectives(2, grid, e.p).min() >= -J2 - 1e-9 * abs(J2)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 8, 9, 11, 21])
def test_methods_agree_on_random_games(seed):
    game = random_game(seed, n=int(1 + seed % 2))
    ref = solve(game, "mcp")
    assert ref.success, ref.message
    for e in ref.equilibria:
        _no_profitable_deviation(game, e.p, e.q, e.J1, e.J2)
    for method in ("mcp-newton", "iterative", "exhaustive"):
        res = solve(game, method)
        got = sorted((e.p, e.q) for e in res.equilibria)
        want = sorted((e.p, e.q) for e in ref.equilibria)
        assert len(got) == len(want), (method, got, want, res.message)
        np.testing.assert_allclose(got, want, atol=EQ_ATOL)


def test_scaling_all_costs_does_not_change_the_equilibrium(scalar_game):
    """G x100 and every lambda x1e4 multiply both costs by 1e4: the same game."""
    scaled = scalar_game.replace(
        G=100 * scalar_game.G, lambda11=2.5e5, lambda12=1.7e5, lambda21=2.5e5, lambda22=1.5e5
    )
    want = reference_equilibrium(scalar_game)
    for method in EXACT_METHODS:
        res = solve(scaled, method)
        assert res.success, (method, res.message)
        np.testing.assert_allclose([res.equilibria[0].p, res.equilibria[0].q], want, atol=EQ_ATOL)


@pytest.mark.slow
def test_equilibrium_close_to_the_edge_of_D():
    """(p*, q*) = (BR1(1), 1) with rho = 0.996: found by every exact method, confirmed by brute force."""
    game = Game(
        A=0.5842,
        B1=0.9137,
        B2=0.609,
        G=2.4424,
        Q=0.5231,
        R1=0.3756,
        R2=2.952,
        lambda11=64.2196,
        lambda12=0.0,
        lambda21=0.0,
        lambda22=40.36,
        h=0.01,
        cost_per="time",
    )
    ref = reference(game)
    p_ref = ref.best_response(1, 1.0).x
    assert ref.best_response(2, p_ref).x == 1.0 and ref.rho(p_ref, 1.0) > 0.99
    for method in EXACT_METHODS:
        res = solve(game, method)
        assert res.success and len(res.equilibria) == 1, (method, res.message)
        e = res.equilibria[0]
        np.testing.assert_allclose([e.p, e.q], [p_ref, 1.0], atol=1e-7)


def test_kkt_point_that_is_not_an_equilibrium_is_set_aside():
    """The scalar example with costs per unit time: the only KKT point is a local, not a
    global, best response for player 2, so nothing is reported as an equilibrium."""
    game = Game(**scalar_kwargs(cost_per="time"))
    res = solve(game, "mcp")
    assert not res.success and not res.equilibria and "no equilibrium found" in res.message
    (kkt,) = res.rejected
    assert not kkt.certified and "player 2 gains" in kkt.certificate.reason
    # Independent: player 2 is better off at a brute-force deviation.
    ref = reference(game)
    assert -ref.best_response(2, kkt.p).f > ref.costs(kkt.p, kkt.q)[1] + 1.0
    # Alg. 3 stops because a best response does not exist (objective improves towards rho -> 1).
    it = solve(game, "iterative")
    assert not it.success and "no best response" in it.message


def test_random_three_state_game():
    game = random_game(7, n=3)
    res = solve(game, "mcp", starts=4)
    assert res.success and all(e.certified for e in res.equilibria)
    e = res.equilibria[0]
    _no_profitable_deviation(game, e.p, e.q, e.J1, e.J2, n=801)
    newton = solve(game, "mcp-newton", starts=4).equilibria[0]
    np.testing.assert_allclose([newton.p, newton.q], [e.p, e.q], atol=EQ_ATOL)


@pytest.mark.parametrize("changes, bound", [({"lambda11": 0.5}, "p"), ({"lambda22": 0.5}, "q")])
def test_equilibrium_on_the_boundary_when_transmitting_is_cheap(changes, bound):
    """A player whose own transmissions cost little always transmits (probability 0 of not)."""
    game = Game(**scalar_kwargs(**changes))
    ref = reference(game)
    for method in EXACT_METHODS:
        res = solve(game, method)
        assert res.success, (method, res.message)
        e = res.equilibria[0]
        assert getattr(e, bound) == 0.0, (method, e.p, e.q)
        assert e.certified
        _no_profitable_deviation(game, e.p, e.q, e.J1, e.J2)
    # Independent: at the bound the player's derivative points into the box.
    e = solve(game).equilibria[0]
    if bound == "p":
        assert ref.own_derivative(1, 0.0, e.q) > 0
    else:
        assert ref.own_derivative(2, 0.0, e.p) > 0


def test_pgd_lands_near_the_equilibrium_but_is_not_certified(scalar_game):
    res = solve(scalar_game, "pgd", starts=4, seed=3)
    want = reference_equilibrium(scalar_game)
    assert res.sigma == "truncated" and res.truncation == 400
    assert res.success and res.runs and all(r.success for r in res.runs)
    for r in res.runs:
        # Alg. 1 with eta = kappa stops once |gradient| <= 1: the end points scatter by a few 1e-2.
        assert abs(r.p - want[0]) < 0.05 and abs(r.q - want[1]) < 0.05
        assert max(abs(r.p - want[0]), abs(r.q - want[1])) > 1e-4
    assert res.equilibria and not any(e.certified for e in res.equilibria)


def test_pgd_that_never_converges_is_no_success(scalar_game):
    res = solve(scalar_game, "pgd", starts=2, options={"max_iter": 1})
    assert not res.success and not res.equilibria
    assert res.runs and not any(r.success for r in res.runs)


def test_iterative_that_runs_out_of_rounds_is_no_success(scalar_game):
    res = solve(scalar_game, "iterative", options={"max_iter": 1})
    assert not res.success and not res.equilibria and "no equilibrium found" in res.message


def test_without_certification_nothing_is_certified(scalar_game):
    res = solve(scalar_game, "mcp", certify_results=False)
    assert res.equilibria and not any(e.certified for e in res.equilibria)
    assert "NOT certified" in res.message
    np.testing.assert_allclose(
        [res.equilibria[0].p, res.equilibria[0].q], reference_equilibrium(scalar_game), atol=REF_ATOL
    )


def test_explicit_start_points_are_used(scalar_game):
    starts = [(0.3, 0.6), (0.5, 0.5)]
    res = solve(scalar_game, "mcp", starts=starts)
    assert res.success and [tuple(r.start) for r in res.runs][: len(starts)] == starts
    np.testing.assert_allclose(
        [res.equilibria[0].p, res.equilibria[0].q], reference_equilibrium(scalar_game), atol=REF_ATOL
    )


def test_solve_reports_statistics_and_json(scalar_game):
    res = solve(scalar_game, "mcp")
    assert res.nit >= 0 and res.nfev >= 0 and res.solve_time_s > 0 and res.wall_time_s >= res.solve_time_s
    d = res.to_dict()
    json.dumps(d)
    assert {"p", "q", "J1", "J2", "certified", "deviation_gain", "kkt_residual"} <= set(d["equilibria"][0])
    text = res.format("scalar.toml")
    assert "CERTIFIED" in text and "deviation gains" in text and "scalar.toml" in text


def test_mcp_verifies_the_predicted_point_and_skips_starts_that_lead_to_a_known_one(scalar_game):
    """The scalar example screens two starts; the second's Newton predictor lands on the
    equilibrium the first found, so it is not solved again."""
    res = solve(scalar_game, "mcp")
    first, *others = res.runs
    assert first.success and "warm start from the Newton predictor" in first.status and first.nit <= 3
    assert others and all(r.status == "known" and r.success for r in others)
    assert len(res.equilibria) == 1 and res.equilibria[0].found_by == len(res.runs)


@pytest.mark.parametrize("screen", [5, 21])
def test_screening_grid_size_does_not_change_the_equilibrium(scalar_game, screen):
    res = solve(scalar_game, "mcp", screen=screen)
    assert res.success and len(res.equilibria) == 1
    np.testing.assert_allclose(
        [res.equilibria[0].p, res.equilibria[0].q], reference_equilibrium(scalar_game), atol=REF_ATOL
    )


def test_random_admissible_points_lie_in_D_even_when_D_is_thin():
    """h = 2: rho < 1 only within ~1e-3 of the axes; the fallback starts still lie in D."""
    from nash.equilibrium.screening import random_admissible

    game = Game(**scalar_kwargs(h=2.0))
    em, ref = discretize(game), reference(game)
    pts = random_admissible(em, 9, seed=1)
    assert len(pts) == 9 and pts == random_admissible(em, 9, seed=1)
    assert all(ref.rho(p, q) < 1 for p, q in pts)


def test_no_equilibrium_in_a_thin_admissible_set_says_how_far_it_reaches():
    """h = 2 on the scalar example: (0, 0) is always admissible (rho = 0), so the set is not
    empty; no equilibrium is found and the message says where D ends along the axes."""
    game = Game(**scalar_kwargs(h=2.0))
    res = solve(game)
    assert not res.success and not res.equilibria
    assert "no equilibrium found" in res.message and "admissible set reaches p = " in res.message
    assert "empty" not in res.message
    p_end = float(res.message.split("reaches p = ")[1].split(",")[0])
    ref = reference(game)
    assert ref.rho(0.9 * p_end, 0.0) < 1 < ref.rho(1.1 * p_end, 0.0)


def test_pareto_dominance(scalar_game):
    cert = certify(scalar_game, 0.4, 0.5)

    def eq(J1, J2):
        return Equilibrium(0.5, 0.5, J1, J2, replace(cert, J1=J1, J2=J2), 1)

    front, best = pareto_front([eq(10, 5), eq(12, 4), eq(11, 6)])
    assert front == (0, 2) and best is None  # 0 and 2 trade off
    front, best = pareto_front([eq(10, 6), eq(12, 4)])
    assert front == (0,) and best == 0  # lower J1 and higher J2


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"method": "simplex"}, "method must be one of .*mcp-newton"),
        (
            {"sigma": "dense"},
            r"sigma must be one of \['auto', 'exact', 'exact-symbolic', 'structured', 'truncated'\]",
        ),
        ({"truncation": 25}, "truncation applies only to sigma='truncated'"),
        ({"sigma": "truncated", "truncation": 0}, "truncation must be an integer >= 1"),
        ({"starts": 0}, "starts must be an integer >= 1"),
        ({"method": "pgd", "starts": 0}, "starts must be an integer >= 1"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"method": "iterative", "options": {"tol": 0.0}}, "tol must be a positive number"),
        ({"method": "iterative", "options": {"max_iter": 0}}, "max_iter must be an integer >= 1"),
        ({"method": "exhaustive", "options": {"grid": 2}}, "grid must be an integer >= 3"),
        ({"method": "pgd", "options": {"eta": -1.0}}, "eta must be a positive number"),
        ({"method": "pgd", "options": {"kappa": "x"}}, "kappa must be a positive number"),
        ({"method": "pgd", "options": {"epsilon": float("inf")}}, "epsilon must be a positive number"),
        ({"method": "mcp-newton", "options": {"eps0": 0}}, "eps0 must be a positive number"),
        ({"options": {"grid": 11}}, "method 'mcp' has no option 'grid'; its options: none"),
        (
            {"method": "iterative", "options": {"eta": 1}},
            "method 'iterative' has no option 'eta'; its options: tol, max_iter",
        ),
        ({"options": [("grid", 11)]}, "options must be a dict"),
        ({"rtol": 0}, "rtol must be a positive number"),
        ({"screen": 2}, "screen must be an integer >= 3"),
    ],
)
def test_bad_options_are_rejected_naming_the_option(scalar_game, kwargs, match):
    with pytest.raises(OptionError, match=match):
        solve(scalar_game, **kwargs)


def test_the_default_screening_grid_is_coarser_above_fifty_states():
    from nash.equilibrium.screening import screen_grid

    assert [screen_grid(n) for n in (1, 50, 51, 100)] == [11, 11, 6, 6]
