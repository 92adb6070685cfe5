"""Best responses, equilibria and certificates, checked against computations that
share nothing with the CasADi graphs or IPOPT: costs from a dense numpy solve of
the Stein equation, dense grids, and scipy root finding."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES, random_game, scalar_kwargs
from scipy.optimize import brentq, minimize_scalar

from model import Game, InadmissibleError, OptionError, ProbabilityError, discretize, spectral_radius
from model import steady_state_covariance
from nash import best_response, certify, solve
from nash.cli import main
from nash.equilibrium import pareto_front as _pareto

#: Agreement between methods, and with the independent reference (p, q).
EQ_ATOL = 1e-6
#: The independent reference is a root of brentq-composed best responses at
#: xtol 1e-12; it is limited by the bounded scalar minimiser's xatol 1e-10.
REF_ATOL = 1e-7


# ----------------------------------------------------------------- independent costs


class NumpyCosts:
    """J1, J2 from the dense numpy solve of Σ∞ (no CasADi)."""

    def __init__(self, game: Game) -> None:
        self.game = game
        self.em = discretize(game)

    def rho(self, p, q):
        return spectral_radius(self.em, p, q)

    def J(self, p, q):
        S = steady_state_covariance(self.em, p, q)
        base = self.em.J_tilde_star + float(np.sum(self.em.Lambda_tilde * S))
        g, c = self.game, self.game.cost_scale
        return (base + c * (g.lambda11 * (1 - p) + g.lambda12 * (1 - q)),
                base - c * (g.lambda21 * (1 - p) + g.lambda22 * (1 - q)))

    def objective(self, player, x, y):
        """Player's objective to minimise (J1, or −J2) at own x against y; inf outside D."""
        p, q = (x, y) if player == 1 else (y, x)
        if not self.rho(p, q) < 1:
            return math.inf
        J1, J2 = self.J(p, q)
        return J1 if player == 1 else -J2

    def best_response(self, player, y, n=2001):
        xs = np.linspace(0, 1, n)
        fs = np.array([self.objective(player, x, y) for x in xs])
        k = int(np.argmin(fs))
        lo, hi = xs[max(k - 1, 0)], xs[min(k + 1, n - 1)]
        r = minimize_scalar(lambda x: self.objective(player, x, y), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-12})
        return (r.x, r.fun) if r.fun <= fs[k] else (xs[k], fs[k])


def replace_game(game: Game, **changes) -> Game:
    return game.replace(**changes)


def reference_equilibrium(game: Game, q_bracket=(0.05, 0.95)):
    """The interior equilibrium as a root of q ↦ BR2(BR1(q)) − q."""
    nc = NumpyCosts(game)

    def d(q):
        return nc.best_response(2, nc.best_response(1, q, n=401)[0], n=401)[0] - q

    q = brentq(d, *q_bracket, xtol=1e-12)
    return nc.best_response(1, q, n=401)[0], q


@pytest.fixture(scope="module")
def references(scalar_game, pe_game):
    return {"scalar": reference_equilibrium(scalar_game), "pe": reference_equilibrium(pe_game)}


def _game(which, scalar_game, pe_game):
    return {"scalar": scalar_game, "pe": pe_game}[which]


# ----------------------------------------------------------------- equilibria


@pytest.mark.parametrize("which", ["scalar", "pe"])
@pytest.mark.parametrize("method", ["mcp", "mcp-newton", "iterative", "exhaustive"])
def test_every_method_finds_the_certified_reference_equilibrium(which, method, scalar_game, pe_game, references):
    game = _game(which, scalar_game, pe_game)
    res = solve(game, method)
    assert res.success and len(res.equilibria) == 1, res.message
    e = res.equilibria[0]
    assert e.certified and e.certificate.certified
    np.testing.assert_allclose([e.p, e.q], references[which], atol=REF_ATOL)
    ref = solve(game, "mcp").equilibria[0]
    np.testing.assert_allclose([e.p, e.q], [ref.p, ref.q], atol=EQ_ATOL)
    assert res.best == 0


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_no_deviation_on_a_dense_grid_beats_the_equilibrium(which, scalar_game, pe_game):
    game = _game(which, scalar_game, pe_game)
    e = solve(game).equilibria[0]
    nc = NumpyCosts(game)
    J1, J2 = nc.J(e.p, e.q)
    grid = np.linspace(0, 1, 4001)
    f1 = np.array([nc.objective(1, x, e.q) for x in grid])
    f2 = np.array([nc.objective(2, x, e.p) for x in grid])
    assert f1.min() >= J1 - 1e-9 * abs(J1)
    assert f2.min() >= -J2 - 1e-9 * abs(J2)
    np.testing.assert_allclose([e.J1, e.J2], [J1, J2], rtol=1e-12)


@pytest.mark.parametrize("seed", [2, 8, 9, 11, 21])
def test_methods_agree_on_random_games(seed):
    game = random_game(seed, n=int(1 + seed % 2))
    ref = solve(game, "mcp")
    assert ref.success, ref.message
    nc = NumpyCosts(game)
    for e in ref.equilibria:
        for player, own, other, val in ((1, e.p, e.q, e.J1), (2, e.q, e.p, -e.J2)):
            x_bf, f_bf = nc.best_response(player, other)
            assert f_bf >= val - 1e-8 * max(1, abs(val)), (player, x_bf, f_bf, own, val)
    for method in ("mcp-newton", "iterative", "exhaustive"):
        res = solve(game, method)
        got = sorted((e.p, e.q) for e in res.equilibria)
        want = sorted((e.p, e.q) for e in ref.equilibria)
        assert len(got) == len(want), (method, got, want, res.message)
        np.testing.assert_allclose(got, want, atol=EQ_ATOL)


def test_scaling_all_costs_does_not_change_the_equilibrium(scalar_game):
    """G x100 and every lambda x1e4 multiply both costs by 1e4: the same game."""
    scaled = replace_game(scalar_game, G=100 * scalar_game.G, lambda11=2.5e5, lambda12=1.7e5,
                          lambda21=2.5e5, lambda22=1.5e5)
    ref = solve(scalar_game).equilibria[0]
    for method in ("mcp", "mcp-newton", "iterative", "exhaustive"):
        res = solve(scaled, method)
        assert res.success, (method, res.message)
        np.testing.assert_allclose([res.equilibria[0].p, res.equilibria[0].q], [ref.p, ref.q], atol=EQ_ATOL)


def test_equilibrium_close_to_the_edge_of_D():
    """(p*, q*) = (BR1(1), 1) with rho = 0.996: found by every exact method and confirmed by numpy."""
    game = Game(A=0.5842, B1=0.9137, B2=0.609, G=2.4424, Q=0.5231, R1=0.3756, R2=2.952, lambda11=64.2196,
                lambda12=0.0, lambda21=0.0, lambda22=40.36, h=0.01, cost_per="time")
    nc = NumpyCosts(game)
    p_ref, _ = nc.best_response(1, 1.0)
    q_ref, _ = nc.best_response(2, p_ref)
    assert q_ref == 1.0 and nc.rho(p_ref, 1.0) > 0.99
    for method in ("mcp", "mcp-newton", "iterative", "exhaustive"):
        res = solve(game, method)
        assert res.success and len(res.equilibria) == 1, (method, res.message)
        e = res.equilibria[0]
        np.testing.assert_allclose([e.p, e.q], [p_ref, 1.0], atol=1e-7)


def test_kkt_point_that_is_not_an_equilibrium_is_set_aside():
    """The scalar example with costs per unit time: the only KKT point is a local, not a
    global, best response for player 2, so nothing is reported as an equilibrium."""
    game = Game(**scalar_kwargs(cost_per="time"))
    res = solve(game, "mcp")
    assert not res.success and not res.equilibria and "no equilibrium found" in res.message
    (kkt,) = res.rejected
    assert not kkt.certified and "player 2 gains" in kkt.certificate.reason
    # Independent: player 2 is better off at the deviation the certificate names.
    nc = NumpyCosts(game)
    q_dev = kkt.certificate.best_deviation[1]
    assert nc.J(kkt.p, q_dev)[1] > nc.J(kkt.p, kkt.q)[1] + 1.0
    # Alg. 3 stops because a best response does not exist (objective improves towards rho -> 1).
    it = solve(game, "iterative")
    assert not it.success and "no best response" in it.message


def test_random_three_state_game():
    game = random_game(7, n=3)
    res = solve(game, "mcp", starts=4)
    assert res.success and all(e.certified for e in res.equilibria)
    e = res.equilibria[0]
    nc = NumpyCosts(game)
    _x_bf, f_bf = nc.best_response(1, e.q, n=801)
    assert f_bf >= e.J1 - 1e-8 * abs(e.J1)
    newton = solve(game, "mcp-newton", starts=4).equilibria[0]
    np.testing.assert_allclose([newton.p, newton.q], [e.p, e.q], atol=EQ_ATOL)


@pytest.mark.parametrize("changes, bound", [({"lambda11": 0.5}, ("p", 0.0)), ({"lambda22": 0.5}, ("q", 0.0))])
def test_equilibrium_on_the_boundary_when_transmitting_is_cheap(changes, bound):
    """A player whose own transmissions cost little always transmits (probability 0 of not)."""
    game = Game(**scalar_kwargs(**changes))
    for method in ("mcp", "mcp-newton", "iterative", "exhaustive"):
        res = solve(game, method)
        assert res.success, (method, res.message)
        e = res.equilibria[0]
        assert getattr(e, bound[0]) == bound[1], (method, e.p, e.q)
        assert e.certified
    # Independent: at the bound the player's derivative points into the box.
    nc = NumpyCosts(game)
    e = solve(game).equilibria[0]
    step = 1e-6
    if bound[0] == "p":
        assert nc.J(step, e.q)[0] > nc.J(0.0, e.q)[0]
    else:
        assert nc.J(e.p, step)[1] < nc.J(e.p, 0.0)[1]


def test_pgd_lands_near_the_equilibrium_but_is_not_certified(scalar_game):
    res = solve(scalar_game, "pgd", starts=4, seed=3)
    exact = solve(scalar_game).equilibria[0]
    assert res.sigma == "truncated" and res.truncation == 400
    assert all(r.success for r in res.runs)
    for r in res.runs:
        # Alg. 1 with eta = kappa stops once |gradient| <= 1: the end points scatter by a few 1e-2.
        assert abs(r.p - exact.p) < 0.05 and abs(r.q - exact.q) < 0.05
    assert not any(e.certified for e in res.equilibria)


def test_solve_reports_ipopt_statistics(scalar_game):
    res = solve(scalar_game, "mcp")
    assert res.nit > 0 and res.nfev > 0 and res.solve_time_s > 0
    assert all(r.status.startswith("Solve_Succeeded") or r.status == "known" for r in res.runs if r.success)
    d = res.to_dict()
    json.dumps(d)
    assert {"p", "q", "J1", "J2", "certified", "deviation_gain", "kkt_residual"} <= set(d["equilibria"][0])


def test_pareto_dominance():
    from nash.certificate import Certificate
    from nash.equilibrium import Equilibrium

    cert = Certificate(0, 0, 0, 0, (0, 0), (0, 0), (0, 0), 0.5, None, (1, 1), True, "", "exact", None)

    def eq(J1, J2):
        return Equilibrium(0.5, 0.5, J1, J2, replace(cert, J1=J1, J2=J2), 1)

    front, best = _pareto([eq(10, 5), eq(12, 4), eq(11, 6)])
    assert front == (0, 2) and best is None      # 0 and 2 trade off
    front, best = _pareto([eq(10, 6), eq(12, 4)])
    assert front == (0,) and best == 0           # lower J1 and higher J2


# ----------------------------------------------------------------- best responses


@pytest.mark.parametrize("which", ["scalar", "pe"])
@pytest.mark.parametrize("player, against", [(1, 0.2), (1, 0.7), (2, 0.3), (2, 0.85)])
def test_best_response_matches_brute_force_grid(which, player, against, scalar_game, pe_game):
    game = _game(which, scalar_game, pe_game)
    br = best_response(game, player, against)
    assert br.success, br.message
    nc = NumpyCosts(game)
    x_bf, f_bf = nc.best_response(player, against)
    own = br.J if player == 1 else -br.J
    assert own <= f_bf + 1e-10 * abs(f_bf)
    assert abs(br.x - x_bf) < 1e-5


def test_best_response_whose_unconstrained_minimum_would_leave_D():
    """With a very expensive transmission player 1 wants p as high as possible; past the
    edge of D the plain linear solve still returns numbers, lower than the true optimum."""
    game = Game(**scalar_kwargs(lambda11=2000.0))
    nc = NumpyCosts(game)
    br = best_response(game, 1, 0.5)
    assert br.success and br.rho < 1
    _lo, hi = br.interval
    assert br.x < hi
    x_bf, _f_bf = nc.best_response(1, 0.5)
    assert abs(br.x - x_bf) < 1e-5
    # Outside D: the meaningless formula reports a lower "cost" a naive search would take.
    outside = np.linspace(hi + 1e-3, 1.0, 50)
    S_vals = [nc.J(x, 0.5)[0] for x in outside]
    assert min(S_vals) < br.J


def test_best_response_that_does_not_exist_is_reported():
    game = random_game(8)
    br = best_response(game, 2, 1.0)
    assert not br.success and br.status == "no_minimiser"
    assert br.edge is not None and "no best response" in br.message
    # Here ρ falls as q grows, so D is [edge, 1] and the edge is the lower end.
    lo, hi = br.interval
    assert br.edge == lo and lo > 0 and hi == 1.0
    # Independent: player 2's J2 keeps growing as q approaches the edge from inside D.
    nc = NumpyCosts(game)
    xs = br.edge + (hi - lo) * np.array([1e-1, 1e-2, 1e-3, 1e-4, 1e-5])
    assert all(nc.rho(1.0, x) < 1 for x in xs)
    J2 = [nc.J(1.0, x)[1] for x in xs]
    assert all(np.diff(J2) > 0)


def test_ipopt_failure_is_reported_as_failure(scalar_game):
    br = best_response(scalar_game, 1, 0.5, ipopt_options={"ipopt.max_iter": 1})
    assert not br.success and br.status == "Maximum_Iterations_Exceeded"
    assert "not a verified best response" in br.message


def test_pgd_best_response_stops_when_the_gradient_is_below_one(scalar_game):
    """Alg. 1 with eta = kappa = 1e-4 stops once eta |grad| <= kappa."""
    br = best_response(scalar_game, 1, 0.5, method="pgd", x0=0.9)
    assert br.success
    nc = NumpyCosts(scalar_game)
    h = 1e-6
    grad = (nc.J(br.x + h, 0.5)[0] - nc.J(br.x - h, 0.5)[0]) / (2 * h)
    assert abs(grad) <= 1.0 + 1e-3


def test_certificate_rejects_a_point_that_is_not_an_equilibrium(scalar_game):
    c = certify(scalar_game, 0.3, 0.6)
    assert not c.certified and c.deviation_gain[0] > 1e-3
    # 3e-5 off: the gains (quadratic) are within tolerance, the distance estimate is not.
    e = solve(scalar_game).equilibria[0]
    c = certify(scalar_game, e.p + 3e-5, e.q - 3e-5)
    assert not c.certified and "estimated distance" in c.reason
    assert 1e-5 < c.distance_estimate < 1e-4
    c = certify(scalar_game, 0.97, 0.5)
    assert not c.certified and "not admissible" in c.reason


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize("value", [1.5, -0.1, float("nan"), "x"])
def test_opponent_probability_outside_unit_interval(scalar_game, value):
    with pytest.raises(ProbabilityError, match="opponent must be a number in \\[0, 1\\]"):
        best_response(scalar_game, 1, value)


@pytest.mark.parametrize("player", [0, 3, "1", True])
def test_player_must_be_one_or_two(scalar_game, player):
    with pytest.raises(OptionError, match="player must be 1 or 2"):
        best_response(scalar_game, player, 0.5)


def test_unknown_methods_and_backends_list_the_valid_ones(scalar_game):
    with pytest.raises(OptionError, match="method must be one of \\['ipopt', 'newton', 'pgd'\\]"):
        best_response(scalar_game, 1, 0.5, method="brent")
    with pytest.raises(OptionError, match="method must be one of .*mcp-newton"):
        solve(scalar_game, "simplex")
    with pytest.raises(OptionError, match="sigma must be one of \\['exact', 'truncated'\\]"):
        solve(scalar_game, sigma="dense")
    with pytest.raises(OptionError, match="starts must be >= 1"):
        solve(scalar_game, starts=0)


def test_no_admissible_point_is_no_best_response():
    game = random_game(3)
    nc = NumpyCosts(game)
    assert all(nc.rho(0.5, q) >= 1 for q in np.linspace(0, 1, 101))
    br = best_response(game, 2, 0.5)
    assert not br.success and br.status == "no_admissible_point" and math.isnan(br.x)
    assert "rho >= 1 for every q" in br.message


# ----------------------------------------------------------------- CLI


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


SCALAR = str(EXAMPLES / "scalar.toml")


def test_cli_solve_json(capsys):
    code, out, _ = run(capsys, "solve", SCALAR, "--json")
    d = json.loads(out)
    assert code == 0 and d["method"] == "mcp" and d["sigma"] == "exact"
    (e,) = d["equilibria"]
    assert e["certified"] is True and len(e["deviation_gain"]) == 2
    assert "wall_time_s" in d


def test_cli_solve_human_readable(capsys):
    code, out, _ = run(capsys, "solve", SCALAR)
    assert code == 0 and "CERTIFIED" in out and "p* = 0.39212" in out


def test_cli_br_json_matches_api(capsys, scalar_game):
    code, out, _ = run(capsys, "br", SCALAR, "--player", "2", "--against", "0.4", "--json")
    d = json.loads(out)
    ref = best_response(scalar_game, 2, 0.4)
    assert code == 0 and d["success"] is True
    np.testing.assert_allclose([d["x"], d["J"]], [ref.x, ref.J], rtol=1e-12)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", SCALAR, "--method", "simplex"], "--method must be one of"),
        (["solve", SCALAR, "--sigma", "dense"], "sigma must be one of"),
        (["solve", SCALAR, "--truncation", "10"], "--truncation applies only"),
        (["br", SCALAR, "--player", "3", "--against", "0.5"], "--player must be 1 or 2"),
        (["br", SCALAR, "--player", "1", "--against", "nan"], "--against must be a number"),
        (["br", SCALAR, "--player", "1", "--against", "0.5", "--method", "bfgs"], "--method must be one of"),
        (["solve", SCALAR, "--starts", "0"], "--starts must be an integer >= 1"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
