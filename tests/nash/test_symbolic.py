"""The symbolic side: the printed and the SX expressions evaluated against the reference,
graph sizes, and C code that compiles and evaluates like the in-memory Functions."""

from __future__ import annotations

import math
import re
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from model import OptionError, cost_model
from nash.symbolic import (
    EXPRESSION_NAMES,
    CodegenError,
    export_c_code,
    expression_string,
    graph_stats,
    symbolic_expressions,
)
from tests.reference import reference

#: CasADi prints numbers with 6 significant digits; evaluating the printout loses about
#: that much, a little more where the expression divides by a small determinant
#: (measured <= 3e-5 on dJ1/dp of the scalar example).
PRINT_RTOL = 1e-4
#: The SX expressions themselves are the graphs: rounding only.
SX_RTOL = 1e-10
#: Central-difference step for the reference derivative of the truncated series (a
#: polynomial in p, q: truncation error h^2 |J'''| ~ 1e-10).
FD_STEP = 1e-6

POINTS = [(0.3, 0.6), (0.5, 0.5), (0.1, 0.9)]


def _split_top_level(text: str) -> list[str]:
    parts, depth, current = [], 0, []
    for c in text:
        depth += (c == "(") - (c == ")")
        if c == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
        else:
            current.append(c)
    parts.append("".join(current).strip())
    return parts


def evaluate_printout(text: str, p: float, q: float) -> float:
    """Evaluate CasADi's printout ``@1=..., @2=..., expr`` with only ``p`` and ``q`` defined."""
    env = {"p": p, "q": q, "sq": lambda x: x * x, "sqrt": math.sqrt, "fabs": abs, "__builtins__": {}}
    *definitions, final = _split_top_level(text)
    for d in definitions:
        m = re.fullmatch(r"@(\d+)=(.*)", d, re.DOTALL)
        assert m, d
        env[f"_{m.group(1)}"] = eval(re.sub(r"@(\d+)", r"_\1", m.group(2)), env)
    return float(eval(re.sub(r"@(\d+)", r"_\1", final), env))


def _reference_value(game, which, sigma, t, p, q):
    """J1, J2 or a partial from the reference (exact: docs/model.md §6; truncated: differences of its series)."""
    ref = reference(game)
    g, c = game, ref.c

    def costs(a, b):
        if sigma == "exact":
            return ref.costs(a, b)
        base = ref.J_tilde_star + float(np.sum(ref.Lambda_tilde * ref.truncated_Sigma(a, b, t)))
        return (
            base + c * (g.lambda11 * (1 - a) + g.lambda12 * (1 - b)),
            base - c * (g.lambda21 * (1 - a) + g.lambda22 * (1 - b)),
        )

    if which in ("J1", "J2"):
        return costs(p, q)[int(which[1]) - 1]
    k, var = int(which[2]) - 1, which[-1]
    if sigma == "exact":
        return ref.gradients(p, q)[k, 0 if var == "p" else 1]
    h = FD_STEP
    if var == "p":
        return (costs(p + h, q)[k] - costs(p - h, q)[k]) / (2 * h)
    return (costs(p, q + h)[k] - costs(p, q - h)[k]) / (2 * h)


@pytest.mark.parametrize("sigma, t", [("exact", None), ("truncated", 3)])
@pytest.mark.parametrize("which", ["J1", "dJ1_dp"])
@pytest.mark.parametrize("game_name", ["scalar", "pe"])
def test_printed_expressions_evaluate_to_the_reference(games, game_name, which, sigma, t):
    game = games[game_name]
    text = expression_string(game, which, sigma, t)
    for p, q in POINTS:
        np.testing.assert_allclose(
            evaluate_printout(text, p, q), _reference_value(game, which, sigma, t, p, q), rtol=PRINT_RTOL
        )


@pytest.mark.parametrize("sigma, t", [("exact", None), ("truncated", 5)])
@pytest.mark.parametrize("game_name", ["scalar", "pe"])
def test_symbolic_expressions_evaluate_to_the_reference(games, game_name, sigma, t):
    game = games[game_name]
    ex = symbolic_expressions(game, sigma, t)
    assert set(ex) == {"p", "q", *EXPRESSION_NAMES}
    f = ca.Function("f", [ex["p"], ex["q"]], [ex[k] for k in EXPRESSION_NAMES])
    assert f.has_free() is False
    for p, q in POINTS:
        got = [float(v) for v in f(p, q)]
        for name, value in zip(EXPRESSION_NAMES, got):
            want = _reference_value(game, name, sigma, t, p, q)
            # The truncated partials are central differences of the reference: ~1e-8 relative.
            rtol = SX_RTOL if (sigma == "exact" or name in ("J1", "J2")) else 1e-6
            np.testing.assert_allclose(value, want, rtol=rtol, atol=rtol, err_msg=f"{name} at ({p}, {q})")


def test_expression_printing_refuses_large_t_p_and_unknown_names(scalar_game):
    with pytest.raises(OptionError, match="t_p <= 5, got t_p = 25"):
        expression_string(scalar_game, "J1", "truncated", 25)
    with pytest.raises(OptionError, match="which must be one of"):
        expression_string(scalar_game, "J3")


def test_graph_stats_grow_with_t_p(scalar_game):
    stats = [graph_stats(scalar_game, "truncated", t) for t in (5, 25, 100)]
    for name in ("J1", "grad_J1", "hess_J1"):
        nodes = [s[name].n_nodes for s in stats]
        instr = [s[name].n_instructions for s in stats]
        assert nodes[0] < nodes[1] < nodes[2] and instr[0] < instr[1] < instr[2]
    exact = graph_stats(scalar_game, "exact")
    for s in [*stats, exact]:
        for f in s.functions.values():
            assert f.n_free == 0 and {"p", "q"} <= set(f.symbols) <= {"p", "q", "theta"}
    assert exact.truncation is None and stats[1].label == "truncated(t_p=25)"
    # The scalar example's series is an SX graph; the exact backend's, around its LU node, MX.
    assert {f.symbol for s in stats for f in s.functions.values()} == {"SX"}
    assert {f.symbol for f in exact.functions.values()} == {"MX"}
    assert set(exact.to_dict()["functions"]) == {"J1", "J2", "grad_J1", "grad_J2", "hess_J1", "hess_J2"}


def _c_compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


@pytest.mark.skipif(_c_compiler() is None, reason="no C compiler")
def test_codegen_round_trip_matches_in_memory_functions(pe_game, tmp_path):
    paths = export_c_code(pe_game, tmp_path / "c")
    assert [p.suffix for p in paths] == [".c", ".h"] and all(p.is_file() for p in paths)
    lib = tmp_path / "libcosts.so"
    subprocess.run(
        [_c_compiler(), "-shared", "-fPIC", "-O1", "-o", str(lib), str(paths[0])],
        check=True,
        capture_output=True,
    )
    cm = cost_model(pe_game)
    ref = reference(pe_game)
    for name in ("J1", "J2", "grad_J1", "grad_J2", "hess_J1", "hess_J2"):
        ext = ca.external(name, str(lib))
        mem = getattr(cm, name)
        for p, q in [(0.3, 0.6), (0.0, 0.0), (0.8, 0.4)]:
            a, b = ext(p, q, cm.theta), mem(p, q, cm.theta)
            a, b = (a, b) if isinstance(a, tuple) else ((a,), (b,))
            for x, y in zip(a, b):
                np.testing.assert_allclose(np.array(x), np.array(y), rtol=1e-12, atol=1e-12)
    # And the compiled costs are the game's costs.
    J1 = ca.external("J1", str(lib))
    np.testing.assert_allclose(float(J1(0.3, 0.6, cm.theta)), ref.costs(0.3, 0.6)[0], rtol=1e-10)


@pytest.mark.parametrize("sub", ["a_file/sub", "a_file"])
def test_codegen_into_unwritable_directory_raises(scalar_game, tmp_path, sub):
    (tmp_path / "a_file").write_text("not a directory")
    with pytest.raises(CodegenError, match="cannot write C code to .*a_file"):
        export_c_code(scalar_game, tmp_path / sub)
    assert issubclass(CodegenError, OptionError)


def test_codegen_rejects_a_name_that_is_not_a_c_identifier(scalar_game, tmp_path):
    with pytest.raises(OptionError, match="C identifier"):
        export_c_code(scalar_game, tmp_path, name="my-costs")


def test_an_mx_truncated_graph_gives_scalar_expressions_and_says_its_type(n3_game):
    """n = 3: the truncated series' graph is MX; its expressions are the expanded scalar ones and
    evaluate to the reference, and its sizes are reported as MX."""
    t = 2
    stats = graph_stats(n3_game, "truncated", t)
    assert {f.symbol for f in stats.functions.values()} == {"MX"} and "MX: J1 " in stats.format()
    assert stats.to_dict()["functions"]["J1"]["symbol"] == "MX"
    ex = symbolic_expressions(n3_game, "truncated", t)
    assert all(isinstance(ex[k], ca.SX) for k in ("p", "q", *EXPRESSION_NAMES))
    f = ca.Function("f", [ex["p"], ex["q"]], [ex[k] for k in EXPRESSION_NAMES])
    for p, q in POINTS[:2]:
        for name, value in zip(EXPRESSION_NAMES, (float(v) for v in f(p, q))):
            want = _reference_value(n3_game, name, "truncated", t, p, q)
            rtol = SX_RTOL if name in ("J1", "J2") else 1e-6  # the partials: central differences
            np.testing.assert_allclose(value, want, rtol=rtol, atol=rtol, err_msg=f"{name} at ({p}, {q})")
    printed = expression_string(n3_game, "dJ1_dp", "truncated", t)
    np.testing.assert_allclose(
        evaluate_printout(printed, 0.3, 0.6),
        _reference_value(n3_game, "dJ1_dp", "truncated", t, 0.3, 0.6),
        rtol=PRINT_RTOL,
    )


@pytest.mark.skipif(_c_compiler() is None, reason="no C compiler")
def test_codegen_of_an_mx_truncated_graph_matches_in_memory_functions(n3_game, tmp_path):
    cm = cost_model(n3_game, "truncated", 4)
    assert cm.graphs.symbol is ca.MX
    paths = export_c_code(n3_game, tmp_path / "c", "truncated", 4)
    lib = tmp_path / "libcosts.so"
    subprocess.run(
        [_c_compiler(), "-shared", "-fPIC", "-O1", "-o", str(lib), str(paths[0])],
        check=True,
        capture_output=True,
    )
    for name in ("J1", "grad_J2", "hess_J1"):
        ext, mem = ca.external(name, str(lib)), getattr(cm, name)
        for p, q in [(0.3, 0.6), (0.8, 0.4)]:
            a, b = ext(p, q, cm.theta), mem(p, q, cm.theta)
            a, b = (a, b) if isinstance(a, tuple) else ((a,), (b,))
            for x, y in zip(a, b):
                np.testing.assert_allclose(np.array(x), np.array(y), rtol=1e-12, atol=1e-12)
    ref = reference(n3_game)
    base = ref.J_tilde_star + float(np.sum(ref.Lambda_tilde * ref.truncated_Sigma(0.3, 0.6, 4)))
    want = base + ref.c * (n3_game.lambda11 * 0.7 + n3_game.lambda12 * 0.4)
    np.testing.assert_allclose(float(ca.external("J1", str(lib))(0.3, 0.6, cm.theta)), want, rtol=1e-10)
