"""The solver comparison: rows, reference, accuracy against the reference and the
truncation bound, NashOpt's optional row, the CLI and the example script."""

from __future__ import annotations

import csv
import importlib
import json
import math
import runpy
import sys

import numpy as np
import pytest
from conftest import EXAMPLES

from model import OptionError, discretize, truncation_bound
from model import DEFAULT_TRUNCATION
from nash import METHODS, certify
from nash.cli import main
from nash.compare import COMPARE_METHODS, DEFAULT_BACKENDS, compare, parse_backend
from nash.compare.peers import NASHOPT_SKIP_NOTE
from nash.output import OutputError
from nash.plot import draw_comparison, plot_comparison

#: Exact-backend methods that must land on the certified reference.
EXACT_METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "scipy-br")
#: Agreement of exact-backend rows with the reference (max-norm in (p, q)).
AGREE_ATOL = 1e-6
#: pgd stops once eta*|gradient| <= kappa, i.e. |gradient| <= 1: its end points
#: are a few 1e-3..1e-2 off, far above this.
PGD_MIN_ERROR = 1e-4
#: Scalar example, t_p = 25: the rigorous bound on ||Sigma_inf - Sigma^(25)||_F at
#: the equilibrium is about 2e-9, and the equilibrium of the truncated game moves
#: by about 1e-8; this tolerance leaves two orders of magnitude.
TRUNC25_ATOL = 1e-6
#: Slack for the accuracy of the computed best responses (relative to |J|).
BR_RTOL = 1e-12

SCALAR = str(EXAMPLES / "scalar.toml")
QUICK = ("--methods", "mcp,scipy-br", "--backends", "exact", "--repeat", "1")


def nashopt_available() -> bool:
    try:
        importlib.import_module("nashopt")
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def full(scalar_game):
    """The full default comparison (every method, every backend) with one timed repeat."""
    return compare(scalar_game, repeat=1, game_name=SCALAR)


# ----------------------------------------------------------------- rows and reference


def test_full_default_run_has_a_row_for_every_method_and_backend(full):
    want = [(m, s, t) for m in COMPARE_METHODS if m != "nashopt" for s, t in DEFAULT_BACKENDS]
    want.append(("nashopt", "exact", None))
    assert [(r.method, r.sigma, r.truncation) for r in full.rows] == want
    assert set(DEFAULT_BACKENDS) == {("exact", None), ("truncated", 25), ("truncated", 100), ("truncated", 400)}
    assert set(METHODS) < set(COMPARE_METHODS) and {"scipy-br", "nashopt"} < set(COMPARE_METHODS)
    for r in full.rows:
        if r.method != "nashopt" or r.success:
            assert len(r.times_s) == 1 and r.wall_time_s == r.times_s[0] and r.wall_time_s > 0
    json.dumps(full.to_dict())   # no numpy scalars left


def test_reference_is_the_certified_mcp_exact_equilibrium(full, scalar_game):
    ref = full.reference
    assert (ref.method, ref.sigma, ref.truncation) == ("mcp", "exact", None)
    assert ref.certified and len(ref.equilibria) == 1
    p, q = ref.equilibria[0]
    assert certify(scalar_game, p, q).certified
    assert full.row("mcp").error == 0.0


@pytest.mark.parametrize("method", EXACT_METHODS)
def test_exact_backend_rows_agree_with_the_reference(full, method):
    r = full.row(method, "exact")
    assert r.success and r.certified, r.notes
    assert r.error <= AGREE_ATOL
    np.testing.assert_allclose([r.p, r.q], full.reference.equilibria[0], atol=AGREE_ATOL)
    assert r.deviation_gain == r.deviation_gain_exact


@pytest.mark.parametrize("sigma, truncation", DEFAULT_BACKENDS)
def test_pgd_is_approximate_on_every_backend(full, sigma, truncation):
    r = full.row("pgd", sigma, truncation)
    assert r.n_found >= 1 and r.error > PGD_MIN_ERROR
    assert not r.certified and r.deviation_gain_exact > 0


@pytest.mark.parametrize("method", [m for m in COMPARE_METHODS if m not in ("pgd", "nashopt")])
def test_truncated_25_rows_are_within_the_truncation_bound(full, scalar_game, method):
    """Against the exact costs, a truncated equilibrium can gain at most what the
    truncation moves the costs: with E = Sigma_inf - Sigma^(t_p) (PSD) and the
    Cauchy-Schwarz bound |tr(Lambda~ E)| <= ||Lambda~||_F ||E||_F <= ||Lambda~||_F B,

        g_i^exact(p, q) <= g_i^trunc(p, q) + ||Lambda~||_F (B(p, q) + B(deviation)).
    """
    r = full.row(method, "truncated", 25)
    assert r.success and r.certified, r.notes
    em = discretize(scalar_game)
    lam = float(np.linalg.norm(em.Lambda_tilde))
    exact = certify(scalar_game, r.p, r.q)
    trunc = certify(scalar_game, r.p, r.q, "truncated", 25)
    b0 = truncation_bound(em, r.p, r.q, 25)
    assert r.truncation_bound == pytest.approx(b0)
    devs = ((exact.best_deviation[0], r.q), (r.p, exact.best_deviation[1]))
    for i, (dp, dq) in enumerate(devs):
        allowed = trunc.deviation_gain[i] + lam * (b0 + truncation_bound(em, dp, dq, 25))
        allowed += BR_RTOL * max(1.0, abs(exact.J1 if i == 0 else exact.J2))
        assert exact.deviation_gain[i] <= allowed
    assert r.error <= TRUNC25_ATOL


def test_truncated_rows_improve_with_t_p(full):
    for method in ("mcp", "mcp-newton", "iterative", "exhaustive"):
        errors = [full.row(method, "truncated", t).error for t in (25, 100, 400)]
        assert errors[0] >= errors[2] and errors[2] <= AGREE_ATOL


def test_table_shows_every_row_and_the_reference(full):
    text = full.format()
    assert "reference: mcp on exact Sigma, certified" in text
    assert "time: median of the timed repeats after one untimed warm-up run" in text
    for r in full.rows:
        assert any(line.startswith(f"{r.method:<11} {r.backend:<13}") for line in text.splitlines()), r.method


# ----------------------------------------------------------------- NashOpt


def test_nashopt_row_is_skipped_with_a_note_when_not_installed(scalar_game, monkeypatch):
    monkeypatch.setitem(sys.modules, "nashopt", None)   # import nashopt -> ModuleNotFoundError
    res = compare(scalar_game, repeat=1, methods=["nashopt"])
    (r,) = res.rows
    assert (r.method, r.sigma, r.success, r.certified) == ("nashopt", "exact", False, False)
    assert r.notes == (NASHOPT_SKIP_NOTE,)
    assert "pip install -e '.[peers]'" in NASHOPT_SKIP_NOTE
    assert math.isnan(r.p) and math.isnan(r.error) and r.n_found == 0
    json.dumps(res.to_dict(), allow_nan=True)


def test_nashopt_with_a_missing_dependency_is_skipped_with_the_reason(scalar_game, monkeypatch):
    real_import = importlib.import_module

    def broken(name, *args):
        if name == "nashopt":   # what nashopt 1.3.9 does without qpsolvers
            raise ModuleNotFoundError("No module named 'qpsolvers'", name="qpsolvers")
        return real_import(name, *args)

    monkeypatch.setattr(importlib, "import_module", broken)
    (r,) = compare(scalar_game, repeat=1, methods=["nashopt"]).rows
    assert not r.success and "qpsolvers" in r.notes[0] and "cannot be imported" in r.notes[0]


@pytest.mark.skipif(not nashopt_available(), reason="nashopt (extra 'peers') not installed")
def test_nashopt_agrees_with_the_reference_when_installed(full):
    r = full.row("nashopt")
    assert r.success and r.certified, r.notes
    assert r.error <= AGREE_ATOL and r.nfev > 0


def test_jax_costs_match_the_casadi_costs(scalar_game, pe_game):
    pytest.importorskip("jax")
    import jax.numpy as jnp

    from model import cost_model
    from nash.compare.peers import jax_objectives as _jax_objectives

    for game in (scalar_game, pe_game):
        f1, f2 = _jax_objectives(game)
        cm = cost_model(game)
        for p, q in ((0.2, 0.3), (0.4, 0.52), (0.8, 0.85)):
            x = jnp.array([p, q])
            np.testing.assert_allclose([float(f1(x)), -float(f2(x))],
                                       [float(cm.J1(p, q)), float(cm.J2(p, q))], rtol=1e-12)


# ----------------------------------------------------------------- bad input (API)


def test_unknown_method_lists_the_valid_ones(scalar_game):
    with pytest.raises(OptionError, match=r"unknown method\(s\) \['simplex'\]: methods must be among .*scipy-br"):
        compare(scalar_game, methods=["mcp", "simplex"])


@pytest.mark.parametrize("repeat", [0, -1, 1.5, True])
def test_repeat_must_be_a_positive_integer(scalar_game, repeat):
    with pytest.raises(OptionError, match="repeat must be an integer >= 1"):
        compare(scalar_game, repeat=repeat)


def test_backend_specs():
    assert parse_backend("exact") == ("exact", None)
    assert parse_backend("truncated") == ("truncated", DEFAULT_TRUNCATION)
    assert parse_backend("truncated:25") == ("truncated", 25)
    assert parse_backend(("truncated", 100)) == ("truncated", 100)
    with pytest.raises(OptionError, match="sigma must be one of"):
        parse_backend("dense")
    with pytest.raises(OptionError, match="integer T >= 1, got 'truncated:x'"):
        parse_backend("truncated:x")
    with pytest.raises(OptionError, match="truncation must be an integer >= 1"):
        parse_backend("truncated:0")


def test_unwritable_output_paths_raise_output_error(full, tmp_path):
    missing = tmp_path / "no_such_dir" / "rows.csv"
    with pytest.raises(OutputError, match=f"cannot write the CSV file '{missing}'.*does not exist"):
        full.write_csv(missing)
    with pytest.raises(OutputError, match="it is a directory"):
        plot_comparison(full, tmp_path)
    with pytest.raises(OutputError, match=r"unsupported format '\.xyz'"):
        plot_comparison(full, tmp_path / "plot.xyz")


# ----------------------------------------------------------------- CLI


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "compare", SCALAR, *QUICK, "--json")
    d = json.loads(out)
    assert code == 0
    assert {"reference", "machine", "repeat", "timing", "gains", "rows"} <= set(d)
    assert d["reference"]["certified"] is True and d["reference"]["method"] == "mcp"
    assert [(r["method"], r["sigma"]) for r in d["rows"]] == [("mcp", "exact"), ("scipy-br", "exact")]
    keys = {"method", "sigma", "truncation", "p", "q", "error", "deviation_gain", "wall_time_s", "success"}
    for r in d["rows"]:
        assert keys <= set(r)
        assert r["success"] is True and r["error"] <= AGREE_ATOL


def test_cli_table_and_files(capsys, tmp_path):
    csv_path, plot_path = tmp_path / "rows.csv", tmp_path / "accuracy.png"
    code, out, err = run(capsys, "compare", SCALAR, *QUICK, "--csv", str(csv_path), "--plot", str(plot_path))
    assert code == 0 and err == ""
    assert "reference: mcp on exact Sigma, certified" in out and "scipy-br" in out
    assert f"CSV written to {csv_path}" in out
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["method"] for r in rows] == ["mcp", "scipy-br"]
    assert float(rows[1]["error"]) <= AGREE_ATOL
    assert plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--methods", "mcp,simplex"], r"unknown method\(s\) \['simplex'\]: methods must be among \['mcp'"),
        (["--repeat", "0"], "--repeat must be an integer >= 1, got 0"),
        (["--backends", "dense"], "sigma must be one of"),
        (["--csv", "/nonexistent_dir/rows.csv"], "cannot write the CSV file '/nonexistent_dir/rows.csv'"),
        (["--plot", "/nonexistent_dir/p.png"], "cannot write the plot file '/nonexistent_dir/p.png'"),
        (["--plot", "out.xyz"], r"unsupported format '\.xyz'"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    import re

    code, out, err = run(capsys, "compare", SCALAR, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and re.search(message, lines[0]), err
    assert "Traceback" not in err and out == ""


# ----------------------------------------------------------------- example


def test_example_runs_headless(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns = runpy.run_path(str(EXAMPLES / "compare_solvers.py"), run_name="compare_solvers")
    plot = tmp_path / "compare.png"
    results = ns["main"]([str(plot), "--quick"])
    out = capsys.readouterr().out
    assert len(results) == 2 and all(r.reference.certified for r in results)
    assert "examples/scalar.toml" in out and "examples/pursuit_evasion.toml" in out
    assert f"plot written to {plot}" in out and plot.stat().st_size > 0
    for res in results:
        for method in EXACT_METHODS:
            assert res.row(method).error <= AGREE_ATOL
