"""Continued certificates: a sweep point's deviation searches continued from its neighbour's scans.

Continued and full certificates are compared on a grid (same verdicts, same gains within the
tolerance), on a grid crossing a kink (player 1's equilibrium probability leaves the bound
p = 0), and against the brute-force best response of :mod:`tests.reference` where a stale
reference or a wrong start must not be accepted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from model import cost_model, with_parameters
from nash import solve
from nash.best_response import player_problem
from nash.best_response.continued import continued_best_response, referenced_best_response
from nash.certificate import certificate, continued_certificate
from nash.kkt import kkt_system
from nash.sweeps import read_rows, sweep
from tests.reference import reference


def _walk(game, name, values, shift=(0.0, 0.0)):
    """Continued and full certificates along a line of one price, at each point's equilibrium (+ shift)."""
    refs, out = None, []
    for v in values:
        g = with_parameters(game, {name: v})
        e = next(e for e in solve(g).equilibria if e.certified)
        p, q = min(max(e.p + shift[0], 0.0), 1.0), min(max(e.q + shift[1], 0.0), 1.0)
        system = kkt_system(cost_model(g, "exact", None))
        cont, refs, _ = continued_certificate(system, g, p, q, refs)
        out.append((g, p, q, cont, certificate(system, g, p, q)))
    return out


@pytest.mark.parametrize("shift", [(0.0, 0.0), (0.0, 0.02), (-0.03, 0.0)])
def test_continued_and_full_certificates_agree_along_a_line(scalar_game, shift):
    walk = _walk(scalar_game, "lambda11", np.linspace(22.0, 30.0, 17), shift)
    assert sum(c.deviation_search.count("continued") for _, _, _, c, _ in walk) >= 20
    for k, (g, p, q, cont, full) in enumerate(walk):
        assert cont.certified == full.certified == (shift == (0.0, 0.0))
        for i in range(2):
            assert abs(cont.deviation_gain[i] - full.deviation_gain[i]) <= full.tolerance[i]
            assert cont.best_deviation[i] == pytest.approx(full.best_deviation[i], abs=1e-7)
        if k % 5:
            continue
        # Independent: the brute-force best responses give the same gains.
        ref = reference(g)
        b1, b2 = ref.best_response(1, q), ref.best_response(2, p)
        J1, J2 = ref.costs(p, q)
        assert cont.deviation_gain[0] == pytest.approx(J1 - b1.f, abs=1e-6 * max(1.0, abs(J1)))
        assert cont.deviation_gain[1] == pytest.approx(-b2.f - J2, abs=1e-6 * max(1.0, abs(J2)))


def test_a_stale_reference_or_a_wrong_start_is_never_accepted_as_the_best_response(scalar_game):
    """Far from its reference, or started away from the minimum, the continued search gives the
    global best response or asks for a full scan — never a local answer."""
    ref_game = reference(scalar_game)
    continued = 0
    for player in (1, 2):
        problem = player_problem(scalar_game, "exact", None, player)
        for y0 in (0.0, 0.5):
            base, ref = referenced_best_response(problem, y0)
            assert ref is not None and base.success
            for y in (y0 + 0.001, y0 + 0.05, y0 + 0.3, 0.88):
                truth = ref_game.best_response(player, y)
                for hint in (truth.x, base.x, 0.05, 0.85, None):
                    ref.uses = 0
                    res, _, why = continued_best_response(problem, y, ref, hint)
                    if res is None:
                        assert why
                        continue
                    continued += 1
                    assert res.success
                    assert problem.own_cost(truth.f) == pytest.approx(res.J, abs=1e-9 * max(1.0, abs(res.J)))
                    assert res.x == pytest.approx(truth.x, abs=1e-6)
    assert continued >= 10


def test_sweeps_with_continued_and_full_certificates_agree_across_a_kink(scalar_game, tmp_path):
    # Between lambda11 = 5 and 45 player 1's equilibrium probability leaves the bound p = 0.
    grid = ["lambda11=4:16:13", "lambda22=12:16:3"]
    full = sweep(scalar_game, grid, tmp_path / "full.csv", workers=0, continued_certificates=False)
    cont = sweep(scalar_game, grid, tmp_path / "cont.csv", workers=0)
    assert full.all_certified and cont.all_certified
    _, rows_f = read_rows(tmp_path / "full.csv")
    _, rows_c = read_rows(tmp_path / "cont.csv")
    assert {r["certificate"] for r in rows_f} == {"full"}
    kinds = [r["certificate"] for r in rows_c]
    assert kinds.count("continued") >= 10 and "full" in kinds
    by_index = {(r["index"], r["k"]): r for r in rows_f}
    ps = set()
    for r in rows_c:
        f = by_index[(r["index"], r["k"])]
        assert (r["start"], r["certified"], r["n_equilibria"]) == (
            f["start"],
            f["certified"],
            f["n_equilibria"],
        )
        for key in ("p", "q", "J1", "J2"):
            assert r[key] == pytest.approx(f[key], rel=1e-12, abs=1e-12)
        ps.add(r["p"] == 0.0)
    assert ps == {True, False}  # the grid crosses the kink


def test_the_bound_fails_where_the_prediction_is_wrong(scalar_game):
    """A reference whose sensitivities are falsified is caught by the exact values of the window."""
    problem = player_problem(scalar_game, "exact", None, 1)
    res0, ref = referenced_best_response(problem, 0.5)
    res, _, why = continued_best_response(problem, 0.52, ref, res0.x)
    assert res is not None and not why
    ref.G = ref.G * 3.0  # the first-order change three times too large
    ref.uses = 0
    res, _, why = continued_best_response(problem, 0.52, ref, res0.x)
    assert res is None and "bound failed" in why
    assert not math.isnan(res0.J)


def test_points_the_full_scan_could_not_evaluate_stay_counted_when_continued(scalar_game, monkeypatch):
    """The nodes a full scan could not evaluate are not revisited by the searches continued from it,
    so their results count them as the full scan's does."""
    from nash.best_response.problem import PlayerProblem

    nodes = PlayerProblem.nodes

    def nodes_with_a_hole(self, xs, y):
        data = np.array(nodes(self, xs, y), dtype=float)
        data[-2:] = np.nan  # the two points nearest the upper end
        return data

    monkeypatch.setattr(PlayerProblem, "nodes", nodes_with_a_hole)
    problem = player_problem(scalar_game, "exact", None, 1)
    res0, ref = referenced_best_response(problem, 0.5)
    assert res0.success and res0.unevaluated == 2 and ref.unevaluated == 2
    res, _, why = continued_best_response(problem, 0.51, ref, res0.x)
    assert res is not None and not why
    assert res.unevaluated == 2 and "2 scanned point(s)" in res.format()
    full = reference(scalar_game).best_response(1, 0.51)
    np.testing.assert_allclose(res.x, full.x, atol=1e-6)
