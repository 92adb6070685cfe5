"""Best-response curves against the reference's brute-force best responses, the equilibria where they
cross, the edge of D against the reference's ρ, and the no-equilibrium analysis built on the same curves."""

from __future__ import annotations

import numpy as np
import pytest

from model import OptionError, cost_model, load_game
from nash import solve
from nash.analysis import no_equilibrium
from nash.best_response import admissible_grid, best_response_curve, best_response_curves
from tests.helpers import EXAMPLES
from tests.reference import RHO_ROUNDING, reference, reference_equilibrium

#: The curves use the certificates' Newton polish; the reference the root of its own derivative.
BR_XTOL = 1e-8
#: Opponent values of the curves checked against the reference.
POINTS = 6
#: The reference equilibrium is a brentq root to 1e-13 of brute-force best responses.
EQ_ATOL = 1e-8


@pytest.fixture(scope="module")
def curves(games):
    return {
        which: best_response_curves(
            games[which], POINTS, equilibria=solve(games[which]).equilibria, edge_points=21
        )
        for which in ("scalar", "pe")
    }


@pytest.mark.parametrize("which", ["scalar", "pe"])
@pytest.mark.parametrize("player", [1, 2])
def test_each_point_of_a_curve_is_the_brute_force_best_response(games, curves, which, player):
    ref = reference(games[which])
    c = curves[which].player1 if player == 1 else curves[which].player2
    np.testing.assert_array_equal(c.against, np.linspace(0.0, 1.0, POINTS))
    checked = 0
    for y, x, kind in zip(c.against, c.x, c.kind):
        if abs(ref.rho_own(player, 1.0, y) - 1.0) <= RHO_ROUNDING:
            # rho is 1 at this corner in exact arithmetic (pursuit-evasion at (1, 1)): whether the corner is
            # inside is the eigenvalue solver's rounding, and the reference's grid counts its finite garbage.
            continue
        try:
            want = ref.best_response(player, y)
        except ValueError as exc:
            assert "no admissible point" in str(exc)
            assert kind == "none_admissible" and np.isnan(x)
            continue
        assert kind == ("not_attained" if want.at_edge else "exists") or (
            want.at_edge and kind == "unbounded"
        )
        np.testing.assert_allclose(x, want.x, atol=BR_XTOL)
        checked += 1
    assert checked >= POINTS - 2


def test_against_p_1_player_2_of_the_scalar_example_has_nothing_admissible(curves):
    c = curves["scalar"].player2
    assert c.kind[-1] == "none_admissible" and c.counts()["none_admissible"] >= 1


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_the_equilibrium_where_the_curves_cross_is_the_reference_one(games, curves, which):
    """The equilibria given are kept, certified ones only; without them the result says none were given."""
    (eq,) = curves[which].equilibria
    np.testing.assert_allclose(eq[:2], reference_equilibrium(games[which]), atol=EQ_ATOL)
    np.testing.assert_allclose(eq[2:], reference(games[which]).costs(*eq[:2]), rtol=1e-9)
    bare = best_response_curves(games[which], 5, edge_points=5)
    assert bare.equilibria is None and "none given" in bare.format()
    assert bare.to_dict()["equilibria"] is None


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_the_edge_of_D_is_where_the_reference_rho_reaches_1(games, curves, which):
    edge = curves[which].edge
    P, Q = np.meshgrid(edge.p, edge.q, indexing="ij")
    rho = reference(games[which]).rho_many(P.ravel(), Q.ravel()).reshape(P.shape)
    clear = np.abs(rho - 1.0) > RHO_ROUNDING
    np.testing.assert_array_equal(edge.inside[clear], (rho < 1.0)[clear])
    np.testing.assert_allclose(edge.rho, rho, rtol=1e-9)
    assert (~edge.inside).any() and edge.inside.any()


def test_above_n_8_the_rows_intervals_decide_and_rho_is_not_computed():
    game = load_game(EXAMPLES / "formation_30.toml")
    em = cost_model(game).error_model
    axis = np.linspace(0.0, 1.0, 5)
    edge = admissible_grid(em, axis, axis)
    assert np.isnan(edge.rho).all() and edge.inside.dtype == bool
    assert edge.inside[0, 0]  # always transmitting: the errors stay bounded


def test_no_equilibrium_diagnosis_is_built_on_the_same_curves():
    game = load_game(EXAMPLES / "no_equilibrium.toml")
    diag = no_equilibrium(game, points=7, mixed_grids=())
    for c in diag.curves:
        again = best_response_curve(game, c.player, c.against)
        assert again.kind == c.kind
        np.testing.assert_array_equal(again.x, c.x)
        np.testing.assert_array_equal(again.J, c.J)
    assert "unbounded" in diag.curves[1].kind
    assert diag.edge is not None and (~diag.edge.inside).any()


def test_an_unbounded_point_sits_at_the_reference_edge_of_D():
    game = load_game(EXAMPLES / "no_equilibrium.toml")
    c = best_response_curve(game, 2, [0.6])
    assert c.kind == ("unbounded",) and np.isnan(c.J[0])
    ref = reference(game)
    np.testing.assert_allclose(c.x[0], ref.edge(2, 0.6, 0.9, c.x[0] - 0.01), atol=1e-7)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"points": 1}, "points must be at least 5 points per axis"),
        ({"points": 5000}, "points must be at most 1001"),
        ({"edge_points": 10_000}, "edge_points must be at most 501"),
        ({"sigma": "fast"}, "sigma must be one of"),
    ],
)
def test_bad_curve_requests_are_refused(scalar_game, kwargs, match):
    with pytest.raises(OptionError, match=match):
        best_response_curves(scalar_game, **kwargs)


def test_a_curve_of_an_unknown_player_is_refused(scalar_game):
    with pytest.raises(OptionError, match="player must be 1 or 2"):
        best_response_curve(scalar_game, 3, [0.5])
