"""Derivatives of equilibria against finite differences of re-solved equilibria."""

from __future__ import annotations

import numpy as np
import pytest

from model import ParameterError, cost_model, with_parameters
from model.parameters import game_parameter
from nash import solve
from nash.equilibrium.mcp import mcp_solver
from nash.kkt import kkt_functions
from nash.sensitivities import SensitivityError, sensitivity

# Central differences of re-solved equilibria: the step is relative to the value.
FD_REL_STEP = 1e-4


def resolved_derivative(game, name):
    """(dp, dq, dJ1, dJ2) by central differences of equilibria solved afresh at value +- step."""
    v = game_parameter(name, game).value(game)
    d = FD_REL_STEP * (abs(v) if v else 1.0)
    ends = []
    for sign in (1, -1):
        res = solve(with_parameters(game, {name: v + sign * d}))
        assert res.success and len(res.equilibria) == 1
        e = res.equilibria[0]
        ends.append(np.array([e.p, e.q, e.J1, e.J2]))
    return (ends[0] - ends[1]) / (2 * d)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_graph_parameters_match_re_solved_equilibria(games, which):
    game = games[which]
    e = solve(game).equilibria[0]
    s = sensitivity(game, e, wrt=["lambda11", "lambda12", "lambda21", "lambda22"])
    assert s.sources == ("graph",) * 4 and s.held == (None, None)
    for k, name in enumerate(s.wrt):
        want = resolved_derivative(game, name)
        got = np.array([s.dp[k], s.dq[k], s.dJ1[k], s.dJ2[k]])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9 * max(1.0, np.abs(want).max()))
    # lambda12 and lambda21 move values, never the equilibrium (module docstring of model.costs).
    assert s.dp[1] == s.dq[1] == s.dp[2] == s.dq[2] == 0.0


def test_parameters_outside_the_graph_match_re_solved_equilibria(scalar_game):
    e = solve(scalar_game).equilibria[0]
    s = sensitivity(scalar_game, e, wrt=["h", "A[0,0]", "Q[0,0]"])
    assert s.sources == ("finite differences",) * 3
    for k, name in enumerate(s.wrt):
        want = resolved_derivative(scalar_game, name)
        got = np.array([s.dp[k], s.dq[k], s.dJ1[k], s.dJ2[k]])
        np.testing.assert_allclose(got, want, rtol=1e-5)


def test_a_coordinate_held_at_a_bound_does_not_move(scalar_game):
    game = with_parameters(scalar_game, {"lambda22": 1000.0})
    e = solve(game).equilibria[0]
    assert e.q == 1.0
    s = sensitivity(game, e, wrt=["lambda11", "lambda22"])
    assert s.held == (None, "upper") and s.degenerate == (False, False)
    np.testing.assert_array_equal(s.dq, [0.0, 0.0])
    want = resolved_derivative(game, "lambda11")
    np.testing.assert_allclose([s.dp[0], s.dJ1[0], s.dJ2[0]], want[[0, 2, 3]], rtol=1e-6)


def test_prediction_lands_near_the_re_solved_equilibrium(scalar_game):
    e = solve(scalar_game).equilibria[0]
    s = sensitivity(scalar_game, e)
    moved = solve(with_parameters(scalar_game, {"lambda11": 26.0, "lambda22": 14.0})).equilibria[0]
    p, q = s.predict({"lambda11": 1.0, "lambda22": -1.0})
    # First order: the error is second order in the 4 % step, far below the step's effect.
    assert max(abs(p - moved.p), abs(q - moved.q)) < 0.05 * max(abs(moved.p - e.p), abs(moved.q - e.q))
    with pytest.raises(SensitivityError, match="no derivative with respect to"):
        s.predict({"h": 0.1})


def test_games_differing_in_the_lambdas_share_graphs_and_solvers(scalar_game):
    other = with_parameters(scalar_game, {"lambda11": 31.0, "lambda21": 3.0})
    a, b = cost_model(scalar_game), cost_model(other)
    assert a.graphs is b.graphs and not np.array_equal(a.theta, b.theta)
    assert kkt_functions(a.graphs) is kkt_functions(b.graphs)
    assert mcp_solver(a.graphs) is mcp_solver(b.graphs)
    # ... while h changes Phi and so the graphs.
    assert cost_model(with_parameters(scalar_game, {"h": 0.02})).graphs is not a.graphs


def test_bad_requests_raise_one_line_errors(scalar_game):
    with pytest.raises(SensitivityError, match="not an equilibrium"):
        sensitivity(scalar_game, (0.2, 0.2))
    e = solve(scalar_game).equilibria[0]
    with pytest.raises(ParameterError, match="unknown parameter 'lamda11'; valid parameters are lambda11"):
        sensitivity(scalar_game, e, wrt=["lamda11"])
    with pytest.raises(ParameterError, match=r"A is 1x1, so the entry \[0,1\] does not exist"):
        sensitivity(scalar_game, e, wrt=["A[0,1]"])
    with pytest.raises(SensitivityError, match="twice"):
        sensitivity(scalar_game, e, wrt=["lambda11", "lambda11"])
    with pytest.raises(SensitivityError, match="pair"):
        sensitivity(scalar_game, 0.3)
