"""Threshold (event-triggered) policies: the class, the exact scalar route and the Monte Carlo engine.

The independent computations are written here: the stationary law of the scalar chain by a
transition matrix on a fine grid of ``[−d, d]`` (Gaussian cell probabilities, its stationary
vector, Richardson-extrapolated in the grid size), and the costs from :mod:`tests.reference`'s
``Φ``, ``W``, ``Λ̃`` and ``J̃*`` (quadrature, not the package's Van Loan exponentials).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ndtr

from model import Game, InadmissibleError, OptionError, PolicyError, cost_model
from model.montecarlo import (
    MAX_MONTE_CARLO_BYTES,
    BlockSpec,
    check_divergence,
    monte_carlo_batch,
    run_block,
)
from model.policies import Bernoulli, Periodic, Threshold, policy_from_dict
from model.threshold import threshold_law
from tests.helpers import scalar_kwargs
from tests.reference import reference

#: The Nyström law against the extrapolated transition matrix (the issue's 1e-8, with room for the grid).
LAW_ATOL = 1e-9
#: Costs of the exact route against the reference's matrices (the reference's quadrature is ~1e-13 relative).
COST_RTOL = 1e-9


def transition_matrix_law(a: float, sigma: float, d: float, cells: int) -> tuple[float, float]:
    """``(rate, E e²)`` of the post-reset chain from a transition matrix on ``cells`` cells of ``[−d, d]``.

    State 0 is the atom at 0 (a transmission), states ``1 … cells`` the cells, each represented by
    its midpoint; a cell's second moment is its midpoint's square plus ``width²/12``.
    """
    edges = np.linspace(-d, d, cells + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    src = np.concatenate([[0.0], mid])
    cdf = ndtr((edges[None, :] - a * src[:, None]) / sigma)
    P = np.empty((cells + 1, cells + 1))
    P[:, 1:] = np.diff(cdf, axis=1)
    P[:, 0] = 1.0 - P[:, 1:].sum(axis=1)
    A = P.T - np.eye(cells + 1)
    A[0, :] = 1.0  # replace one balance equation by the normalisation
    b = np.zeros(cells + 1)
    b[0] = 1.0
    pi = np.linalg.solve(A, b)
    return float(pi[0]), float(pi[1:] @ (mid**2 + (2 * d / cells) ** 2 / 12))


def extrapolated_law(a: float, sigma: float, d: float) -> tuple[float, float]:
    """Richardson extrapolation of the transition-matrix law (its error is O(cells⁻²))."""
    r1, m1 = transition_matrix_law(a, sigma, d, 800)
    r2, m2 = transition_matrix_law(a, sigma, d, 1600)
    return (4 * r2 - r1) / 3, (4 * m2 - m1) / 3


# ----------------------------------------------------------------------------------------- the class


def test_a_threshold_round_trips_and_labels_itself():
    for pol in (Threshold(1.5), Threshold(math.inf, [[2.0, 0.5], [0.5, 1.0]]), Threshold(0.0, 3.0)):
        assert policy_from_dict(pol.to_dict()) == pol
        assert not pol.open_loop and pol.kind == "threshold"
    # JSON writes inf as null; reading null back gives inf.
    assert policy_from_dict({"kind": "threshold", "delta": None}) == Threshold(math.inf)
    assert Threshold(1.5).label() == "threshold(delta=1.5)"
    assert Threshold(0.0).open_loop_equivalent() == Bernoulli(0.0)
    assert Threshold(math.inf).open_loop_equivalent() == Bernoulli(1.0)
    assert Threshold(0.5).open_loop_equivalent() is None
    np.testing.assert_array_equal(Threshold(1.0).weight_matrix(2), np.eye(2))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Threshold(-1.0), r"delta must be a number >= 0 \(or inf: never transmit\), got -1.0"),
        (lambda: Threshold(math.nan), "delta must be a number >= 0"),
        (lambda: Threshold("1"), "delta must be a number >= 0"),
        (lambda: Threshold(True), "delta must be a number >= 0"),
        (lambda: Threshold(1.0, [[1.0, 2.0], [0.0, 1.0]]), "weight must be symmetric"),
        (lambda: Threshold(1.0, [[1.0, 0.0], [0.0, -1.0]]), "weight must be positive definite"),
        (lambda: Threshold(1.0, [[1.0, 0.0]]), r"weight must be a square matrix, got shape \(1, 2\)"),
        (lambda: Threshold(1.0, [[1.0, math.inf], [math.inf, 1.0]]), "weight must have finite entries"),
        (
            lambda: Threshold(1.0, [[1.0, 0.0], [0.0, 1.0]]).weight_matrix(1, "policy1.weight"),
            r"policy1.weight must be 1x1 for a game with n = 1, got 2x2",
        ),
        (lambda: Threshold(1.0).rate, "depends on the game"),
        (lambda: Threshold(1.0).keep(0), "depends on the estimation error"),
        (lambda: policy_from_dict({"kind": "threshold"}), "a threshold policy needs delta"),
        (lambda: policy_from_dict({"kind": "threshold", "delta": 1, "S": 1}), "takes delta, weight"),
    ],
)
def test_a_bad_threshold_is_one_line_naming_the_field(make, match):
    with pytest.raises(PolicyError, match=match):
        make()


# ------------------------------------------------------------------------- the exact scalar route


@pytest.mark.parametrize(
    "d, rate, second_moment",
    [(1.5, 0.2185, 0.4776), (2.0, 0.1446, 0.8600)],
)
def test_the_random_walk_with_resets_has_the_issues_post_reset_law(d, rate, second_moment):
    # a = 1, unit noise: the issue's numbers are those of the POST-reset error (the pre-reset second
    # moment is a² E e² + σ² = E e² + 1).
    law = threshold_law(1.0, 1.0, d)
    ref_rate, ref_m = extrapolated_law(1.0, 1.0, d)
    assert law.rate == pytest.approx(ref_rate, abs=LAW_ATOL)
    assert law.second_moment == pytest.approx(ref_m, abs=LAW_ATOL)
    assert round(law.rate, 4) == rate and round(law.second_moment, 4) == second_moment
    assert law.error < LAW_ATOL


@pytest.mark.parametrize("a, sigma2, d", [(1.0506, 0.16242, 0.3), (0.5, 1.0, 3.0), (-0.9, 0.5, 1.0)])
def test_the_fredholm_law_matches_the_transition_matrix(a, sigma2, d):
    law = threshold_law(a, sigma2, d)
    ref_rate, ref_m = extrapolated_law(a, math.sqrt(sigma2), d)
    assert law.rate == pytest.approx(ref_rate, abs=LAW_ATOL)
    assert law.second_moment == pytest.approx(ref_m, abs=LAW_ATOL)


def test_the_exact_route_costs_follow_from_the_reference_matrices(scalar_game):
    ref = reference(scalar_game)
    cm = cost_model(scalar_game)
    # S = 2: the reset level is delta / sqrt(S).
    rate, m = extrapolated_law(ref.Phi[0, 0], math.sqrt(ref.W[0, 0]), 0.3 / math.sqrt(2.0))
    for pol2 in (Bernoulli(0.0), Periodic(1), Threshold(0.0)):
        est = cm.estimate_policies(Threshold(0.3, 2.0), pol2)
        assert est.exact and est.method == "fredholm"
        E = ref.J_tilde_star + ref.Lambda_tilde[0, 0] * m
        g = scalar_game
        want1 = E + ref.c * (g.lambda11 * rate + g.lambda12)
        want2 = E - ref.c * (g.lambda21 * rate + g.lambda22)
        np.testing.assert_allclose([est.J1, est.J2], [want1, want2], rtol=COST_RTOL)
        assert est.rate1 == pytest.approx(rate, abs=LAW_ATOL) and est.rate2 == 1.0
        assert est.J1_ci == (est.J1, est.J1)
    # The second player thresholding against the first transmitting every step: its own block.
    est = cm.estimate_policies(Bernoulli(0.0), Threshold(0.4))
    rate, m = extrapolated_law(ref.Phi[1, 1], math.sqrt(ref.W[1, 1]), 0.4)
    assert est.exact and est.rate2 == pytest.approx(rate, abs=LAW_ATOL)
    np.testing.assert_allclose(est.Sigma, [[0.0, 0.0], [0.0, m]], atol=LAW_ATOL)


def test_delta_zero_is_transmitting_every_step(scalar_game):
    cm = cost_model(scalar_game)
    want = cm.evaluate_policies(Bernoulli(0.0), Bernoulli(0.4))
    est = cm.estimate_policies(Threshold(0.0), Bernoulli(0.4))
    assert est.exact and (est.J1, est.J2) == (want.J1, want.J2)
    # Simulated, a threshold of 0 resets at every step: against a player that does too, the error is 0 and
    # the costs are exactly those of p = q = 0, with no spread at all.
    zero = cm.evaluate_policies(Bernoulli(0.0), Bernoulli(0.0))
    mc = cm.estimate_policies(Threshold(0.0), Threshold(0.0), "montecarlo", paths=10, steps=50, seed=1)
    assert not mc.exact and mc.J1_ci == (pytest.approx(zero.J1, rel=1e-14),) * 2
    assert mc.rate1 == mc.rate2 == 1.0 and np.all(mc.Sigma == 0.0)
    # The Fredholm route is continuous at 0 (the rate falls by about 2 δ / (σ √(2π))).
    tiny = cm.estimate_policies(Threshold(1e-12), Bernoulli(0.0))
    assert tiny.exact and tiny.J1 == pytest.approx(zero.J1, rel=1e-11)


def test_a_very_large_threshold_is_never_transmitting():
    # A stable error block (Φ11 ≈ 0.79): a threshold of about 11 stationary deviations is never reached.
    game = Game(**scalar_kwargs(A=-1.0, h=0.5))
    cm = cost_model(game)
    never = cm.evaluate_policies(Bernoulli(1.0), Bernoulli(0.0))
    assert never.admissible
    est = cm.estimate_policies(Threshold(40.0), Bernoulli(0.0))
    assert est.exact and est.rate1 < 1e-12
    np.testing.assert_allclose([est.J1, est.J2], [never.J1, never.J2], rtol=1e-10)
    assert cm.estimate_policies(Threshold(math.inf), Bernoulli(0.0)).J1 == never.J1


def test_never_transmitting_on_an_unstable_error_is_refused(scalar_game):
    cm = cost_model(scalar_game)
    with pytest.raises(
        InadmissibleError, match=r"threshold\(delta=inf\), Bernoulli\(p=0\) has no stationary"
    ):
        cm.estimate_policies(Threshold(math.inf), Bernoulli(0.0))
    # A Bernoulli player that keeps its (unstable, Φ11 > 1) block too long against a finite threshold: the
    # threshold player's block stays bounded, the other diverges.
    em = cm.error_model
    p = 0.95
    assert check_divergence(em, Bernoulli(p), Threshold(0.3)) == pytest.approx(p * em.Phi[0, 0] ** 2)
    with pytest.raises(InadmissibleError, match=r"rho = 1\.0\d+ >= 1"):
        cm.estimate_policies(Bernoulli(p), Threshold(0.3), paths=10, steps=10)
    assert check_divergence(em, Periodic(50), Threshold(0.3)) == 0.0
    with pytest.raises(PolicyError, match="has no exact route"):
        cm.estimate_policies(Threshold(0.3), Threshold(0.3), "exact")


def test_a_threshold_beyond_the_exact_routes_reach_is_simulated(scalar_game):
    # 100 / σ ≈ 250 noise deviations would need over 12 000 Nyström nodes.
    cm = cost_model(scalar_game)
    with pytest.raises(
        PolicyError, match=r"out of reach: the exact route needs \d+ Nystrom nodes .* \(limit 4000\)"
    ):
        cm.estimate_policies(Threshold(100.0), Bernoulli(0.0), "exact")
    est = cm.estimate_policies(Threshold(100.0), Bernoulli(0.0), paths=10, steps=200, seed=1)
    assert not est.exact and est.method == "monte carlo"


def test_a_blow_up_during_the_simulation_is_caught():
    # Built by hand, past the check that refuses such a pair: nobody ever resets an expanding error.
    spec = BlockSpec(
        Phi=2.0 * np.eye(2),
        root=np.eye(2),
        n=1,
        steps=2000,
        burn_in=0,
        batches=1,
        seed=0,
        kind=np.zeros((2, 1), dtype=np.int64),
        p=np.ones((2, 1)),
        period=np.ones((2, 1), dtype=np.int64),
        offset=np.zeros((2, 1), dtype=np.int64),
        delta2=np.zeros((2, 1)),
        weight=np.ones((2, 1, 1, 1)),
    )
    with pytest.raises(InadmissibleError, match="the simulation diverged at step 512"):
        run_block(spec, 0, 4)


# ----------------------------------------------------------------------------------- Monte Carlo


def test_the_monte_carlo_agrees_with_the_exact_route(scalar_game):
    cm = cost_model(scalar_game)
    exact = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0))
    mc = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0), "montecarlo", paths=50, steps=4000, seed=11)
    assert not mc.exact and mc.method == "monte carlo"
    for key in ("J1", "J2", "rate1"):
        lo, hi = getattr(mc, f"{key}_ci")
        assert lo <= getattr(exact, key) <= hi, key
    assert mc.J1_ci[1] - mc.J1_ci[0] < 0.2  # a precise estimate (0.1 %), not a vacuous interval
    np.testing.assert_allclose(mc.Sigma[0, 0], exact.Sigma[0, 0], rtol=0.02)


def test_the_monte_carlo_agrees_with_exact_open_loop_costs(scalar_game, pe_game):
    for game, pair in (
        (scalar_game, (Periodic(3), Bernoulli(0.5))),
        (pe_game, (Periodic(2), Bernoulli(0.6))),
    ):
        cm = cost_model(game)
        exact = cm.evaluate_policies(*pair)
        mc = cm.estimate_policies(*pair, "montecarlo", paths=40, steps=3000, seed=3)
        assert mc.J1_ci[0] <= exact.J1 <= mc.J1_ci[1]
        assert mc.J2_ci[0] <= exact.J2 <= mc.J2_ci[1]
        assert mc.rate2_ci[0] <= exact.rate2 <= mc.rate2_ci[1]


def test_with_few_paths_the_intervals_are_batch_means_over_time(scalar_game):
    cm = cost_model(scalar_game)
    exact = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0))
    mc = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0), "montecarlo", paths=4, steps=10_000, seed=2)
    assert mc.ci_method == "by batch means over 20 stretches of time"
    assert mc.J1_ci[0] <= exact.J1 <= mc.J1_ci[1]


def test_at_equal_rates_threshold_beats_periodic_beats_bernoulli(scalar_game):
    # Player 2 transmits every step, player 1 at rate 1/k in each class: the threshold's rate is matched
    # to 1/k by a root search on the exact route; the communication bills are then equal.
    cm = cost_model(scalar_game)

    def matched(rate: float) -> float:
        return brentq(lambda d: cm.estimate_policies(Threshold(d), Bernoulli(0.0)).rate1 - rate, 0.01, 3.0)

    for k in (2, 3):
        delta = matched(1 / k)
        thr = cm.estimate_policies(Threshold(delta), Bernoulli(0.0))
        per = cm.evaluate_policies(Periodic(k), Bernoulli(0.0))
        ber = cm.evaluate_policies(Bernoulli(1 - 1 / k), Bernoulli(0.0))
        assert thr.rate1 == pytest.approx(per.rate1, abs=1e-10) == ber.rate1
        assert thr.J1 + 0.1 < per.J1 and per.J1 + 0.1 < ber.J1
    # Simulated, at the threshold matched to rate 1/2 above, the ordering holds by many interval widths.
    other, delta = Periodic(1), matched(0.5)
    batch = cm.estimate_batch(
        [(Threshold(delta), other), (Periodic(2), other), (Bernoulli(0.5), other)],
        paths=20,
        steps=2000,
        seed=4,
    )
    est = [batch.estimate(j) for j in range(3)]
    assert abs(est[0].rate1 - 0.5) < 0.01
    # Disjoint intervals, and with common random numbers each difference's interval far below 0.
    assert est[0].J1_ci[1] < est[1].J1_ci[0] and est[1].J1_ci[1] < est[2].J1_ci[0]
    for better, worse in ((0, 1), (1, 2)):
        diff, (lo, hi) = batch.difference(better, worse, 1)
        assert hi < 0 and hi - lo < -diff


def test_common_random_numbers_shrink_the_interval_of_a_difference(scalar_game):
    cm = cost_model(scalar_game)
    pairs = [(Threshold(d), Threshold(0.4)) for d in (0.300, 0.302)]
    batch = cm.estimate_batch(pairs, paths=20, steps=2000, seed=8)
    diff, (lo, hi) = batch.difference(1, 0, 1)
    one = batch.estimate(0).J1_ci
    assert lo <= diff <= hi
    assert hi - lo < 0.25 * (one[1] - one[0])
    # A pair's numbers do not depend on the batch it is in.
    alone = cm.estimate_batch(pairs[1:], paths=20, steps=2000, seed=8)
    np.testing.assert_array_equal(alone.J1_samples[0], batch.J1_samples[1])


def test_weights_and_mixed_classes_in_one_batch_on_two_states(pe_game):
    cm = cost_model(pe_game)
    S = [[2.0, 0.3], [0.3, 1.0]]
    pairs = [
        (Threshold(0.5, S), Bernoulli(0.5)),
        (Threshold(0.5), Periodic(3, 1)),
        (Periodic(2), Threshold(0.6, S)),
        (Threshold(0.5, S), Threshold(0.7)),
    ]
    batch = cm.estimate_batch(pairs, paths=20, steps=500, seed=6)
    # Each pair simulated alone gives the same numbers (the classes and weights are applied per pair).
    for j, pair in enumerate(pairs):
        alone = cm.estimate_batch([pair], paths=20, steps=500, seed=6)
        np.testing.assert_allclose(alone.J1_samples[0], batch.J1_samples[j], rtol=1e-13)
    assert abs(batch.estimate(1).rate2 - 1 / 3) <= 1 / 500  # whole periods up to one
    with pytest.raises(
        PolicyError, match=r"pairs\[1\].policy2.weight must be 2x2 for a game with n = 2, got 1x1"
    ):
        cm.estimate_batch([pairs[0], (Bernoulli(0.5), Threshold(1.0, 2.0))], paths=10, steps=10)


def test_the_same_seed_gives_the_same_numbers_and_another_seed_others(scalar_game):
    cm = cost_model(scalar_game)
    kw = {"paths": 12, "steps": 300, "block_paths": 5}
    a = cm.estimate_batch([(Threshold(0.3), Bernoulli(0.4))], seed=9, **kw)
    b = cm.estimate_batch([(Threshold(0.3), Bernoulli(0.4))], seed=9, **kw)
    c = cm.estimate_batch([(Threshold(0.3), Bernoulli(0.4))], seed=10, **kw)
    np.testing.assert_array_equal(a.J1_samples, b.J1_samples)
    assert not np.array_equal(a.J1_samples, c.J1_samples)
    d = cm.estimate_batch([(Threshold(0.3), Bernoulli(0.4))], **kw)
    assert isinstance(d.seed, int) and d.to_dict()["seed"] == d.seed


@pytest.mark.slow
def test_the_same_seed_gives_the_same_numbers_on_a_pool_and_a_local_cluster(scalar_game):
    distributed = pytest.importorskip("dask.distributed")
    from nash.sweeps.execution import DaskCluster, ProcessPool

    cm = cost_model(scalar_game)
    pairs = [(Threshold(0.2), Bernoulli(0.3)), (Periodic(2), Threshold(0.4))]
    kw = {"paths": 30, "steps": 200, "seed": 5, "block_paths": 10}
    here = cm.estimate_batch(pairs, **kw)
    runs = [cm.estimate_batch(pairs, executor=ProcessPool(2), **kw)]
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc,
        distributed.Client(lc) as client,
    ):
        runs.append(cm.estimate_batch(pairs, executor=DaskCluster(client), **kw))
        runs.append(cm.estimate_batch(pairs, executor=client, **kw))
    for run in runs:
        np.testing.assert_array_equal(run.J1_samples, here.J1_samples)
        np.testing.assert_array_equal(run.rate_samples, here.rate_samples)
        np.testing.assert_array_equal(run.Sigma, here.Sigma)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"paths": 0}, OptionError, "paths must be an integer >= 1, got 0"),
        ({"steps": 0}, OptionError, "steps must be an integer >= 1, got 0"),
        ({"burn_in": -1}, OptionError, "burn_in must be an integer >= 0, got -1"),
        ({"seed": -3}, OptionError, "seed must be an integer >= 0, got -3"),
        ({"paths": 10**9}, OptionError, r"would take about \d+ MiB \(limit 1024 MiB\)"),
        ({"paths": 3, "steps": 19}, OptionError, "steps must be at least 20, got 19"),
    ],
)
def test_bad_monte_carlo_sizes_are_refused(scalar_game, kwargs, error, match):
    cm = cost_model(scalar_game)
    with pytest.raises(error, match=match):
        monte_carlo_batch(cm, [(Threshold(0.3), Threshold(0.3))], **kwargs)
    assert MAX_MONTE_CARLO_BYTES == 1024**3


def test_a_result_has_the_issues_keys_and_formats_what_it_is(scalar_game):
    cm = cost_model(scalar_game)
    exact = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0))
    mc = cm.estimate_policies(Threshold(0.3), Threshold(0.3), paths=10, steps=100, seed=1)
    for est in (exact, mc):
        d = est.to_dict()
        for key in ("J1", "J2", "rate1", "rate2", "exact", "paths", "steps", "seed", "policy1", "policy2"):
            assert key in d
        assert len(d["J1_ci"]) == 2 and len(d["J2_ci"]) == 2
        assert d["policy1"] == {"kind": "threshold", "delta": 0.3, "weight": None}
    assert exact.to_dict()["exact"] is True and "EXACT" in exact.format()
    assert mc.to_dict()["exact"] is False and "SIMULATED" in mc.format() and "99% CI" in mc.format()
    batch = cm.estimate_batch([(Threshold(0.3), Threshold(0.3))], paths=10, steps=100, seed=1)
    assert batch.to_dict()["pairs"][0]["J1"] == mc.J1 and "common random numbers" in batch.format()
