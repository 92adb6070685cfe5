"""Best responses against the reference's brute-force grid search (numpy costs, no CasADi,
no IPOPT), the cases where none exists, the paper's Algorithm 1, and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from model import Game, OptionError, ProbabilityError
from nash import best_response
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference, reference_equilibrium

#: The package polishes with IPOPT (tol 1e-12 on the scaled gradient), the reference
#: with a root of its own derivative: both are accurate to ~1e-12 (measured <= 2e-13).
BR_XTOL = 1e-8
#: A best response's value may not exceed the brute-force optimum by more than rounding.
BR_FTOL = 1e-10

#: A two-state game found by a reference search: against p = 0, the admissible q form
#: [0, 0.0483...], and player 2's J2 grows without bound as rho -> 1 at the upper end.
UPPER_EDGE_GAME = {
    "A": [[1.8793773487183998, -0.5725852457349179], [0.20746591356283486, -1.5330543167467736]],
    "B1": [[-1.2531331287645449], [1.3285259609313695]],
    "B2": [[-0.9428027674786568, 0.5306751740014318], [-0.06177085735139875, -1.0445489576875715]],
    "G": [[-0.34824927418715956, -0.5142336346467203], [-0.4873658684579376, 0.753608210927443]],
    "Q": 2.7881522149715874 * np.eye(2),
    "R1": 1.9062629685191264,
    "R2": 1.3720563587315904 * np.eye(2),
    "lambda11": 21.951981378026193,
    "lambda12": 0.0,
    "lambda21": 0.0,
    "lambda22": 38.37291861039604,
    "h": 0.01,
}


def _own(br):
    """The objective the player minimises (J1, or -J2) at the package's answer."""
    return br.J if br.player == 1 else -br.J


@pytest.mark.parametrize("method", ["ipopt", "newton"])
@pytest.mark.parametrize("player, against", [(1, 0.2), (1, 0.7), (2, 0.3), (2, 0.85)])
@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_best_response_matches_brute_force_grid(which, player, against, games, method):
    game = games[which]
    br = best_response(game, player, against, method)
    assert br.success, br.message
    ref = reference(game)
    want = ref.best_response(player, against)
    assert _own(br) <= want.f + BR_FTOL * abs(want.f)
    np.testing.assert_allclose(br.x, want.x, atol=BR_XTOL)
    np.testing.assert_allclose(_own(br), ref.objective(player, br.x, against), rtol=1e-12)
    np.testing.assert_allclose(br.rho, ref.rho_own(player, br.x, against), rtol=1e-9)


@pytest.mark.parametrize("method", ["ipopt", "newton"])
@pytest.mark.parametrize("seed", [2, 5, 11])
def test_best_response_on_random_games(seed, method):
    game = random_game(seed, n=2)
    ref = reference(game)
    for player in (1, 2):
        br = best_response(game, player, 0.4, method)
        want = ref.best_response(player, 0.4)
        assert br.success and not want.at_edge, br.message
        assert _own(br) <= want.f + BR_FTOL * max(1.0, abs(want.f))
        np.testing.assert_allclose(br.x, want.x, atol=BR_XTOL)


def test_truncated_backend_best_response_is_the_exact_one_inside_D(scalar_game):
    """At rho ~ 0.6 the t_p = 400 series equals Sigma_inf to rounding, so the best responses agree."""
    br = best_response(scalar_game, 1, 0.5, sigma="truncated")
    assert br.success and br.sigma == "truncated" and br.truncation == 400
    np.testing.assert_allclose(br.x, reference(scalar_game).best_response(1, 0.5).x, atol=BR_XTOL)


def test_best_response_on_the_lower_bound_of_the_box(scalar_game):
    """Against p = 0.85 player 2 always transmits (q = 0): J2 falls as q grows from 0."""
    ref = reference(scalar_game)
    br = best_response(scalar_game, 2, 0.85)
    assert br.success and br.x == 0.0 and br.active_bound == "lower"
    d = ref.own_derivative(2, 0.0, 0.85)  # derivative of -J2 in q
    assert d > 0 and ref.best_response(2, 0.85).x == 0.0
    # CasADi's sign: the multiplier of an active lower bound is minus the derivative.
    np.testing.assert_allclose(br.multiplier, -d, rtol=1e-6)


def test_best_response_whose_unconstrained_minimum_would_leave_D():
    """With a very expensive transmission player 1 wants p as high as possible; past the
    edge of D the plain linear solve still returns numbers, lower than the true optimum."""
    game = Game(**scalar_kwargs(lambda11=2000.0))
    ref = reference(game)
    br = best_response(game, 1, 0.5)
    assert br.success and br.rho < 1
    _lo, hi = br.interval
    assert br.x < hi
    want = ref.best_response(1, 0.5)
    assert not want.at_edge
    np.testing.assert_allclose(br.x, want.x, atol=BR_XTOL)
    # Outside D the formula's "cost" (a finite linear solve) is lower: a naive search would take it.
    outside = np.linspace(hi + 1e-3, 1.0, 50)
    assert all(ref.rho(x, 0.5) >= 1 for x in outside)
    assert min(ref.formula_costs(x, 0.5)[0] for x in outside) < br.J


def _falls_towards(ref, player, y, edge, width, inward):
    """The reference objective along a geometric approach to ``edge`` from inside D."""
    xs = edge + inward * width * 10.0 ** -np.arange(1, 7)
    assert all(ref.rho_own(player, x, y) < 1 for x in xs)
    return ref.objectives(player, xs, y)


def test_best_response_that_does_not_exist_at_a_lower_edge_is_reported():
    game = random_game(8)
    br = best_response(game, 2, 1.0)
    assert not br.success and br.status == "no_minimiser"
    assert br.edge is not None and "no best response" in br.message
    # Here rho falls as q grows, so D is [edge, 1] and the edge is the lower end.
    lo, hi = br.interval
    assert br.edge == lo and lo > 0 and hi == 1.0
    ref = reference(game)
    ((rlo, rhi),) = ref.admissible_interval_ends(2, 1.0)
    np.testing.assert_allclose([lo, hi], [rlo, rhi], atol=1e-7)
    f = _falls_towards(ref, 2, 1.0, br.edge, hi - lo, +1.0)
    assert np.all(np.diff(f) < 0)  # -J2 keeps falling, i.e. J2 keeps growing, towards the edge
    assert f[-1] < ref.objectives(2, np.linspace(lo, hi, 401)[1:], 1.0).min()


def test_best_response_that_does_not_exist_at_an_upper_edge_is_reported():
    game = Game(**UPPER_EDGE_GAME)
    br = best_response(game, 2, 0.0)
    assert not br.success and br.status == "no_minimiser" and "no best response" in br.message
    lo, hi = br.interval
    assert br.edge == hi and lo == 0.0 and hi < 1.0
    ref = reference(game)
    ((rlo, rhi),) = ref.admissible_interval_ends(2, 0.0)
    np.testing.assert_allclose([lo, hi], [rlo, rhi], atol=1e-7)
    assert ref.rho_own(2, hi + 1e-6, 0.0) >= 1
    f = _falls_towards(ref, 2, 0.0, br.edge, hi - lo, -1.0)
    assert np.all(np.diff(f) < 0)
    assert f[-1] < ref.objectives(2, np.linspace(lo, hi, 401)[:-1], 0.0).min()
    assert ref.best_response(2, 0.0).at_edge


@pytest.mark.parametrize("method", ["ipopt", "newton"])
def test_no_admissible_point_is_no_best_response(method):
    game = random_game(3)
    assert all(reference(game).rho(0.5, x) >= 1 for x in np.linspace(0, 1, 101))
    br = best_response(game, 2, 0.5, method)
    assert not br.success and br.status == "no_admissible_point"
    assert math.isnan(br.x) and math.isnan(br.J)
    assert "no admissible q against p = 0.5" in br.message


def test_ipopt_failure_is_recorded_and_the_bracket_refined_by_newton(scalar_game):
    br = best_response(scalar_game, 1, 0.5, options={"ipopt_options": {"ipopt.max_iter": 1}})
    assert br.status.startswith("Maximum_Iterations_Exceeded -> newton")
    want = reference(scalar_game).best_response(1, 0.5)
    assert br.success and abs(br.x - want.x) <= 1e-7


#: Scalar games whose global best response of player 1 lies in a steep valley next to the
#: edge of D, where IPOPT alone stalled: (id, game, opponent, what makes it hard).
STEEP_CASES = [
    (
        "monotone-to-box-bound",
        {
            "A": -0.30416376781513543,
            "B1": 1.4892161286271512,
            "B2": 0.7156604256138404,
            "G": 3.0950665974954576,
            "Q": 2.168941564336443,
            "R1": 0.9059712357260088,
            "R2": 0.6227520780667444,
            "lambda11": 53.94351767711638,
            "lambda12": 0.0,
            "lambda21": 0.0,
            "lambda22": 1.9897051607574312,
            "h": 0.01,
            "cost_per": "time",
        },
        1.0,
        (
            "J1(., q=1) falls monotonically on [0, 1] (dJ1/dp(1) = -1873, rho(1, 1) = 0.994 < 1), so the best "
            "response is the box bound p = 1, where IPOPT stopped with Search_Direction_Becomes_Too_Small"
        ),
    ),
    (
        "box-bound-beside-a-local-minimum",
        {
            "A": -0.2586182877964278,
            "B1": 0.6345734071497258,
            "B2": 0.45293015226176475,
            "G": 0.695868483663904,
            "Q": 1.6641058526098649,
            "R1": 2.269617515492018,
            "R2": 1.231513989923673,
            "lambda11": 25.2422084747175,
            "lambda12": 0.0,
            "lambda21": 0.0,
            "lambda22": 48.38150533423027,
            "h": 0.01,
            "cost_per": "step",
        },
        1.0,
        (
            "the global best response is the box bound p = 1 (J1 = 1.5579, rho = 0.995), beside a local "
            "minimum near p = 0.99 (J1 = 1.587); IPOPT failed from the bound"
        ),
    ),
    (
        "narrow-interior-valley",
        {
            "A": -0.6689872487585489,
            "B1": 0.924951884825332,
            "B2": 1.658696090153352,
            "G": 3.1526011579307656,
            "Q": 0.6674969281535599,
            "R1": 0.6162327447278672,
            "R2": 1.984841207421991,
            "lambda11": 29.24510340779411,
            "lambda12": 0.0,
            "lambda21": 0.0,
            "lambda22": 1.0468540282517118,
            "h": 0.01,
            "cost_per": "time",
        },
        0.75,
        (
            "J1(., q=0.75) has a smooth interior minimum at p = 0.996534 (J1 = 24.749, rho = 0.99665), 1e-3 "
            "wide, where IPOPT hit Maximum_Iterations_Exceeded from every start"
        ),
    ),
]


@pytest.mark.parametrize("kwargs, against", [pytest.param(k, a, id=i) for i, k, a, _ in STEEP_CASES])
def test_steep_cases_have_a_best_response_inside_D(kwargs, against):
    """The premise of the next test, by brute force: a minimiser exists and lies inside D."""
    game = Game(**kwargs)
    ref = reference(game)
    want = ref.best_response(1, against, 4001)
    assert not want.at_edge and ref.rho(want.x, against) < 1
    if want.x == 1.0:
        assert ref.own_derivative(1, 1.0, against) < 0  # the bound is active: J1 still falls there
    else:
        assert abs(ref.own_derivative(1, want.x, against)) <= 1e-6 * abs(want.f)


@pytest.mark.parametrize("method", ["ipopt", "newton"])
@pytest.mark.parametrize("kwargs, against", [pytest.param(k, a, id=i) for i, k, a, _ in STEEP_CASES])
def test_steep_best_responses_near_the_edge_of_the_box_are_found(kwargs, against, method):
    game = Game(**kwargs)
    want = reference(game).best_response(1, against, 4001)
    br = best_response(game, 1, against, method)
    assert br.success, br.message
    assert br.J <= want.f + BR_FTOL * abs(want.f)
    np.testing.assert_allclose(br.x, want.x, atol=1e-7)


# ----------------------------------------------------------------- Algorithm 1 (pgd)


def test_pgd_best_response_stops_when_the_gradient_is_below_one(scalar_game):
    """Alg. 1 with eta = kappa = 1e-4 stops once eta |grad| <= kappa."""
    br = best_response(scalar_game, 1, 0.5, method="pgd", options={"x0": 0.9})
    assert br.success and br.status == "converged" and br.method == "pgd"
    grad = reference(scalar_game).own_derivative(1, br.x, 0.5)
    assert abs(grad) <= 1.0 + 1e-6
    # Not at the minimiser: Alg. 1 stops O(1e-2) short of it.
    assert abs(br.x - reference(scalar_game).best_response(1, 0.5).x) > 1e-4


def test_pgd_best_response_reports_max_iter(scalar_game):
    br = best_response(scalar_game, 1, 0.5, method="pgd", options={"x0": 0.5, "max_iter": 1})
    assert not br.success and br.status == "max_iter"
    assert "no convergence" in br.message


def test_pgd_best_response_that_leaves_the_admissible_set_is_reported():
    """With lambda11 = 2000 the gradient steps from p = 0.85 overshoot the edge (p ~ 0.9) to
    the box bound p = 1, outside D, where the cost formula means nothing (on the exact costs: the
    paper's truncated series, pgd's default backend, is a polynomial that goes on past the edge)."""
    game = Game(**scalar_kwargs(lambda11=2000.0))
    br = best_response(game, 1, 0.5, "pgd", "exact", options={"x0": 0.85, "eta": 1e-3})
    assert not br.success and br.status == "left_admissible_set"
    assert "left the admissible set" in br.message
    assert reference(game).rho(br.x, 0.5) >= 1
    assert np.isnan(br.J)


def test_result_dict_and_text(scalar_game):
    br = best_response(scalar_game, 2, 0.4)
    d = br.to_dict()
    json.dumps(d)
    assert d["success"] is True and d["player"] == 2 and d["interval"] == list(br.interval)
    assert "best response q =" in br.format()
    fail = best_response(scalar_game, 1, 0.5, method="pgd", options={"max_iter": 1})
    assert "FAILED (max_iter)" in fail.format()


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize("value", [1.5, -0.1, float("nan"), "x", None, True])
def test_opponent_probability_outside_unit_interval(scalar_game, value):
    with pytest.raises(ProbabilityError, match="opponent must be a number in \\[0, 1\\]"):
        best_response(scalar_game, 1, value)


@pytest.mark.parametrize("player", [0, 3, "1", True, 1.5, None])
def test_player_must_be_one_or_two(scalar_game, player):
    with pytest.raises(OptionError, match="player must be 1 or 2"):
        best_response(scalar_game, player, 0.5)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (
            {"method": "brent"},
            OptionError,
            r"method must be one of \['ipopt', 'newton', 'pgd'\], got 'brent'",
        ),
        ({"method": None}, OptionError, "method must be one of"),
        (
            {"sigma": "dense"},
            OptionError,
            r"sigma must be one of \['auto', 'exact', 'exact-symbolic', 'structured', 'truncated'\], got 'dense'",
        ),
        ({"sigma": "truncated", "truncation": 0}, OptionError, "truncation must be an integer >= 1, got 0"),
        ({"sigma": "truncated", "truncation": 2.5}, OptionError, "truncation must be an integer >= 1"),
        ({"truncation": 25}, OptionError, "truncation applies only to sigma='truncated'"),
        ({"scan": 2}, OptionError, "scan must be an integer >= 3, got 2"),
        ({"scan": 10.0}, OptionError, "scan must be an integer >= 3"),
        ({"method": "pgd", "x0": 1.5}, ProbabilityError, r"x0 must be a number in \[0, 1\]"),
        ({"method": "pgd", "x0": "a"}, ProbabilityError, r"x0 must be a number in \[0, 1\]"),
        ({"method": "pgd", "eta": 0.0}, OptionError, "eta must be a positive number, got 0.0"),
        ({"method": "pgd", "eta": float("inf")}, OptionError, "eta must be a positive number"),
        ({"method": "pgd", "kappa": -1e-4}, OptionError, "kappa must be a positive number"),
        ({"method": "pgd", "kappa": "small"}, OptionError, "kappa must be a positive number"),
        ({"method": "pgd", "max_iter": 0}, OptionError, "max_iter must be an integer >= 1, got 0"),
        ({"method": "pgd", "max_iter": 10.5}, OptionError, "max_iter must be an integer >= 1"),
        ({"ipopt_options": "max_iter=5"}, OptionError, "ipopt_options must be a dict"),
        ({"ipopt_options": {1: 2}}, OptionError, "ipopt_options must be a dict"),
        (
            {"ipopt_options": {"ipopt.max_iter": [1]}},
            OptionError,
            "ipopt_options values must be numbers or strings",
        ),
        ({"ipopt_options": {"ipopt.no_such_option": 1}}, OptionError, "ipopt_options were rejected"),
    ],
)
def test_bad_options_are_rejected_naming_the_option(scalar_game, kwargs, error, match):
    # The method's own options go in options=; the rest are arguments of best_response.
    own = {k: v for k, v in kwargs.items() if k not in ("method", "sigma", "truncation")}
    args = {k: v for k, v in kwargs.items() if k in ("method", "sigma", "truncation")}
    with pytest.raises(error, match=match):
        best_response(scalar_game, 1, 0.5, **args, options=own or None)


@pytest.mark.parametrize(
    "method, options, match",
    [
        ("ipopt", {"x0": 0.5}, "method 'ipopt' has no option 'x0'; its options: scan, ipopt_options"),
        ("newton", {"ipopt_options": {}}, "method 'newton' has no option 'ipopt_options'; its options: scan"),
        ("pgd", {"scan": 41}, "method 'pgd' has no option 'scan'; its options: x0, eta, kappa, max_iter"),
    ],
)
def test_an_option_of_another_method_is_refused_listing_the_methods_own(scalar_game, method, options, match):
    with pytest.raises(OptionError, match=match):
        best_response(scalar_game, 1, 0.5, method, options=options)


@pytest.mark.parametrize(
    "game, player, y, side",
    [("scalar", 1, 0.5, "upper"), (8, 2, 1.0, "lower")],
    ids=["upper edge, interior minimiser", "lower edge, objective falling towards it"],
)
def test_an_iterative_backend_approaches_an_edge_of_D_point_by_point_and_stops_at_its_first_failure(
    scalar_game, monkeypatch, game, player, y, side
):
    """On a backend whose solves are iterative the scan points nearer an edge of D than HELD_WITHIN of
    the width are evaluated one at a time towards it; after the first that fails only the edge itself
    is tried, and the points between count as unevaluated.  The answer is the whole scan's: on the
    scalar game's upper edge the reference's dense best response; where the objective falls towards
    the lower edge of random game 8 (no best response there), "edge_unresolved", never a success."""
    from model import admissible_intervals, cost_model
    from nash.best_response.problem import PlayerProblem
    from nash.best_response.sampling import HELD_WITHIN

    game = scalar_game if game == "scalar" else random_game(game)
    ((lo, hi),) = admissible_intervals(cost_model(game).error_model, player, y)
    edge, inwards = (hi, -1.0) if side == "upper" else (lo, 1.0)
    assert 0.0 < edge < 1.0
    near = 0.5e-4 * (hi - lo)  # fails at offsets 1e-5 .. 1e-8 and at the edge itself
    scan, calls = PlayerProblem.scan, []

    def failing_near_the_edge(self, xs, y):
        calls.append(np.array(xs, dtype=float))
        fs = np.array(scan(self, xs, y), dtype=float)
        fs[np.abs(np.asarray(xs) - edge) < near] = np.nan
        return fs

    monkeypatch.setattr(PlayerProblem, "scan", failing_near_the_edge)
    whole = best_response(game, player, y)
    assert len(calls) == 1 and whole.unevaluated == 5
    calls.clear()
    monkeypatch.setattr(type(cost_model(game).backend), "iterative", True)
    res = best_response(game, player, y)
    assert not np.any(np.abs(calls[0] - edge) < HELD_WITHIN * (hi - lo))
    held = calls[1:]
    assert [len(c) for c in held] == [1, 1, 1, 1]  # offsets 1e-3 and 1e-4, 1e-5 fails, then the edge
    d = (np.concatenate(held) - edge) * inwards  # distances to the edge, decreasing
    assert np.all(np.diff(d[:3]) < 0) and d[2] < near and d[3] == 0.0
    assert res.unevaluated == 5 and res.status == whole.status and res.x == whole.x
    if side == "upper":
        assert res.success
        np.testing.assert_allclose(res.x, reference(game).best_response(player, y).x, atol=1e-6)
    else:
        assert not res.success and res.status == "edge_unresolved" and "may lie among them" in res.format()


def test_scanned_points_that_cannot_be_evaluated_are_counted_and_said(scalar_game, monkeypatch):
    """A scan value that is not finite inside the admissible set (a Sigma_inf solve that did not converge next
    to an edge of D) is left out of the search, and the result and the certificate say how many."""
    from nash.best_response.problem import PlayerProblem
    from nash.certificate import certify

    scan = PlayerProblem.scan

    def scan_with_a_hole(self, xs, y):
        fs = np.array(scan(self, xs, y), dtype=float)
        fs[-2:] = np.nan  # the two points nearest the upper end
        return fs

    monkeypatch.setattr(PlayerProblem, "scan", scan_with_a_hole)
    q = 0.5
    res = best_response(scalar_game, 1, q)
    want = reference(scalar_game).best_response(1, q)
    assert res.success and res.unevaluated == 2
    np.testing.assert_allclose(res.x, want.x, atol=1e-6)
    assert "2 scanned point(s) next to an edge of D could not be evaluated" in res.format()
    assert res.to_dict()["unevaluated"] == 2
    cert = certify(scalar_game, *reference_equilibrium(scalar_game))
    assert cert.unevaluated == (2, 2) and cert.to_dict()["unevaluated"] == [2, 2]
    assert "could not evaluate 2 (player 1) and 2 (player 2) of their points" in cert.reason
