"""Evaluation through CasADi's buffer interface gives exactly what a Function call gives."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from model import cost_model
from model.numeric import CSE_MAX_NODES, NumericFunction, flat_function, mapped, sx_function


def test_numeric_function_equals_the_function_call(scalar_game):
    cm = cost_model(scalar_game)
    sym = cm.graphs.symbol  # MX: the exact backend's graph holds an LU node
    p, q, t = sym.sym("p"), sym.sym("q"), sym.sym("theta", 5)
    out = cm.point.call({"p": p, "q": q, "theta": t})
    flat = flat_function(
        "point_flat", [p, q, t], [out["J1"], out["J2"], out["F"], out["JF"]], ["p", "q", "theta"]
    )
    fast = NumericFunction(flat, cm.theta)
    for pt in [(0.1, 0.2), (0.4, 0.5), (0.8, 0.95)]:
        J1, J2, F, JF = cm.point(*pt, cm.theta)
        want = np.concatenate([[float(J1), float(J2)], np.array(F).ravel(), np.array(JF).ravel(order="F")])
        np.testing.assert_array_equal(fast(*pt), want)


def test_numeric_function_returns_a_copy_and_maps_over_points(scalar_game):
    cm = cost_model(scalar_game)
    many = NumericFunction(mapped(cm.J1, 5), cm.theta)
    xs = np.linspace(0.1, 0.5, 5)
    first = many(xs, 0.3)
    second = many(xs[::-1], 0.3)
    np.testing.assert_array_equal(first, second[::-1])
    np.testing.assert_array_equal(first, [float(cm.J1(x, 0.3, cm.theta)) for x in xs])


def test_a_bound_parameter_can_be_rebound(scalar_game):
    """The bound theta is what the evaluation uses: rebinding it moves J1 by c*lambda11*(1-p)."""
    cm = cost_model(scalar_game)
    fast = NumericFunction(cm.J1, cm.theta)
    base = fast(0.4, 0.5)[0]
    theta = np.array(cm.theta)
    theta[0] += 10.0
    fast.bind(theta)
    assert fast(0.4, 0.5)[0] - base == pytest.approx(10.0 * (1 - 0.4), rel=1e-12)
    with pytest.raises(ValueError, match="inputs"):
        NumericFunction(cm.J1, 1, 2, 3, 4)


def test_numeric_function_needs_one_output(scalar_game):
    with pytest.raises(ValueError, match="one output"):
        NumericFunction(cost_model(scalar_game).costs)


def test_common_subexpression_elimination_keeps_the_values(pe_game):
    cm = cost_model(pe_game, "exact-symbolic")  # a scalar graph, as the elimination is for
    p, q = ca.SX.sym("p"), ca.SX.sym("q")
    # Derivatives taken afresh repeat subexpressions that the elimination merges.
    x = ca.vertcat(p, q)
    g = ca.gradient(cm.J1(p, q, ca.DM(cm.theta)), x)
    outs = [g, ca.jacobian(g, x)]
    plain = ca.Function("plain", [p, q], outs)
    merged = sx_function("merged", [p, q], outs, ["p", "q"], ["F", "JF"])
    assert ca.n_nodes(ca.veccat(*outs)) <= CSE_MAX_NODES
    assert merged.n_instructions() < plain.n_instructions()
    for pt in [(0.2, 0.3), (0.83, 0.88)]:
        for a, b in zip(plain(*pt), merged(*pt)):
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-13, atol=1e-13)
