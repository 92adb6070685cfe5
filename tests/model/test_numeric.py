"""Evaluation through CasADi's buffer interface gives exactly what a Function call gives."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from model import cost_model
from model.numeric import CSE_MAX_NODES, NumericFunction, flat_function, sx_function


def test_numeric_function_equals_the_function_call(scalar_game):
    cm = cost_model(scalar_game)
    p, q = ca.SX.sym("p"), ca.SX.sym("q")
    out = cm.point.call({"p": p, "q": q})
    flat = flat_function("point_flat", [p, q], [out["J1"], out["J2"], out["F"], out["JF"]], ["p", "q"])
    fast = NumericFunction(flat)
    for pt in [(0.1, 0.2), (0.4, 0.5), (0.8, 0.95)]:
        J1, J2, F, JF = cm.point(*pt)
        want = np.concatenate([[float(J1), float(J2)], np.array(F).ravel(), np.array(JF).ravel(order="F")])
        np.testing.assert_array_equal(fast(*pt), want)


def test_numeric_function_returns_a_copy_and_maps_over_points(scalar_game):
    cm = cost_model(scalar_game)
    mapped = NumericFunction(cm.J1.map(5))
    xs = np.linspace(0.1, 0.5, 5)
    first = mapped(xs, 0.3)
    second = mapped(xs[::-1], 0.3)
    np.testing.assert_array_equal(first, second[::-1])
    np.testing.assert_array_equal(first, [float(cm.J1(x, 0.3)) for x in xs])


def test_numeric_function_needs_one_output(scalar_game):
    with pytest.raises(ValueError, match="one output"):
        NumericFunction(cost_model(scalar_game).costs)


def test_common_subexpression_elimination_keeps_the_values(pe_game):
    cm = cost_model(pe_game)
    p, q = ca.SX.sym("p"), ca.SX.sym("q")
    # Derivatives taken afresh repeat subexpressions that the elimination merges.
    x = ca.vertcat(p, q)
    g = ca.gradient(cm.J1(p, q), x)
    outs = [g, ca.jacobian(g, x)]
    plain = ca.Function("plain", [p, q], outs)
    merged = sx_function("merged", [p, q], outs, ["p", "q"], ["F", "JF"])
    assert ca.n_nodes(ca.veccat(*outs)) <= CSE_MAX_NODES
    assert merged.n_instructions() < plain.n_instructions()
    for pt in [(0.2, 0.3), (0.83, 0.88)]:
        for a, b in zip(plain(*pt), merged(*pt)):
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-13, atol=1e-13)
