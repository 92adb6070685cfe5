"""Games without a pure equilibrium: the diagnosis of the shipped example against brute force.

examples/no_equilibrium.toml is a constructed (searched, rounded) game.  The best-response jump, the
unbounded objective and the epsilon are checked with the independent reference's brute-force best
responses; the grid mixed equilibrium against the bimatrix game built from the reference's costs and
against nashpy's support enumeration (exhaustive) on a coarse grid.
"""

from __future__ import annotations

import itertools
import warnings

import nashpy
import numpy as np
import pytest

from model import OptionError, load_game
from nash import best_response, solve
from nash.analysis import grid_mixed_equilibrium, no_equilibrium, objective_unbounded
from nash.analysis.no_equilibrium import MERGE_TOL, merge_events
from nash.analysis.results import BestResponseEvent
from tests.helpers import EXAMPLES
from tests.reference import reference, reference_equilibrium

#: Deviation gains of the bimatrix game at its equilibrium (payoffs of order 10).
BIMATRIX_ATOL = 1e-9


@pytest.fixture(scope="module")
def game():
    return load_game(EXAMPLES / "no_equilibrium.toml")


@pytest.fixture(scope="module")
def diagnosis(game):
    return no_equilibrium(game, points=41, mixed_grids=(11, 41))


def test_the_example_has_no_certified_equilibrium(game, diagnosis):
    res = solve(game)
    assert not res.success and not res.equilibria and res.rejected
    assert not diagnosis.has_equilibrium and diagnosis.rejected


def test_player_2_best_response_jumps_from_1_to_0_where_brute_force_says(game, diagnosis):
    jumps = [e for e in diagnosis.events if e.player == 2 and e.kind == "jump"]
    assert len(jumps) == 1
    (j,) = jumps
    assert j.x_before == pytest.approx(1.0) and j.x_after == pytest.approx(0.0, abs=1e-9)
    ref = reference(game)
    assert ref.best_response(2, j.at - 1e-4).x == pytest.approx(1.0, abs=1e-6)
    assert ref.best_response(2, j.at + 1e-4).x == pytest.approx(0.0, abs=1e-6)


def test_player_1_best_reply_lies_beyond_the_jump(game, diagnosis):
    """Why the curves never meet: against q = 1, player 1 plays past the p where player 2 leaves q = 1."""
    (j,) = [e for e in diagnosis.events if e.player == 2 and e.kind == "jump"]
    assert reference(game).best_response(1, 1.0).x > j.at + 0.01


def test_unbounded_objective_grows_without_bound_by_the_reference(game, diagnosis):
    assert diagnosis.unbounded == (2,)
    br = best_response(game, 2, 0.6, "newton")
    assert br.status == "no_minimiser" and objective_unbounded(game, br)
    ref = reference(game)
    edge = ref.edge(2, 0.6, 0.9, br.edge - 0.01)
    assert edge == pytest.approx(br.edge, abs=1e-7)
    vals = [ref.costs(0.6, edge + d)[1] for d in (1e-2, 1e-4, 1e-6)]
    assert vals[0] < vals[1] < vals[2] and vals[2] > 100 * abs(vals[0])
    # A bounded case for contrast: player 1 at the scalar example has a best response.
    assert "unbounded" not in diagnosis.curves[0].kind


def test_epsilon_is_the_certified_largest_gain_and_positive(game, diagnosis):
    e = diagnosis.epsilon
    assert e is not None and e.epsilon > 1e-3, "no pure equilibrium: the smallest epsilon is not zero"
    ref = reference(game)
    g1 = ref.costs(e.p, e.q)[0] - ref.best_response(1, e.q).f
    g2 = -ref.best_response(2, e.p).f - ref.costs(e.p, e.q)[1]
    np.testing.assert_allclose([e.gain1, e.gain2], [g1, g2], rtol=1e-5, atol=1e-8)
    assert e.epsilon == pytest.approx(max(g1, g2), rel=1e-5)


def _is_equilibrium(A, B, x, y) -> bool:
    """No pure deviation of either player gains more than the tolerance."""
    tol = BIMATRIX_ATOL * max(1.0, np.abs(A).max(), np.abs(B).max())
    return bool(np.max(A @ y) - x @ A @ y <= tol and np.max(x @ B) - x @ B @ y <= tol)


def _bimatrix(game, m):
    """The grid game's payoffs (-J1, J2) from the reference, on the kept probabilities."""
    P, Q = np.meshgrid(m.p, m.q, indexing="ij")
    J1, J2 = reference(game).costs_many(P.ravel(), Q.ravel())
    return -J1.reshape(P.shape), J2.reshape(P.shape)


@pytest.mark.parametrize("which", ["example", "scalar", "pe"])
def test_mixed_equilibrium_is_an_equilibrium_of_the_brute_force_bimatrix(which, game, scalar_game, pe_game):
    g = {"example": game, "scalar": scalar_game, "pe": pe_game}[which]
    m = grid_mixed_equilibrium(g, 7)
    A, B = _bimatrix(g, m)
    assert np.isfinite(A).all() and np.isfinite(B).all(), "every kept pair is admissible"
    x, y = m.x, m.y
    np.testing.assert_allclose([x.sum(), y.sum()], [1.0, 1.0], rtol=1e-12)
    assert _is_equilibrium(A, B, x, y)
    np.testing.assert_allclose([m.J1, m.J2], [-(x @ A @ y), x @ B @ y], rtol=1e-8)
    # Exhaustive support enumeration of the same bimatrix.  The grid game is strategically zero-sum
    # (the module's claim, which makes it a linear program), so its equilibria are interchangeable:
    # our strategy of either player with the other's from any enumerated equilibrium is one too.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = list(nashpy.Game(A, B).support_enumeration())
    assert found
    for xs, ys in found:
        assert _is_equilibrium(A, B, xs, ys) and _is_equilibrium(A, B, xs, y) and _is_equilibrium(A, B, x, ys)


def test_the_grid_game_of_the_example_mixes_on_a_fine_grid(game):
    """On a fine grid player 2 mixes q = 0 and q = 1, player 1 two values of p below the jump."""
    m = grid_mixed_equilibrium(game, 201)
    s1, s2 = m.support(1), m.support(2)
    assert len(s2) == 2 and {round(v) for v, _ in s2} == {0, 1}
    assert len(s1) >= 2 and m.upper > m.lower, (
        "the pure max-min and min-max values differ: no pure equilibrium"
    )


def test_a_game_with_an_equilibrium_is_said_to_have_one(scalar_game):
    r = no_equilibrium(scalar_game, mixed_grids=())
    assert r.has_equilibrium and "HAS 1 certified" in r.format()


@pytest.mark.parametrize("k", [2, 302, 10**5])
def test_mixed_grid_outside_its_range_is_refused(game, k):
    with pytest.raises(OptionError, match="mixed grid must be"):
        grid_mixed_equilibrium(game, k)


def test_no_reference_grid_point_has_a_smaller_epsilon(game, diagnosis):
    """epsilon(p, q) = max(g1, g2) by brute force on a 31x31 grid (brute-force best responses per row and
    column) never beats the reported smallest epsilon."""
    ref = reference(game)
    x = np.linspace(0.0, 1.0, 31)
    V1 = np.array([ref.best_response(1, q, 401).f for q in x])  # min_p J1(p, q)
    V2 = []
    for p in x:
        try:
            V2.append(-ref.best_response(2, p, 401).f)  # sup_q J2(p, q) on the grid
        except ValueError:  # nothing admissible against p
            V2.append(np.nan)
    P, Q = np.meshgrid(x, x, indexing="ij")
    J1, J2 = (a.reshape(P.shape) for a in ref.costs_many(P.ravel(), Q.ravel()))
    eps = np.maximum(J1 - V1[None, :], np.array(V2)[:, None] - J2)
    assert np.nanmin(eps) >= diagnosis.epsilon.epsilon * (1 - 1e-6)


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_grid_game_of_a_game_with_an_equilibrium_plays_it(which, scalar_game, pe_game):
    """Where a pure equilibrium exists, the grid game's equilibrium lies within a grid step of it."""
    g = {"scalar": scalar_game, "pe": pe_game}[which]
    p_star, q_star = reference_equilibrium(g)
    m = grid_mixed_equilibrium(g, 101)
    dp, dq = m.p[1] - m.p[0], m.q[1] - m.q[0]
    for v, w in m.support(1):
        assert abs(v - p_star) <= 1.5 * dp, (v, w)
    for v, w in m.support(2):
        assert abs(v - q_star) <= 1.5 * dq, (v, w)


def test_changes_within_the_merge_tolerance_are_one_coherent_event():
    """Four changes of player 2's state within 3e-9 (as rounding makes them flicker next to where nothing is
    admissible): one event, from its first state to its last, every state listed in order, and no
    "below"/"above" clauses that contradict each other.  A change farther than MERGE_TOL stays apart."""
    seq = [
        ("exists", 0.4),
        ("unbounded", np.nan),
        ("none_admissible", np.nan),
        ("unbounded", np.nan),
        ("none_admissible", np.nan),
    ]
    events = [
        BestResponseEvent(
            player=2,
            at=0.673 + k * 1e-9,
            width=1e-11,
            before=a[0],
            after=b[0],
            x_before=a[1],
            x_after=b[1],
            kind="existence",
            reason=f"{a[0]} below, {b[0]} above",
        )
        for k, (a, b) in enumerate(itertools.pairwise(seq))
    ]
    far = BestResponseEvent(
        player=2,
        at=0.673 + 10 * MERGE_TOL,
        width=1e-11,
        before="none_admissible",
        after="exists",
        x_before=np.nan,
        x_after=0.2,
        kind="existence",
        reason="r",
    )
    merged = merge_events([*events, far])
    assert len(merged) == 2 and merged[1] == far
    e = merged[0]
    assert [k for k, _ in e.states] == [k for k, _ in seq]
    assert (e.before, e.after) == ("exists", "none_admissible") and e.width <= 1e-8
    assert abs(e.at - 0.673) <= 4e-9
    assert "below" not in e.reason and "above" not in e.reason
    assert (
        "4 changes within" in e.reason and "exists (q = 0.4) -> unbounded -> nothing admissible" in e.reason
    )
    assert "q = 0.4 -> nothing admissible" in e.line()


def test_every_change_of_the_example_agrees_with_the_reference_on_both_sides(game):
    """Each located change (merged slivers included, however rounding splits the one next to p = 0.673 on
    this machine) is consistent, and the reference's brute-force best response agrees with both its ends."""
    r = no_equilibrium(game, mixed_grids=())
    ref = reference(game)
    last = r.events[-1]
    assert (last.before, last.after) == ("unbounded", "none_admissible") and abs(last.at - 0.6731) < 1e-3
    assert "no best response (unbounded) -> nothing admissible" in last.line()
    assert ref.best_response(2, last.at - 1e-4).at_edge, "no minimiser below"
    with pytest.raises(ValueError, match="no admissible point"):
        ref.best_response(2, last.at + 1e-4)
    for e in r.events:
        assert e.width <= 1e-6
        if e.states:
            assert e.states[0][0] == e.before and e.states[-1][0] == e.after
            assert all(a[0] != b[0] for a, b in zip(e.states, e.states[1:]))
            assert "below" not in e.reason and "above" not in e.reason
        assert "no best response -> no best response" not in e.line().split(";")[0]


def test_a_support_on_the_cut_of_the_kept_grid_is_flagged(game):
    """On 21x21 the grid game plays the last kept p: the next p of the grid was dropped because a pair with it
    leaves D (by the reference's rho), so the point is flagged as sitting on the cut."""
    m = grid_mixed_equilibrium(game, 21)
    assert m.pure and m.cut
    ((player, v),) = m.cut
    assert player == 1 and v == pytest.approx(m.p.max()) and m.support(1)[0][0] == pytest.approx(v)
    step = m.p[1] - m.p[0]
    ref = reference(game)
    assert max(ref.rho(v + step, q) for q in m.q) >= 1.0, "the next row has a pair outside D"
    assert "support on the edge of the kept grid (p = " in m.line()
    assert m.to_dict()["support_at_cut"] == [{"player": 1, "value": v}]
    # A support point with its neighbours kept is not flagged: the 201x201 grid's support lies inside.
    fine = grid_mixed_equilibrium(game, 201)
    inside = [v for v, _ in fine.support(1) if v < fine.p.max() - 1e-12]
    assert all((1, v) not in fine.cut for v in inside)


def test_a_kept_grid_of_one_pair_is_no_game(game):
    """With h = 100 only (0, 0) of every grid is kept: no mixed equilibrium is reported for a 1x1 'game'."""
    g = game.replace(h=100.0)
    m = grid_mixed_equilibrium(g, 21)
    assert (len(m.p), len(m.q)) == (1, 1) and m.degenerate and not m.support(1) and not m.support(2)
    assert "no mixed equilibrium is reported" in m.line() and "w 1.000" not in m.line()
    assert m.to_dict()["degenerate"] is True
