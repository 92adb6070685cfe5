"""Gradient inspection: four independent derivative sources, expressions, graph sizes, C code, CLI."""

from __future__ import annotations

import json
import re
import runpy
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import EXAMPLES, random_game

from model import (
    InadmissibleError,
    OptionError,
    ProbabilityError,
    admissible_intervals,
    cost_model,
    discretize,
    spectral_radius,
)
from nash.cli import main
from nash.gradient import SOURCES, discrepancy, inspect_gradients
from nash.symbolic import CodegenError, export_c_code, expression_string, graph_stats, symbolic_expressions

SCALAR = str(EXAMPLES / "scalar.toml")

# Tolerances, all in the metric of `discrepancy` (|a - b| / max(1, |a|, |b|)).
#
# AD on the exact graph, the dense Sylvester solve and AD on the t_p = 400 series
# differ only by rounding: each is a few hundred flops on O(1)-conditioned
# systems (measured <= 1e-14).  The series' own truncation error is O(t_p rho^t_p)
# for the derivatives, below 1e-50 at the interior points used here (rho <= 0.8),
# so it does not enter.
EXACT_TOL = 1e-10
# Central differences with h = 1e-6: rounding eps |J| / h ~ 1e-16 * 1e2 / 1e-6 =
# 1e-8 (relative to |J'| >= 1), truncation h^2 |J'''| / 6 ~ 1e-12 (measured <= 3e-9).
FD_GRAD_TOL = 1e-7
# Second differences with h = 1e-4: rounding 4 eps |J| / h^2 ~ 4e-6 absolute, i.e.
# ~1e-7 relative to |H| ~ 10-100, plus truncation h^2 |J''''| / 12; one-sided
# stencils near the box edges have a ~10x larger truncation constant (measured
# <= 3.2e-5 at (0, 1) on the n = 3 game, 5e-7 in the interior).
FD_HESS_TOL = 1e-4

INTERIOR_POINTS = [(0.3, 0.6), (0.5, 0.5), (0.7, 0.2)]


@pytest.fixture(scope="module")
def n3_game():
    return random_game(2, n=3)


def _game(which, scalar_game, pe_game, n3_game):
    return {"scalar": scalar_game, "pe": pe_game, "n3": n3_game}[which]


def _check_agreement(report, exact_tol=EXACT_TOL, fd_grad_tol=FD_GRAD_TOL, fd_hess_tol=FD_HESS_TOL):
    for pair, d in report.discrepancy.items():
        tol = fd_grad_tol if "fd" in pair else exact_tol
        assert d <= tol, (pair, d)
    for pair, d in report.hessian_discrepancy.items():
        tol = fd_hess_tol if "fd" in pair else exact_tol
        assert d <= tol, (pair, d)


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_four_sources_agree_at_interior_points(which, scalar_game, pe_game, n3_game):
    game = _game(which, scalar_game, pe_game, n3_game)
    for p, q in INTERIOR_POINTS:
        report = inspect_gradients(game, p, q)
        assert report.rho <= 0.8  # the premise of EXACT_TOL for the truncated source
        assert set(report.sources) == set(SOURCES)
        assert report.fd_stencil["gradient"] == {"p": "central", "q": "central"}
        _check_agreement(report)
        assert report.max_discrepancy == max(report.discrepancy.values())
        assert len(report.discrepancy) == 6


@pytest.mark.parametrize(
    "which, point, stencil",
    [("scalar", (0.0, 0.4), ("forward", "central")),
     ("scalar", (0.8, 1.0), ("central", "backward")),
     ("pe", (0.0, 1.0), ("forward", "backward")),
     ("n3", (1e-7, 0.999_999_9), ("forward", "backward"))],
)
def test_finite_differences_go_one_sided_at_the_box_edges(which, point, stencil, scalar_game, pe_game, n3_game):
    game = _game(which, scalar_game, pe_game, n3_game)
    report = inspect_gradients(game, *point)
    for part in ("gradient", "hessian"):
        assert (report.fd_stencil[part]["p"], report.fd_stencil[part]["q"]) == stencil
    assert discrepancy(report["ad"].gradient, report["sylvester"].gradient) <= EXACT_TOL
    assert discrepancy(report["ad"].hessians, report["sylvester"].hessians) <= EXACT_TOL
    assert discrepancy(report["ad"].gradient, report["fd"].gradient) <= FD_GRAD_TOL
    assert discrepancy(report["ad"].hessians, report["fd"].hessians) <= FD_HESS_TOL


def test_finite_differences_go_one_sided_at_the_edge_of_the_admissible_set(scalar_game):
    em = discretize(scalar_game)
    q = 0.5
    edge = admissible_intervals(em, 1, q)[0][1]
    p = edge - 5e-5  # the central Hessian stencil (step 1e-4) would cross rho = 1
    assert spectral_radius(em, p + 1e-4, q) >= 1.0 > spectral_radius(em, p, q)
    report = inspect_gradients(scalar_game, p, q)
    assert report.fd_stencil["hessian"]["p"] == "backward"
    assert report.fd_stencil["gradient"]["p"] == "central"
    # Near rho = 1 the derivatives are large and (I - L) ill-conditioned (1 - rho ~ 1e-4).
    assert discrepancy(report["ad"].gradient, report["sylvester"].gradient) <= 1e-8
    assert np.all(np.isfinite(report["fd"].hessians))


def test_hessians_are_symmetric_and_equal_for_both_players(scalar_game, n3_game):
    # The transmission terms are affine in (p, q): J1 and J2 share their curvature.
    for game in (scalar_game, n3_game):
        report = inspect_gradients(game, 0.4, 0.5)
        for name in ("ad", "truncated", "sylvester"):
            d = report[name]
            np.testing.assert_allclose(d.hess_J1, d.hess_J1.T, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(d.hess_J1, d.hess_J2, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cost_per", ["step", "time"])
def test_transmission_terms_have_the_cost_formulas_signs(scalar_game, cost_per):
    game = scalar_game.replace(cost_per=cost_per)
    c = game.cost_scale
    r = inspect_gradients(game, 0.3, 0.6)
    for name in SOURCES:
        d = r[name]
        # dJ1/dp = tr(Λ̃Σ_p) − cλ11 and dJ2/dp = tr(Λ̃Σ_p) + cλ21: the difference is c(λ11 + λ21).
        np.testing.assert_allclose(d.dJ2_dp - d.dJ1_dp, c * (game.lambda11 + game.lambda21), rtol=1e-8)
        np.testing.assert_allclose(d.dJ2_dq - d.dJ1_dq, c * (game.lambda12 + game.lambda22), rtol=1e-8)


def test_truncated_source_departs_near_the_edge_and_converges_with_t_p(scalar_game):
    # At rho = 0.99 the t_p = 400 series still misses a visible part of dΣ∞.
    near_edge = inspect_gradients(scalar_game, 0.9, 0.5)
    assert near_edge.rho > 0.98
    assert near_edge.discrepancy["ad-truncated"] > 1e-3
    assert near_edge.discrepancy["ad-sylvester"] <= EXACT_TOL
    errs = [inspect_gradients(scalar_game, 0.5, 0.5, truncation=t).discrepancy["ad-truncated"]
            for t in (5, 25, 100)]
    assert errs[0] > errs[1] > errs[2] and errs[2] <= EXACT_TOL


def test_report_to_dict_is_json_ready(scalar_game):
    d = inspect_gradients(scalar_game, 0.3, 0.6).to_dict()
    json.dumps(d, allow_nan=False)
    for name in SOURCES:
        assert set(d[name]) == {"dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq"}
        assert np.shape(d["hessian"][name]["J1"]) == (2, 2)
    assert d["t_p"] == 400 and d["fd_step"] == 1e-6


def test_discrepancy_is_relative_above_one_and_absolute_below():
    assert discrepancy([100.0], [101.0]) == pytest.approx(1 / 101)
    assert discrepancy([1e-3], [2e-3]) == pytest.approx(1e-3)


@pytest.mark.parametrize(
    "p, q, error, match",
    [(1.5, 0.5, ProbabilityError, "p must be a number in \\[0, 1\\]"),
     (0.5, float("nan"), ProbabilityError, "q must be"),
     (0.97, 0.5, InadmissibleError, "rho\\(p, q\\) = 1.0\\d+ >= 1.*nothing meaningful to inspect")],
)
def test_bad_points_raise(scalar_game, p, q, error, match):
    with pytest.raises(error, match=match):
        inspect_gradients(scalar_game, p, q)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"fd_step": 0.0}, "fd_step"), ({"fd_hessian_step": 0.5}, "fd_hessian_step"),
     ({"truncation": 0}, "truncation")],
)
def test_bad_options_raise(scalar_game, kwargs, match):
    with pytest.raises(OptionError, match=match):
        inspect_gradients(scalar_game, 0.3, 0.6, **kwargs)


@pytest.mark.parametrize("sigma, t", [("exact", None), ("truncated", 3)])
@pytest.mark.parametrize("which", ["J1", "dJ1_dp"])
def test_expression_strings_are_in_p_and_q(scalar_game, sigma, t, which):
    s = expression_string(scalar_game, which, sigma, t)
    assert re.search(r"\bp\b", s) and re.search(r"\bq\b", s)


def test_symbolic_expressions_evaluate_like_the_cost_model(pe_game):
    ex = symbolic_expressions(pe_game, "truncated", 5)
    f = ca.Function("f", [ex["p"], ex["q"]], [ex["J1"], ex["dJ1_dp"], ex["dJ2_dq"]])
    cm = cost_model(pe_game, "truncated", 5)
    J1, g1, g2 = (float(v) for v in f(0.3, 0.6))
    np.testing.assert_allclose(J1, float(cm.J1(0.3, 0.6)), rtol=1e-14)
    np.testing.assert_allclose(g1, float(cm.grad_J1(0.3, 0.6)[0]), rtol=1e-14)
    np.testing.assert_allclose(g2, float(cm.grad_J2(0.3, 0.6)[1]), rtol=1e-14)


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
            assert f.n_free == 0 and f.symbols == ("p", "q")
    assert exact.truncation is None and stats[1].label == "truncated(t_p=25)"


def _c_compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


@pytest.mark.skipif(_c_compiler() is None, reason="no C compiler")
def test_codegen_round_trip_matches_in_memory_functions(pe_game, tmp_path):
    paths = export_c_code(pe_game, tmp_path / "c")
    assert [p.suffix for p in paths] == [".c", ".h"] and all(p.is_file() for p in paths)
    lib = tmp_path / "libcosts.so"
    subprocess.run([_c_compiler(), "-shared", "-fPIC", "-O1", "-o", str(lib), str(paths[0])],
                   check=True, capture_output=True)
    cm = cost_model(pe_game)
    for name in ("J1", "J2", "grad_J1", "grad_J2", "hess_J1", "hess_J2"):
        ext = ca.external(name, str(lib))
        ref = getattr(cm, name)
        for p, q in [(0.3, 0.6), (0.0, 0.0), (0.8, 0.4)]:
            a, b = ext(p, q), ref(p, q)
            a, b = (a, b) if isinstance(a, tuple) else ((a,), (b,))
            for x, y in zip(a, b):
                np.testing.assert_allclose(np.array(x), np.array(y), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("sub", ["a_file/sub", "a_file"])
def test_codegen_into_unwritable_directory_raises(scalar_game, tmp_path, sub):
    (tmp_path / "a_file").write_text("not a directory")
    with pytest.raises(CodegenError, match="cannot write C code to .*a_file"):
        export_c_code(scalar_game, tmp_path / sub)
    assert issubclass(CodegenError, OptionError)


def test_codegen_rejects_a_name_that_is_not_a_c_identifier(scalar_game, tmp_path):
    with pytest.raises(OptionError, match="C identifier"):
        export_c_code(scalar_game, tmp_path, name="my-costs")


# ---------------------------------------------------------------------- CLI


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_json_has_every_source_and_they_agree(capsys):
    code, out, err = run(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--json")
    assert code == 0, err
    d = json.loads(out)
    for name in SOURCES:
        assert set(d[name]) == {"dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq"}
        assert set(d["hessian"][name]) == {"J1", "J2"}
    for key in ("p", "q", "rho", "t_p", "fd_step", "max_discrepancy", "discrepancy", "graph"):
        assert key in d
    assert d["p"] == 0.3 and d["q"] == 0.6 and d["t_p"] == 400
    assert d["max_discrepancy"] <= FD_GRAD_TOL
    np.testing.assert_allclose(d["ad"]["dJ1_dp"], d["sylvester"]["dJ1_dp"], rtol=EXACT_TOL)


def test_cli_human_readable_table(capsys):
    code, out, _ = run(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--truncation", "50")
    assert code == 0
    assert "dJ1_dp" in out and "sylvester" in out and "truncated(t_p=50)" in out and "max" in out


def test_cli_expr_prints_expressions_and_says_which_t_p(capsys):
    code, out, _ = run(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--expr")
    assert code == 0
    assert "J1, exact backend:" in out and "truncated backend at t_p = 3" in out
    assert "printed at t_p = 3" in out
    code, out, _ = run(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--expr", "--truncation", "2")
    assert code == 0 and "truncated backend at t_p = 2" in out and "printed at" not in out


def test_cli_codegen_writes_files(capsys, tmp_path):
    target = tmp_path / "gen"
    code, out, _ = run(capsys, "gradient", SCALAR, "--p", "0.3", "--q", "0.6", "--codegen", str(target))
    assert code == 0
    assert (target / "ccgame_costs.c").is_file() and (target / "ccgame_costs.h").is_file()
    assert str(target / "ccgame_costs.c") in out


@pytest.mark.parametrize(
    "args, message",
    [(["--p", "1.5", "--q", "0.5"], "--p must be a number in \\[0, 1\\]"),
     (["--p", "0.97", "--q", "0.5"], "outside the admissible set: rho"),
     (["--p", "0.3", "--q", "0.6", "--fd-step", "-1"], "--fd-step"),
     (["--p", "0.3", "--q", "0.6", "--codegen", "{tmp}/a_file/sub"], "cannot write C code to"),
     (["--p", "0.3", "--q", "0.6", "--expr", "--codegen", "{tmp}/a_file"], "not a directory")],
)
def test_cli_bad_input_is_one_line_and_exit_2(capsys, tmp_path, args, message):
    (tmp_path / "a_file").write_text("x")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code, out, err = run(capsys, "gradient", SCALAR, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert re.search(message, lines[0]) and "Traceback" not in err
    assert out == ""


def test_example_runs_headless(monkeypatch, capsys):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns = runpy.run_path(str(Path(EXAMPLES) / "gradient_inspection.py"), run_name="gradient_inspection")
    ns["main"]()
    out = capsys.readouterr().out
    assert "paper's sign (+c*l11)" in out and "p = 0.000000" in out
    assert "certified = True" in out
