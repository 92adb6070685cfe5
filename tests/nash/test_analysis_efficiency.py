"""Efficiency of the equilibrium: every answer against the independent reference on a grid.

The reference (tests/reference.py: own Riccati, quadrature, Kronecker solves) gives both costs on a
101x101 grid; the optimiser's points must be at least as good as the grid's best by each criterion, lie
in the dominating set, reproduce the reference costs, and no grid point may dominate a frontier point.
"""

from __future__ import annotations

import numpy as np
import pytest

from model import OptionError, load_game
from nash.analysis import AnalysisError, NoEquilibriumError, efficiency, efficiency_sweep
from tests.helpers import EXAMPLES
from tests.reference import reference

GRID = 101
#: Reported costs against the reference's at the same point (two independent models).
COST_RTOL = 1e-8
#: A grid point must beat an optimiser's point by more than this (relative) to count.
BEAT_RTOL = 1e-7


@pytest.fixture(scope="module")
def results(scalar_game, pe_game):
    return {"scalar": (scalar_game, efficiency(scalar_game)), "pe": (pe_game, efficiency(pe_game))}


def _reference_grid(game):
    x = np.linspace(0.0, 1.0, GRID)
    P, Q = np.meshgrid(x, x, indexing="ij")
    J1, J2 = reference(game).costs_many(P.ravel(), Q.ravel())
    return P.ravel(), Q.ravel(), J1, J2


@pytest.mark.parametrize("name, grid_gains", [("scalar", (7.25, 31.9)), ("pe", (1.35, 8.87))])
def test_dominated_and_at_least_as_good_as_the_reference_grid(results, name, grid_gains):
    game, r = results[name]
    _, _, J1, J2 = _reference_grid(game)
    ok = np.isfinite(J1)
    g1, g2 = r.J1 - J1[ok], J2[ok] - r.J2
    dom = (g1 >= 0) & (g2 >= 0)
    assert r.dominated and dom.sum() > 0
    tol = BEAT_RTOL * max(1.0, abs(r.J1), abs(r.J2))
    # Gains at the best point of a 101 x 101 grid (largest total gain), and our optimum of each criterion.
    assert sum(grid_gains) <= r.utilitarian.gain1 + r.utilitarian.gain2 + 0.01
    assert (g1 + g2)[dom].max() <= r.utilitarian.gain1 + r.utilitarian.gain2 + tol
    assert np.minimum(g1, g2)[dom].max() <= min(r.dominating.gain1, r.dominating.gain2) + tol
    assert (g1 * g2)[dom].max() <= r.bargaining.gain1 * r.bargaining.gain2 + tol * max(1.0, g1.max())
    for t in (r.dominating, r.utilitarian, r.bargaining):
        ref = reference(game).costs(t.p, t.q)
        np.testing.assert_allclose([t.J1, t.J2], ref, rtol=COST_RTOL)
        assert t.gain1 >= 0 and t.gain2 >= 0
        assert ref[0] <= r.J1 + tol and ref[1] >= r.J2 - tol


@pytest.mark.parametrize("name", ["scalar", "pe"])
def test_frontier_is_not_dominated_by_any_reference_grid_point(results, name):
    game, r = results[name]
    _, _, J1, J2 = _reference_grid(game)
    ok = np.isfinite(J1)
    assert len(r.frontier) >= 10
    for f in r.frontier:
        tol = BEAT_RTOL * max(1.0, abs(f.J1), abs(f.J2))
        better = (J1[ok] <= f.J1 - tol) & (J2[ok] >= f.J2 - tol) | (J1[ok] <= f.J1 + tol) & (
            J2[ok] >= f.J2 + tol
        )
        assert not better.any(), f
        assert f.dominated_by_grid == 0 and reference(game).rho(f.p, f.q) < 1.0
    J2s = [f.J2 for f in r.frontier]
    J1s = [f.J1 for f in r.frontier]
    assert np.all(np.diff(J2s) > 0) and np.all(np.diff(J1s) >= -1e-9), "a frontier trades J1 for J2"


def test_overpayment_is_the_ratio_of_the_communication_bills(results, scalar_game):
    _, r = results["scalar"]
    g = scalar_game

    def bill(p, q):
        return (g.lambda11 + g.lambda21) * (1 - p) + (g.lambda12 + g.lambda22) * (1 - q)

    u = r.utilitarian
    np.testing.assert_allclose(r.bill, bill(r.p, r.q), rtol=1e-10)
    np.testing.assert_allclose(r.overpayment, bill(r.p, r.q) / bill(u.p, u.q), rtol=1e-8)
    assert r.overpayment > 1.0


def test_a_point_that_is_not_certified_is_refused(scalar_game):
    with pytest.raises(AnalysisError, match=r"\(p, q\) = \(0.4, 0.5\) is not a certified equilibrium"):
        efficiency(scalar_game, (0.4, 0.5), frontier_points=0)


def test_a_certified_equilibrium_given_gives_the_same_answer(results, scalar_game):
    _, r = results["scalar"]
    again = efficiency(scalar_game, (r.p, r.q), frontier_points=0)
    np.testing.assert_allclose([again.gain1, again.gain2], [r.gain1, r.gain2], rtol=1e-9)


def test_a_game_without_equilibrium_says_so():
    with pytest.raises(NoEquilibriumError, match="no certified equilibrium"):
        efficiency(load_game(EXAMPLES / "no_equilibrium.toml"))


@pytest.mark.parametrize("grid", [4, 502, 10**6])
def test_grid_outside_its_range_is_refused(scalar_game, grid):
    with pytest.raises(OptionError, match="grid must be"):
        efficiency(scalar_game, grid=grid)


def test_sweep_reports_each_factor(scalar_game):
    s = efficiency_sweep(scalar_game, (0.5, 2.0), grid=41)
    assert s.factors == (0.5, 2.0) and len(s.results) == 2
    for f, r in zip(s.factors, s.results):
        assert r.gain1 >= 0 and r.gain2 >= 0
        np.testing.assert_allclose(
            r.bill,
            f * (scalar_game.lambda11 + scalar_game.lambda21) * (1 - r.p)
            + f * (scalar_game.lambda12 + scalar_game.lambda22) * (1 - r.q),
            rtol=1e-10,
        )
    assert "factor" in s.format() and len(s.to_dict()["sweep"]) == 2


def test_a_grid_too_coarse_to_see_the_dominating_set_still_finds_its_points(results, pe_game):
    """On a 5x5 grid no point dominates the pursuit-evasion equilibrium; the optimisers still find them."""
    _, fine = results["pe"]
    coarse = efficiency(pe_game, grid=5, frontier_points=0)
    assert coarse.grid_dominating == 0 and coarse.dominated
    for a, b in ((coarse.dominating, fine.dominating), (coarse.bargaining, fine.bargaining)):
        np.testing.assert_allclose([a.gain1, a.gain2], [b.gain1, b.gain2], rtol=1e-6)


def test_a_dominating_set_narrower_than_the_grid_is_counted_on_the_zoom_grid(scalar_game):
    """At h = 1e-6 the dominating set lies at p > 0.9999, between the uniform grid's last two columns: the
    zoom grid around the equilibrium and the points found samples it, counted as the reference counts it,
    and the printed statement agrees with the points reported."""
    g = scalar_game.replace(h=1e-6)
    r = efficiency(g, frontier_points=0)
    assert r.dominated and r.dominating.gain1 > 0.1 and r.dominating.gain2 > 0.1
    assert r.grid_dominating == 0 and r.zoom_dominating > 0
    p0, p1, q0, q1 = r.zoom
    assert p0 <= r.p <= p1 and q0 <= r.q <= q1 and p0 <= r.dominating.p <= p1 and q0 <= r.dominating.q <= q1
    ps, qs = np.linspace(p0, p1, r.grid), np.linspace(q0, q1, r.grid)
    P, Q = np.meshgrid(ps, qs, indexing="ij")
    J1, J2 = reference(g).costs_many(P.ravel(), Q.ravel())
    with np.errstate(invalid="ignore"):
        n_ref = int(np.sum((J1 <= r.J1) & (J2 >= r.J2)))
    assert abs(n_ref - r.zoom_dominating) <= 2, (n_ref, r.zoom_dominating)
    text = r.format()
    assert (
        f"{r.zoom_dominating} of a {r.grid}x{r.grid} grid of [" in text
        and "0 of the 101x101 grid points leave" not in text
    )


def test_the_frontier_of_a_narrow_dominating_set_starts_from_the_zoom_grid(scalar_game):
    """At h = 1e-6 the box grid has no point near the frontier; started from the zoom grid too, every
    frontier point is undominated on both grids and J1 rises with the level, as on a frontier."""
    r = efficiency(scalar_game.replace(h=1e-6), frontier_points=5)
    assert len(r.frontier) >= 4 and all(f.dominated_by_grid == 0 for f in r.frontier)
    J1 = [f.J1 for f in r.frontier]
    assert np.all(np.diff(J1) > 0)


@pytest.mark.slow
def test_cost_grid_above_the_dense_size_marks_d_by_its_rows_and_matches_the_reference():
    """Above n = 8 a cost grid computes no rho (Arnoldi per point made a 101x101 grid at n = 16 take
    minutes): each row's admissible intervals decide, and only the points inside are evaluated."""
    from model.admissible import DENSE_MAX_N
    from nash.analysis.grid import cost_grid
    from tests.helpers import random_game

    game = random_game(7, DENSE_MAX_N + 1)
    g = cost_grid(game, 7, "structured")
    ref = reference(game)
    assert np.isnan(g.rho).all()
    P, Q = np.meshgrid(g.p, g.q, indexing="ij")
    want = np.array([ref.rho(a, b) for a, b in zip(P.ravel(), Q.ravel())]).reshape(P.shape) < 1.0
    assert (g.admissible == want).all() and want.any() and not want.all()
    J1, J2 = ref.costs_many(P[want], Q[want])
    np.testing.assert_allclose(g.J1[want], J1, rtol=COST_RTOL)
    np.testing.assert_allclose(g.J2[want], J2, rtol=COST_RTOL)
    assert np.isnan(g.J1[~want]).all()
