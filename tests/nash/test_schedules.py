"""The game of scheduling policies against brute force on the independent reference.

Every cost here comes from :meth:`tests.reference.Reference.periodic_covariances` (the recursion on full
matrices, iterated to convergence): the best responses over every period and offset, the mutual ones, the
Bernoulli player's best response on a fine grid, and the bimatrix game of the mixed equilibrium.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from model import OptionError, load_game
from model.errors import PolicyError
from model.policies import Bernoulli, Periodic
from nash import solve, solve_schedules
from nash.schedules import tradeoff
from tests.helpers import EXAMPLES
from tests.reference import reference

#: Costs from the reference and from the package agree to this.
COST_RTOL = 1e-9
#: The Bernoulli player's brute-force grid.
GRID = 1001


def ref_costs(game, pol1, pol2):
    """Both costs of a pair by the reference's dense Kronecker solve; ArithmeticError outside D."""
    ref = reference(game)
    L = math.lcm(pol1.cycle, pol2.cycle)
    sigmas, rho = ref.periodic_steady_state(pol1, pol2, L)
    if not rho < 1.0:
        raise ArithmeticError(f"rho = {rho} >= 1")
    E = ref.J_tilde_star + np.mean([np.sum(ref.Lambda_tilde * S) for S in sigmas])
    r1, r2 = pol1.rate, pol2.rate
    J1 = E + ref.c * (game.lambda11 * r1 + game.lambda12 * r2)
    J2 = E - ref.c * (game.lambda21 * r1 + game.lambda22 * r2)
    return J1, J2


def strategies(K):
    return [Periodic(k, o) for k in range(1, K + 1) for o in range(k)]


@pytest.fixture(scope="module")
def scalar():
    return load_game(EXAMPLES / "scalar.toml")


@pytest.fixture(scope="module")
def brute_periodic(scalar):
    """Both players' costs over every period and offset up to K = 4, from the reference."""
    K = 4
    s = strategies(K)
    J1 = np.zeros((len(s), len(s)))
    J2 = np.zeros_like(J1)
    for i, a in enumerate(s):
        for j, b in enumerate(s):
            J1[i, j], J2[i, j] = ref_costs(scalar, a, b)
    return K, s, J1, J2


def test_periodic_equilibria_are_the_brute_force_mutual_best_responses(scalar, brute_periodic):
    K, s, J1, J2 = brute_periodic
    res = solve_schedules(scalar, "periodic", max_period=K)
    tol1 = COST_RTOL * np.abs(J1).max()
    tol2 = COST_RTOL * np.abs(J2).max()
    mutual = [
        (a, b)
        for i, a in enumerate(s)
        for j, b in enumerate(s)
        if J1[i, j] <= J1[:, j].min() + tol1 and J2[i, j] >= J2[i, :].max() - tol2
    ]
    # The package reports one representative per relative phase: player 1's offset is 0.
    want = {(a.period, b.period, (b.offset - a.offset) % math.gcd(a.period, b.period)) for a, b in mutual}
    got = {(e.policy1.period, e.policy2.period, e.policy2.offset) for e in res.equilibria}
    assert got == want
    for e in res.equilibria:
        np.testing.assert_allclose((e.J1, e.J2), ref_costs(scalar, e.policy1, e.policy2), rtol=COST_RTOL)
        assert e.certified and max(e.gains) <= max(e.tolerance)


def test_without_a_pure_equilibrium_the_mixed_one_is_an_equilibrium_of_the_brute_force_bimatrix(
    scalar, brute_periodic
):
    K, s, J1, J2 = brute_periodic
    res = solve_schedules(scalar, "periodic", max_period=K)
    assert not res.equilibria  # the scalar example's periodic game has none: player 2 avoids player 1's phase
    m = res.mixed
    x = np.array([{p: w for p, w in m.player1}.get(a, 0.0) for a in s])
    y = np.array([{p: w for p, w in m.player2}.get(b, 0.0) for b in s])
    assert math.isclose(x.sum(), 1.0, rel_tol=1e-9) and math.isclose(y.sum(), 1.0, rel_tol=1e-9)
    # Neither player gains by a pure deviation on the reference's payoffs (-J1, J2).
    u1, u2 = -J1 @ y, x @ J2
    assert np.max(u1) - x @ u1 <= 1e-8 * np.abs(J1).max()
    assert np.max(u2) - u2 @ y <= 1e-8 * np.abs(J2).max()
    np.testing.assert_allclose((m.J1, m.J2), (x @ J1 @ y, x @ J2 @ y), rtol=COST_RTOL)
    # And the pure game has none: its min-max exceeds its max-min.
    assert m.upper > m.lower


@pytest.mark.parametrize("periodic", [1, 2])
def test_a_periodic_player_against_a_bernoulli_one(scalar, periodic):
    """At each equilibrium the Bernoulli player's probability is its best response on a fine grid of the
    reference's costs, and the period is the best of 1..K against it."""
    K = 5
    classes = ("periodic", "bernoulli") if periodic == 1 else ("bernoulli", "periodic")
    res = solve_schedules(scalar, classes, max_period=K)
    assert res.equilibria, res.message
    for e in res.equilibria:
        per = e.policy1 if periodic == 1 else e.policy2
        ber = e.policy2 if periodic == 1 else e.policy1

        def pair(pp, bb):
            return (pp, bb) if periodic == 1 else (bb, pp)

        # The Bernoulli player's objective on a grid of its admissible probabilities.
        xs = np.linspace(0.0, 1.0, GRID)
        vals = []
        for x in xs:
            try:
                j1, j2 = ref_costs(scalar, *pair(per, Bernoulli(float(x))))
            except ArithmeticError:  # outside D: the reference's recursion diverges
                vals.append(np.inf)
                continue
            vals.append(-j2 if periodic == 1 else j1)
        best = float(np.min(vals))
        mine = ref_costs(scalar, *pair(per, ber))
        own = -mine[1] if periodic == 1 else mine[0]
        assert own <= best + COST_RTOL * abs(best)  # no grid point beats it
        # The periodic player's period against it, among 1..K.
        js = [ref_costs(scalar, *pair(Periodic(k), ber))[0 if periodic == 1 else 1] for k in range(1, K + 1)]
        pj = mine[0] if periodic == 1 else mine[1]
        assert (
            (pj <= min(js) + COST_RTOL * abs(pj)) if periodic == 1 else (pj >= max(js) - COST_RTOL * abs(pj))
        )
        assert e.certified


def test_a_best_deviation_at_the_end_of_the_range_is_noted(scalar):
    """With periods up to 1 only, the periodic player's only period is the end of its range."""
    res = solve_schedules(scalar, ("periodic", "bernoulli"), max_period=1)
    (e,) = res.equilibria
    assert e.policy1 == Periodic(1) and any("end of its range (period 1)" in n for n in e.notes)


def test_the_default_range_is_four_expected_intervals_at_the_bernoulli_equilibrium(scalar):
    eq = solve(scalar).equilibria[0]
    res = solve_schedules(scalar, ("periodic", "bernoulli"))
    assert res.max_periods == (math.ceil(4 / (1 - eq.p)), None)
    assert "4 x its expected interval" in res.range_note
    assert res.bernoulli[0]["p"] == pytest.approx(eq.p, abs=1e-12)


def test_the_result_as_json_and_text(scalar):
    res = solve(scalar, policy=("periodic", "bernoulli"), max_period=4)
    d = json.loads(json.dumps(res.to_dict()))
    (e,) = d["equilibria"]
    assert e["policy1"]["kind"] == "periodic" and set(e["policy2"]) == {"kind", "p"}
    assert {"J1", "J2", "rate1", "rate2", "rho", "certified"} <= set(e)
    assert d["mixed"] is None and d["classes"] == ["periodic", "bernoulli"]
    text = res.format("scalar")
    assert "CERTIFIED" in text and "beside it, the Bernoulli equilibrium" in text
    mixed = solve(scalar, policy="periodic", max_period=4).to_dict()["mixed"]
    assert mixed is not None and {"period", "offset", "weight"} <= set(mixed["player2"][0])


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"policy": "random"}, PolicyError, "policy must be one of"),
        ({"policy": ("periodic",)}, PolicyError, "policy must be one of"),
        ({"policy": "periodic", "max_period": 0}, OptionError, "max_period must be an integer >= 1"),
        ({"policy": "periodic", "max_period": 2.5}, OptionError, "max_period must be an integer >= 1"),
        (
            {"policy": "periodic", "max_period": 400},
            PolicyError,
            r"would need about .* floating-point operations",
        ),
        # Absurd ranges are refused at once (the estimate has closed forms, it does not loop over them).
        (
            {"policy": "periodic", "max_period": 10**6},
            PolicyError,
            r"periods up to 1000000, 1000000 would need about \d\.\de\+\d+ floating-point",
        ),
        (
            {"policy": ("periodic", "bernoulli"), "max_period": 10**12},
            PolicyError,
            r"periods up to 1000000000000 would need about",
        ),
        ({"policy": "periodic", "method": "pgd"}, PolicyError, "method applies to the Bernoulli game"),
        ({"policy": "periodic", "sigma": "exact"}, PolicyError, "sigma applies to the Bernoulli game"),
        ({"max_period": 3}, PolicyError, "max_period applies to a periodic player"),
    ],
)
def test_bad_requests_are_one_line(scalar, kwargs, error, match):
    with pytest.raises(error, match=match):
        solve(scalar, **kwargs)
    with pytest.raises(PolicyError, match="both players Bernoulli is the paper's game"):
        solve_schedules(scalar, "bernoulli")


def test_the_tradeoff_curves_are_the_reference_costs_and_the_preference_is_the_better_best_policy(scalar):
    t = tradeoff(scalar, points=11, max_period=5)
    assert t.range_note == "periods 1..5 (as given)" and "range: periods 1..5 (as given)" in t.format()
    p, q = t.bernoulli
    ref = reference(scalar)
    for pt in t.players:
        own_cost = 0 if pt.player == 1 else 1
        for rate, E, J in list(zip(pt.bernoulli_rates, pt.bernoulli_E, pt.bernoulli_J))[::3]:
            own = Bernoulli(1.0 - rate)
            pair = (own, pt.opponent) if pt.player == 1 else (pt.opponent, own)
            if not math.isfinite(E):
                assert ref.rho(pair[0].p, pair[1].p) >= 1.0 - 1e-9
                continue
            np.testing.assert_allclose(J, ref_costs(scalar, *pair)[own_cost], rtol=COST_RTOL)
        js = []
        for k in range(1, 6):
            pair = (Periodic(k), pt.opponent) if pt.player == 1 else (pt.opponent, Periodic(k))
            js.append(ref_costs(scalar, *pair)[own_cost])
        np.testing.assert_allclose(pt.periodic_J, js, rtol=COST_RTOL)
        best_periodic = min(js) if pt.player == 1 else max(js)
        eq = ref.costs(p, q)[own_cost]
        better_periodic = best_periodic < eq if pt.player == 1 else best_periodic > eq
        assert pt.prefers == ("periodic" if better_periodic else "bernoulli")
        assert pt.best_periodic[1] == pytest.approx(best_periodic, rel=COST_RTOL)
    assert "prefers the" in t.format() and json.dumps(t.to_dict())


@pytest.mark.parametrize("n, K1, K2", [(1, 7, 9), (2, 12, 5), (30, 6, 4), (1, 6, None), (30, None, 8)])
def test_the_work_estimate_is_the_sum_over_every_pair_of_the_range(n, K1, K2):
    """The closed forms of :func:`game_work` against the plain sum of one period map's work per phase."""
    from model.periodic import schedule_work
    from nash.schedules.game import PROBABILITY_SCAN, game_work

    if K1 and K2:
        plain = sum(
            math.gcd(a, b) * schedule_work(n, math.lcm(a, b))
            for a in range(1, K1 + 1)
            for b in range(1, K2 + 1)
        )
    else:
        K = K1 or K2
        plain = sum((PROBABILITY_SCAN + 100 + K) * schedule_work(n, k) for k in range(1, K + 1))
    assert game_work(n, K1, K2) == pytest.approx(plain, rel=1e-12)


def test_a_bernoulli_player_whose_only_admissible_probability_is_zero_best_responds_with_it():
    """At h = 1 the scalar example against a period of 10 or more is admissible for player 1 only at
    p = 0 (transmitting at every step): its best response there is p = 0, not "none", and the
    equilibrium at the end of player 2's range says so."""
    from model import Game
    from tests.helpers import scalar_kwargs

    game = Game(**scalar_kwargs(h=1.0))
    K = 10
    # The reference's radius: any p > 0 leaves D against period K.
    with pytest.raises(ArithmeticError):
        ref_costs(game, Bernoulli(1e-12), Periodic(K))
    res = solve_schedules(game, ("bernoulli", "periodic"), max_period=K)
    (e,) = res.equilibria
    assert e.certified and e.policy1 == Bernoulli(0.0) and e.policy2 == Periodic(K)
    assert any("end of its range" in note for note in e.notes)
    assert (e.J1, e.J2) == pytest.approx(ref_costs(game, Bernoulli(0.0), Periodic(K)), rel=COST_RTOL)


def test_the_work_estimate_counts_the_calls_so_a_long_range_at_a_tiny_h_is_cut(scalar):
    """At h = 1e-6 the default ranges are hundreds of periods: cheap in flops at n = 1, but about a
    million evaluations; the estimate counts each evaluation's and each step's calls, and the
    default range is cut to the longest that fits its work, with a note saying so."""
    from model import Game
    from nash.schedules.game import DEFAULT_GAME_WORK, default_max_periods, game_work
    from tests.helpers import scalar_kwargs

    game = Game(**scalar_kwargs(h=1e-6))
    rates = [{"rate1": 0.01, "rate2": 0.005}]
    for classes in [("bernoulli", "periodic"), ("periodic", "bernoulli"), ("periodic", "periodic")]:
        ks, note = default_max_periods(game, classes, rates)
        # Four expected intervals, 1 / rate, of each periodic player.
        uncut = [
            round(4 / rates[0][f"rate{i + 1}"]) if c == "periodic" else None for i, c in enumerate(classes)
        ]
        assert game_work(1, *uncut) > DEFAULT_GAME_WORK
        assert game_work(1, *ks) <= DEFAULT_GAME_WORK
        # The cut is the longest: one period more on the longest range no longer fits.
        longer = [None if k is None else k + (k == max(x for x in ks if x)) for k in ks]
        assert game_work(1, *longer) > DEFAULT_GAME_WORK
        assert all(k is None or k < u for k, u in zip(ks, uncut))
        assert all(f"cut from {u} to fit" in note for u in uncut if u)
    # A range asked for explicitly is not cut: past the hard limit it is refused.
    with pytest.raises(PolicyError, match=r"periods up to 800 would need about .* \(limit"):
        solve_schedules(game, ("bernoulli", "periodic"), max_period=800)


def test_a_player_that_never_transmits_gets_the_fallback_range():
    """Rate 0 at the Bernoulli equilibrium (q* = 1) has no expected interval to take the range from."""
    from nash.schedules.game import FALLBACK_MAX_PERIOD, default_max_periods

    game = load_game("examples/pursuit_evasion.toml")
    ks, note = default_max_periods(game, ("periodic", "periodic"), [{"rate1": 0.25, "rate2": 0.0}])
    assert ks == [16, FALLBACK_MAX_PERIOD]
    assert note == (
        "player 1: periods 1..16 (4 x its expected interval 4 at the Bernoulli equilibrium); "
        "player 2: periods 1..20 (it never transmits at the Bernoulli equilibrium)"
    )


def test_where_even_period_1_is_above_the_default_work_the_range_is_1_and_past_the_limit_refused():
    """At n = 20 one period against a Bernoulli player is above DEFAULT_GAME_WORK but below
    MAX_GAME_WORK: the default range is 1, said so; at n = 30 it is above both and refused at once."""
    from nash.schedules.game import DEFAULT_GAME_WORK, MAX_GAME_WORK, default_max_periods, game_work
    from tests.helpers import formation_game

    game = formation_game(20)
    assert DEFAULT_GAME_WORK < game_work(20, 1, None) <= MAX_GAME_WORK
    ks, note = default_max_periods(game, ("periodic", "bernoulli"), [{"rate1": 0.25, "rate2": 0.2}])
    assert ks == [1, None] and "cut from 16 to the shortest range" in note
    big = formation_game(30)
    assert game_work(30, 1, None) > MAX_GAME_WORK
    with pytest.raises(PolicyError, match=r"even period 1 would need about .* at n = 30 .* out of reach"):
        solve_schedules(big, ("periodic", "bernoulli"), max_period=1)
