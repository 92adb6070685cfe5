"""The solver comparison: its rows measured against an independent reference equilibrium
(brentq on q -> BR2(BR1(q)) - q with brute-force best responses, tests/reference.py),
the truncation bound, NashOpt's optional row, a game without reference, and bad input."""

from __future__ import annotations

import csv
import importlib
import json
import math
import sys

import numpy as np
import pytest

from model import DEFAULT_TRUNCATION, Game, OptionError, discretize, truncation_bound
from nash import METHODS, certify
from nash.compare import (
    COMPARE_METHODS,
    DEFAULT_BACKENDS,
    compare_backends,
    compare_plan,
    compare_solvers,
    parse_backend,
)
from nash.compare.peers import NASHOPT_SKIP_NOTE
from nash.output import OutputError
from tests.helpers import SCALAR, scalar_kwargs
from tests.reference import reference, reference_equilibrium

#: Exact-backend methods that must land on the equilibrium.
EXACT_METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "scipy-br")
#: Agreement of exact-backend rows with the independent reference (max-norm in (p, q)).
AGREE_ATOL = 1e-6
#: pgd stops once eta*|gradient| <= kappa, i.e. |gradient| <= 1: its end points
#: are a few 1e-3..1e-2 off, far above this.
PGD_MIN_ERROR = 1e-4
#: Scalar example, t_p = 25: the rigorous bound on ||Sigma_inf - Sigma^(25)||_F at
#: the equilibrium is about 2e-9, and the equilibrium of the truncated game moves
#: by about 1e-8; this tolerance leaves two orders of magnitude.
TRUNC25_ATOL = 1e-6
#: Deviation gains from the package and from brute force: differences of ~100-sized
#: costs at best responses accurate to ~1e-12.
GAIN_ATOL = 1e-9


def nashopt_available() -> bool:
    try:
        importlib.import_module("nashopt")
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def full(scalar_game):
    """The full default comparison (every method, every backend) with one timed repeat."""
    return compare_solvers(scalar_game, repeat=1, game_name=SCALAR)


def _distance(r, point):
    return max(abs(r.p - point[0]), abs(r.q - point[1]))


def _exact_gain(game, p, q):
    """max(g1, g2) against the exact costs, from the reference's brute-force best responses."""
    ref = reference(game)
    J1, J2 = ref.costs(p, q)
    return max(J1 - ref.best_response(1, q).f, -ref.best_response(2, p).f - J2)


# ----------------------------------------------------------------- rows and reference


@pytest.mark.slow
def test_full_default_run_has_a_row_for_every_method_and_backend(full):
    want = [(m, s, t) for m in COMPARE_METHODS if m != "nashopt" for s, t in DEFAULT_BACKENDS]
    want.append(("nashopt", "exact", None))
    assert [(r.method, r.sigma, r.truncation) for r in full.rows] == want
    assert set(DEFAULT_BACKENDS) == {
        ("exact", None),
        ("truncated", 25),
        ("truncated", 100),
        ("truncated", 400),
    }
    assert set(METHODS) < set(COMPARE_METHODS) and {"scipy-br", "nashopt"} < set(COMPARE_METHODS)
    for r in full.rows:
        if r.method != "nashopt" or r.success:
            assert len(r.times_s) == 1 and r.wall_time_s == r.times_s[0] and r.wall_time_s > 0
            # The whole row holds its untimed run and its timed repeat; the rows, the comparison.
            assert r.row_time_s > r.times_s[0]
        else:
            assert math.isnan(r.row_time_s)
    assert sum(r.row_time_s for r in full.rows if not math.isnan(r.row_time_s)) < full.total_time_s
    # The rows the time limit predicts are those run, in the table's order.
    assert [(m, "exact" if s is None else s, t) for m, s, t, _ in compare_plan(1)] == want
    json.dumps(full.to_dict())  # no numpy scalars left


def test_reference_is_the_independent_equilibrium(full, scalar_game):
    ref = full.reference
    assert (ref.method, ref.sigma, ref.truncation) == ("mcp", "exact", None)
    assert ref.certified and len(ref.equilibria) == 1
    np.testing.assert_allclose(ref.equilibria[0], reference_equilibrium(scalar_game), atol=1e-8)


@pytest.mark.parametrize("method", EXACT_METHODS)
def test_exact_backend_rows_agree_with_the_independent_reference(full, scalar_game, method):
    r = full.row(method, "exact")
    assert r.success and r.certified, r.notes
    want = reference_equilibrium(scalar_game)
    assert _distance(r, want) <= AGREE_ATOL
    # The row's error is its distance to the package's reference, which is the equilibrium.
    np.testing.assert_allclose(r.error, _distance(r, want), atol=1e-8)
    np.testing.assert_allclose(r.deviation_gain_exact, _exact_gain(scalar_game, r.p, r.q), atol=GAIN_ATOL)


@pytest.mark.parametrize("sigma, truncation", DEFAULT_BACKENDS)
def test_pgd_is_approximate_on_every_backend(full, scalar_game, sigma, truncation):
    r = full.row("pgd", sigma, truncation)
    assert r.n_found >= 1 and not r.certified
    assert _distance(r, reference_equilibrium(scalar_game)) > PGD_MIN_ERROR
    gain = _exact_gain(scalar_game, r.p, r.q)
    assert gain > 1e-6
    np.testing.assert_allclose(r.deviation_gain_exact, gain, rtol=1e-6)


@pytest.mark.parametrize("method", [m for m in COMPARE_METHODS if m not in ("pgd", "nashopt")])
def test_truncated_25_rows_are_within_the_truncation_bound(full, scalar_game, method):
    """Against the exact costs, a truncated equilibrium can gain at most what the
    truncation moves the costs: with E = Sigma_inf - Sigma^(t_p) (PSD) and the
    Cauchy-Schwarz bound |tr(Lambda~ E)| <= ||Lambda~||_F ||E||_F <= ||Lambda~||_F B,

        g_i^exact(p, q) <= g_i^trunc(p, q) + ||Lambda~||_F (B(p, q) + B(deviation)).
    """
    r = full.row(method, "truncated", 25)
    assert r.success and r.certified, r.notes
    ref, em = reference(scalar_game), discretize(scalar_game)
    lam = float(np.linalg.norm(ref.Lambda_tilde))
    trunc = certify(scalar_game, r.p, r.q, "truncated", 25)
    J1, J2 = ref.costs(r.p, r.q)
    br1, br2 = ref.best_response(1, r.q), ref.best_response(2, r.p)
    exact_gains = (J1 - br1.f, -br2.f - J2)
    devs = ((br1.x, r.q), (r.p, br2.x))
    for i, (dp, dq) in enumerate(devs):
        allowed = trunc.deviation_gain[i] + lam * (r.truncation_bound + truncation_bound(em, dp, dq, 25))
        allowed += GAIN_ATOL
        assert exact_gains[i] <= allowed, (i, exact_gains[i], allowed)
    assert _distance(r, reference_equilibrium(scalar_game)) <= TRUNC25_ATOL


def test_truncated_rows_approach_the_equilibrium_as_t_p_grows(full, scalar_game):
    want = reference_equilibrium(scalar_game)
    for method in ("mcp", "mcp-newton", "iterative", "exhaustive"):
        errors = [_distance(full.row(method, "truncated", t), want) for t in (25, 100, 400)]
        assert errors[0] >= errors[2] and errors[2] <= AGREE_ATOL, (method, errors)


def test_table_shows_every_row_and_the_reference(full):
    text = full.format()
    assert "reference: mcp on exact Sigma, certified" in text
    assert "time: median of the timed repeats after one untimed warm-up run" in text
    for r in full.rows:
        assert any(line.startswith(f"{r.method:<11} {r.backend:<13}") for line in text.splitlines()), r.method


def test_csv_has_one_line_per_row(full, tmp_path):
    path = full.write_csv(tmp_path / "rows.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["method"], r["sigma"]) for r in rows] == [(r.method, r.sigma) for r in full.rows]
    for line, r in zip(rows, full.rows):
        if math.isfinite(r.p):
            np.testing.assert_allclose(float(line["p"]), r.p, rtol=1e-15)


# ----------------------------------------------------------------- a game without an equilibrium


def test_game_without_certified_reference_warns_and_has_no_errors():
    """The scalar game with costs per unit time has no equilibrium (see test_equilibrium)."""
    game = Game(**scalar_kwargs(cost_per="time"))
    with pytest.warns(RuntimeWarning, match="no certified equilibrium"):
        res = compare_solvers(game, repeat=1, methods=["mcp"], backends=["exact"])
    assert not res.reference.certified and res.reference.equilibria == ()
    (r,) = res.rows
    assert math.isnan(r.error) and not r.certified
    assert "NOT certified" in res.format()


# ----------------------------------------------------------------- NashOpt


def test_nashopt_row_is_skipped_with_a_note_when_not_installed(scalar_game, monkeypatch):
    monkeypatch.setitem(sys.modules, "nashopt", None)  # import nashopt -> ModuleNotFoundError
    res = compare_solvers(scalar_game, repeat=1, methods=["nashopt"])
    (r,) = res.rows
    assert (r.method, r.sigma, r.success, r.certified) == ("nashopt", "exact", False, False)
    assert r.notes == (NASHOPT_SKIP_NOTE,)
    assert "pip install -e '.[peers]'" in NASHOPT_SKIP_NOTE
    assert math.isnan(r.p) and math.isnan(r.error) and r.n_found == 0
    json.dumps(res.to_dict(), allow_nan=True)


def test_nashopt_with_a_missing_dependency_is_skipped_with_the_reason(scalar_game, monkeypatch):
    real_import = importlib.import_module

    def broken(name, *args):
        if name == "nashopt":  # what nashopt 1.3.9 does without qpsolvers
            raise ModuleNotFoundError("No module named 'qpsolvers'", name="qpsolvers")
        return real_import(name, *args)

    monkeypatch.setattr(importlib, "import_module", broken)
    (r,) = compare_solvers(scalar_game, repeat=1, methods=["nashopt"]).rows
    assert not r.success and "qpsolvers" in r.notes[0] and "cannot be imported" in r.notes[0]


@pytest.mark.skipif(not nashopt_available(), reason="nashopt (extra 'peers') not installed")
def test_nashopt_agrees_with_the_reference_when_installed(full, scalar_game):
    r = full.row("nashopt")
    assert r.success and r.certified, r.notes
    assert _distance(r, reference_equilibrium(scalar_game)) <= AGREE_ATOL and r.nfev > 0


def test_jax_costs_match_the_reference(scalar_game, pe_game):
    pytest.importorskip("jax")
    import jax.numpy as jnp

    from nash.compare.peers import jax_objectives

    for game in (scalar_game, pe_game):
        f1, f2 = jax_objectives(game)
        ref = reference(game)
        for p, q in ((0.2, 0.3), (0.4, 0.52), (0.8, 0.85)):
            x = jnp.array([p, q])
            np.testing.assert_allclose([float(f1(x)), -float(f2(x))], ref.costs(p, q), rtol=1e-10)


# ----------------------------------------------------------------- bad input (API)


def test_unknown_method_lists_the_valid_ones(scalar_game):
    with pytest.raises(
        OptionError, match=r"unknown method\(s\) \['simplex'\]: methods must be among .*scipy-br"
    ):
        compare_solvers(scalar_game, methods=["mcp", "simplex"])
    with pytest.raises(OptionError, match="methods must name at least one of"):
        compare_solvers(scalar_game, methods=[])
    with pytest.raises(OptionError, match="backends must name at least one of"):
        compare_solvers(scalar_game, backends=[])


@pytest.mark.parametrize("repeat", [0, -1, 1.5, True])
def test_repeat_must_be_a_positive_integer(scalar_game, repeat):
    with pytest.raises(OptionError, match="repeat must be an integer >= 1"):
        compare_solvers(scalar_game, repeat=repeat)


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
    with pytest.raises(OptionError, match=r"a name or a \(sigma, truncation\) pair"):
        parse_backend(("truncated", 25, 1))
    with pytest.raises(OptionError, match="backend must be 'exact' or 'truncated', got 3"):
        parse_backend((3, None))


def test_unwritable_csv_path_raises_output_error(full, tmp_path):
    missing = tmp_path / "no_such_dir" / "rows.csv"
    with pytest.raises(OutputError, match=f"cannot write the CSV file '{missing}'.*does not exist"):
        full.write_csv(missing)
    with pytest.raises(OutputError, match="it is a directory"):
        full.write_csv(tmp_path)


def test_a_large_game_is_compared_on_the_structured_reference_and_a_backend_too_large_is_not_run():
    from model.sigma import MAX_TRUNCATION
    from tests.helpers import random_game

    game = random_game(5, 9)  # above the size where the reference is exact, within exact's own
    # The series' MX graph is bounded by its work per evaluation: from n = 9 the largest t_p exceeds it.
    res = compare_solvers(game, repeat=1, methods=["mcp"], backends=["exact", f"truncated:{MAX_TRUNCATION}"])
    assert res.reference.sigma == "structured" and res.reference.certified
    exact, big = res.rows
    assert (exact.sigma, exact.certified) == ("exact", True)
    (want,) = res.reference.equilibria
    assert max(abs(exact.p - want[0]), abs(exact.q - want[1])) <= AGREE_ATOL
    assert (big.sigma, big.truncation, big.success) == ("truncated", MAX_TRUNCATION, False)
    assert big.notes[0].startswith(f"not run: n = 9 is too large for sigma='truncated(t_p={MAX_TRUNCATION})'")


def test_the_backends_compared_follow_the_size_of_the_game():
    assert compare_backends(2) == ("exact", list(DEFAULT_BACKENDS))
    ref, chosen = compare_backends(7)
    assert (
        ref == "structured" and chosen[0] == ("structured", None) and chosen[1:] == list(DEFAULT_BACKENDS[1:])
    )
    # Given backends are kept; exact beyond its size is refused later, by rows that say why.
    assert compare_backends(40, ["exact"]) == ("structured", [("exact", None)])


def test_rows_with_the_same_notes_share_a_number_and_the_table_lists_each_note_once(full):
    marks, notes = full.note_marks()
    assert len(marks) == len(full.rows)
    texts = {"; ".join(r.notes) for r in full.rows if r.notes}
    assert len(notes) == len(texts)
    for r, mark in zip(full.rows, marks):
        assert bool(mark) == bool(r.notes)
        if r.notes:
            assert f"{mark} {'; '.join(r.notes)}" in notes
    pgd = {mark for r, mark in zip(full.rows, marks) if r.method == "pgd"}
    assert len({"; ".join(r.notes) for r in full.rows if r.method == "pgd"}) == len(pgd)
    text = full.format()
    assert all(f"  {note}" in text.splitlines() for note in notes)
