"""The shipped example scripts run headless and say what README claims for them."""

from __future__ import annotations

import importlib.util
import io
import json
import re
import runpy
from contextlib import redirect_stdout

import numpy as np
import pytest

from model import load_game
from tests.helpers import EXAMPLES, ROOT
from tests.reference import reference, reference_equilibrium

#: Exact-backend methods of the comparison that must land on the equilibrium.
EXACT_METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "scipy-br")
AGREE_ATOL = 1e-6


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def paper_rows():
    buf = io.StringIO()
    with redirect_stdout(buf):
        rows = load("reproduce_paper").main(["--starts", "2"])
    return rows, buf.getvalue()


@pytest.mark.slow
def test_reproduce_paper_runs_and_certifies(paper_rows):
    rows, out = paper_rows
    assert re.search(r"^scalar +\(0\.4013, 0\.4934\)", out, re.MULTILINE) and "Why the numbers differ" in out
    assert "| scalar |" not in out  # text columns, not Markdown (that is --markdown)
    assert [r["case"] for r in rows] == [
        "scalar",
        "scalar, Euler",
        "pursuit-evasion",
        "pursuit-evasion, Euler",
        "pursuit-evasion (text)",
    ]
    assert all(r["certified"] for r in rows)


@pytest.mark.parametrize("base", ["scalar", "pursuit-evasion"])
def test_euler_rows_lie_nearer_the_printed_values_than_the_exact_rows(paper_rows, base):
    """README, "Reproducing the paper": with the Euler discretisation the equilibrium moves
    much nearer the printed (p*, q*), which suggests the paper used it."""
    rows, _ = paper_rows
    by_case = {r["case"]: r for r in rows}
    exact, euler = by_case[base], by_case[f"{base}, Euler"]
    assert exact["printed"] == euler["printed"]
    d_exact = np.subtract(exact["exact"], exact["printed"])
    d_euler = np.subtract(euler["exact"], euler["printed"])
    assert np.max(np.abs(d_euler)) < np.max(np.abs(d_exact))
    assert np.linalg.norm(d_euler) < np.linalg.norm(d_exact)


#: The reported edge of the admissible set and the reference's bisection agree to this.
EDGE_ATOL = 1e-6


def test_reproduction_rows_report_the_edge_of_the_admissible_set(paper_rows):
    """The scalar game's ``admissible_p_max`` (docs/model.md quotes it) is where the reference's
    bisection on ``ρ`` puts the edge of ``D``, at ``q = 0`` and at ``q = 1``."""
    rows, _ = paper_rows
    row = next(r for r in rows if r["case"] == "scalar")
    ref = reference(load_game(EXAMPLES / "scalar.toml"))
    for q, reported in zip((0.0, 1.0), row["admissible_p_max"]):
        ends = ref.admissible_interval_ends(1, q)
        want = ends[-1][1] if ends else float("nan")
        np.testing.assert_allclose(reported, want, atol=EDGE_ATOL, equal_nan=True)


#: Relative agreement of the reported tail error with the reference's dense sums.
TAIL_RTOL = 1e-3


def test_reproduction_rows_report_the_truncation_error_beside_the_paper_s_bound(paper_rows):
    """docs/model.md: on the scalar game the truncated series' true error exceeds the paper's bound
    (which treats ``‖L^j‖`` as ``ρ^j``) and not the rigorous one."""
    rows, _ = paper_rows
    tail = next(r for r in rows if r["case"] == "scalar")["tail_check"]
    ref = reference(load_game(EXAMPLES / "scalar.toml"))
    p, q, t = tail["p"], tail["q"], tail["truncation"]
    want = np.linalg.norm(ref.Sigma(p, q) - ref.truncated_Sigma(p, q, t))
    np.testing.assert_allclose(tail["error"], want, rtol=TAIL_RTOL)
    assert tail["paper_bound"] < tail["error"] <= tail["rigorous_bound"]


@pytest.mark.parametrize(
    "case, file, disc",
    [
        ("scalar", "scalar.toml", "exact"),
        ("scalar, Euler", "scalar.toml", "euler"),
        ("pursuit-evasion, Euler", "pursuit_evasion.toml", "euler"),
    ],
)
def test_reproduction_rows_are_the_equilibria_of_their_games(paper_rows, case, file, disc):
    rows, _ = paper_rows
    row = next(r for r in rows if r["case"] == case)
    game = load_game(EXAMPLES / file).replace(discretization=disc)
    np.testing.assert_allclose(row["exact"], reference_equilibrium(game), atol=1e-8)


@pytest.mark.slow
def test_compare_example_runs_headless(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns = runpy.run_path(str(EXAMPLES / "compare_solvers.py"), run_name="compare_solvers")
    plot, data = tmp_path / "compare.png", tmp_path / "compare.json"
    results = ns["main"]([str(plot), "--quick", "--json", str(data)])
    out = capsys.readouterr().out
    assert len(results) == 2 and all(r.reference.certified for r in results)
    assert "examples/scalar.toml" in out and "examples/pursuit_evasion.toml" in out
    assert f"plot written to {plot}" in out and plot.stat().st_size > 0
    # The data table keeps the text table's note marks, and the notes they refer to come with it.
    tables = json.loads(data.read_text(encoding="utf-8"))["tables"]
    for res, table in zip(results, tables.values()):
        assert table["columns"][-1] == "note" and table["notes"][-1] == ns["CERTIFIED_NOTE"]
        marks = [row[-1] for row in table["rows"]]
        assert marks == res.note_marks()[0] and any(marks)
        assert all(any(note.startswith(f"{m} ") for note in table["notes"]) for m in marks if m)
    for res, file in zip(results, ("scalar.toml", "pursuit_evasion.toml")):
        want = reference_equilibrium(load_game(EXAMPLES / file))
        for method in EXACT_METHODS:
            r = res.row(method)
            assert max(abs(r.p - want[0]), abs(r.q - want[1])) <= AGREE_ATOL, method


def test_gradient_example_runs_headless(monkeypatch, capsys):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns = runpy.run_path(str(EXAMPLES / "gradient_inspection.py"), run_name="gradient_inspection")
    ns["main"]()
    out = capsys.readouterr().out
    assert "paper's sign (+c*l11)" in out and "p = 0.000000" in out
    assert "certified = True" in out


def test_sweep_lambda_example_reproduces_the_paper_trend(tmp_path):
    buf = io.StringIO()
    with redirect_stdout(buf):
        out = load("sweep_lambda").main(
            [
                "--points",
                "5",
                "--workers",
                "0",
                "--out",
                str(tmp_path / "s.csv"),
                "--figure",
                str(tmp_path / "s.png"),
            ]
        )
    assert out["result"].all_certified and out["result"].n_points == 25
    assert out["p_rises"] and out["q_rises"]
    assert (tmp_path / "s.png").stat().st_size > 10_000 and "rises with lambda11" in buf.getvalue()


#: The example's costs and the reference's iterated recursion agree to this.
POLICY_RTOL = 1e-9


def test_scheduling_policies_example_prints_the_reference_costs_and_draws_both_trade_offs(tmp_path):
    """Every pair the script evaluates costs what the reference's plain recursion gives, the Bernoulli
    pair is the paper's evaluation, and each example's trade-off figure and the record are written."""
    from model.policies import policy_from_dict

    buf = io.StringIO()
    data = tmp_path / "policies.json"
    with redirect_stdout(buf):
        results = load("scheduling_policies").main(
            ["--max-period", "4", "--points", "11", "--figure-dir", str(tmp_path), "--json", str(data)]
        )
    out = buf.getvalue()
    assert [r["example"] for r in results] == ["scalar", "pursuit-evasion"]
    for r, file in zip(results, ("scalar.toml", "pursuit_evasion.toml")):
        game = load_game(EXAMPLES / file)
        ref = reference(game)
        assert r["evaluations"][0]["difference_from_evaluate"] <= 1e-9
        for ev in r["evaluations"]:
            pol1, pol2 = policy_from_dict(ev["policy1"]), policy_from_dict(ev["policy2"])
            sigmas = ref.periodic_covariances(pol1, pol2, ev["L"])
            E = ref.J_tilde_star + np.mean([np.sum(ref.Lambda_tilde * S) for S in sigmas])
            J1 = E + ref.c * (game.lambda11 * pol1.rate + game.lambda12 * pol2.rate)
            J2 = E - ref.c * (game.lambda21 * pol1.rate + game.lambda22 * pol2.rate)
            np.testing.assert_allclose([ev["J1"], ev["J2"]], [J1, J2], rtol=POLICY_RTOL, err_msg=ev["what"])
        assert r["periodic_game"]["max_periods"] == [4, 4]
        for pt in r["tradeoff"]["players"]:
            jb, jp = pt["best_bernoulli"]["J"], pt["best_periodic"]["J"]
            better = jp < jb if pt["player"] == 1 else jp > jb
            assert pt["prefers"] == ("periodic" if better else "bernoulli")
        figure = tmp_path / f"scheduling_policies_{r['example'].replace('-', '_')}.png"
        assert figure.stat().st_size > 10_000 and f"trade-off figure written to {figure}" in out
    assert "out of phase rather than in phase moves both costs by" in out
    tables = json.loads(data.read_text(encoding="utf-8"))["tables"]
    assert sorted(tables) == ["games", "pairs", "preferences"]
    assert len(tables["pairs"]["rows"]) == sum(len(r["evaluations"]) for r in results)
