"""Exact costs of scheduling-policy pairs: closed forms, the plain recursion iterated to convergence, the
paper's Bernoulli costs, and every guard.

The independent quantities (``Φ``, ``W``, ``Λ̃``, ``J̃*`` by quadrature, the recursion on full matrices) come
from :mod:`tests.reference`, not through the package's discretisation or vech operators.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest

from model import Game, InadmissibleError, cost_model
from model.errors import NumericalRangeError, PolicyError
from model.periodic import MAX_SCHEDULE_PERIOD, evaluate_policies, periodic_covariance
from model.policies import Bernoulli, Periodic, SchedulingPolicy, as_policy, policy_from_dict, schedule_period
from tests.helpers import random_game, scalar_kwargs
from tests.reference import reference

#: The quadrature of the reference and the exact discretisation agree to about 1e-13.
MODEL_RTOL = 1e-10
#: The plain recursion is iterated until a period changes nothing at this level.
RECURSION_RTOL = 1e-13


def recursion_to_convergence(ref, policy1, policy2, L: int) -> list[np.ndarray]:
    """The reference's plain recursion on full matrices, iterated until it stops changing."""
    return ref.periodic_covariances(policy1, policy2, L, RECURSION_RTOL)


def test_gauss_markov_reset_every_T_steps_has_the_closed_form_mean_variance():
    """Player 2 transmits every step, so e2 = 0 after every reset and e1+ = a e1 + w1, reset every T steps."""
    game = Game(**scalar_kwargs())
    ref = reference(game)
    a, v = ref.Phi[0, 0], ref.W[0, 0]
    for T in (1, 2, 3, 7, 20):
        cov = periodic_covariance(cost_model(game).error_model, Periodic(T), Periodic(1))
        mean = cov.mean()[0, 0]
        want = (T - (1 - a ** (2 * T)) / (1 - a**2)) / (T * (1 - a**2)) * v
        np.testing.assert_allclose(mean, want, rtol=MODEL_RTOL)
        # Bernoulli at the same rate 1/T: the stationary variance p / (1 - p a²) with p = 1 - 1/T, which
        # exists only while p a² < 1 (the scalar example's a > 1: beyond it the pair leaves D).
        p = 1.0 - 1.0 / T
        bern = evaluate_policies(cost_model(game), Bernoulli(p), Periodic(1))
        if p * a**2 < 1:
            np.testing.assert_allclose(bern.Sigma[0, 0], p / (1 - p * a**2) * v, rtol=MODEL_RTOL)
        else:
            assert not bern.admissible and bern.rho >= 1


def test_gauss_markov_at_a_equal_to_one_is_a_random_walk_reset_every_T_steps():
    """A = 0 and no control for player 2 (B2 = 0): e1's own block of e^{A_bar h} is exactly 1, so with player 2
    transmitting every step e1 is a random walk reset every T steps, mean variance (T - 1)/2 · Var w."""
    game = Game(
        A=0.0,
        B1=1.0,
        B2=0.0,
        G=1.0,
        Q=1.0,
        R1=1.0,
        R2=1.0,
        lambda11=1.0,
        lambda12=0.0,
        lambda21=0.0,
        lambda22=1.0,
        h=0.01,
    )
    ref = reference(game)
    assert ref.Phi[0, 0] == 1.0
    for T in (1, 2, 5, 12):
        cov = periodic_covariance(cost_model(game).error_model, Periodic(T), Periodic(1))
        np.testing.assert_allclose(cov.mean()[0, 0], (T - 1) / 2 * ref.W[0, 0], rtol=MODEL_RTOL, atol=1e-15)


@pytest.mark.parametrize("seed, n", [(2, 2), (5, 1), (11, 3)])
@pytest.mark.parametrize(
    "policy1, policy2",
    [
        (Periodic(3), Periodic(2)),
        (Periodic(4, 1), Periodic(6, 5)),
        (Periodic(3, 2), Bernoulli(0.6)),
        (Bernoulli(0.3), Periodic(5, 4)),
    ],
)
def test_the_periodic_fixed_point_is_the_plain_recursion_iterated_to_convergence(seed, n, policy1, policy2):
    game = random_game(seed, n=n)
    ref = reference(game)
    ev = evaluate_policies(cost_model(game), policy1, policy2)
    assert ev.admissible and ev.L == math.lcm(policy1.cycle, policy2.cycle)
    want = recursion_to_convergence(ref, policy1, policy2, ev.L)
    N = 2 * game.n
    rows, cols = np.tril_indices(N)
    for k, S in enumerate(want):
        np.testing.assert_allclose(ev.covariance.sigmas[k], S[rows, cols], rtol=MODEL_RTOL, atol=1e-14)
    mean_trace = np.mean([np.sum(ref.Lambda_tilde * S) for S in want])
    E = ref.J_tilde_star + mean_trace
    r1, r2 = policy1.rate, policy2.rate
    np.testing.assert_allclose(ev.J1, E + ref.c * (game.lambda11 * r1 + game.lambda12 * r2), rtol=MODEL_RTOL)
    np.testing.assert_allclose(ev.J2, E - ref.c * (game.lambda21 * r1 + game.lambda22 * r2), rtol=MODEL_RTOL)


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
@pytest.mark.parametrize("p, q", [(0.4, 0.5), (0.0, 0.9), (0.8, 0.2)])
def test_a_bernoulli_pair_costs_what_the_paper_s_costs_say(games, which, p, q):
    game = games[which]
    cm = cost_model(game, "exact")
    ev, want = cm.evaluate_policies(p, q), cm.evaluate(p, q)
    assert ev.L == 1 and ev.admissible == want.admissible
    np.testing.assert_allclose([ev.J1, ev.J2, ev.rho], [want.J1, want.J2, want.rho], rtol=1e-10)
    np.testing.assert_allclose(ev.Sigma, want.Sigma, rtol=1e-10, atol=1e-14)


def test_transmitting_every_step_is_p_equal_to_zero(games):
    for game in games.values():
        cm = cost_model(game, "exact")
        ev, want = cm.evaluate_policies(Periodic(1), Periodic(1)), cm.evaluate(0.0, 0.0)
        np.testing.assert_allclose([ev.J1, ev.J2], [want.J1, want.J2], rtol=1e-12)
        assert ev.rho == 0.0 and np.all(ev.Sigma == 0.0)


def test_only_the_relative_offset_matters_when_both_players_are_periodic(scalar_game):
    cm = cost_model(scalar_game)
    for o1, o2 in ((0, 1), (1, 2), (2, 0)):
        a = cm.evaluate_policies(Periodic(3, o1), Periodic(3, o2))
        b = cm.evaluate_policies(Periodic(3, 0), Periodic(3, (o2 - o1) % 3))
        np.testing.assert_allclose([a.J1, a.J2], [b.J1, b.J2], rtol=1e-12)
    # ... and it does matter: transmitting together or apart are different games.
    together, apart = (
        cm.evaluate_policies(Periodic(3), Periodic(3)),
        cm.evaluate_policies(Periodic(3), Periodic(3, 1)),
    )
    assert abs(together.J1 - apart.J1) > 1e-3


@pytest.mark.parametrize(
    "pols",
    [
        (Periodic(3, 1), Bernoulli(0.7)),
        # Both transmit at step 0: the period map is zero, on which ARPACK breaks down.
        (Periodic(3), Periodic(5)),
        (Periodic(2), Periodic(4, 1)),
        (Bernoulli(0.5), Bernoulli(0.3)),
        # Both transmit at every step: no error at all, Σ_k = 0.
        (Periodic(1), Periodic(1)),
        (Periodic(2), Periodic(2)),
    ],
    ids=["periodic-bernoulli", "coprime-zero-map", "out-of-phase", "bernoulli-pair", "always", "together"],
)
@pytest.mark.parametrize("formed", [True, False], ids=["formed-radius", "arpack-radius"])
def test_matrix_free_solve_agrees_with_the_dense_one(monkeypatch, pols, formed):
    game = random_game(2, n=2)
    em = cost_model(game).error_model
    dense = periodic_covariance(em, *pols)
    monkeypatch.setattr("model.periodic.DENSE_MAX_N", 0)
    if not formed:
        monkeypatch.setattr("model.periodic.RADIUS_DENSE_MAX_K", 0)
    free = periodic_covariance(em, *pols)
    assert (dense.method, free.method) == ("dense", "matrix-free")
    assert dense.admissible and free.admissible
    np.testing.assert_allclose(free.sigmas, dense.sigmas, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(free.rho, dense.rho, rtol=1e-8, atol=1e-12)


def test_matrix_free_radius_falls_back_to_the_power_iteration_when_arpack_fails(monkeypatch):
    """ARPACK not converging leaves the radius to the power iteration from I, not to NaN."""
    import scipy.sparse.linalg

    game = random_game(4, n=2)
    em = cost_model(game).error_model
    pols = (Periodic(2), Bernoulli(0.6))
    dense = periodic_covariance(em, *pols)

    def no_convergence(*args, **kwargs):
        raise scipy.sparse.linalg.ArpackNoConvergence("no convergence", [], [])

    monkeypatch.setattr("model.periodic.DENSE_MAX_N", 0)
    monkeypatch.setattr("model.periodic.RADIUS_DENSE_MAX_K", 0)  # ARPACK, not the formed map
    monkeypatch.setattr(scipy.sparse.linalg, "eigs", no_convergence)
    free = periodic_covariance(em, *pols)
    assert free.admissible and math.isfinite(free.rho)
    np.testing.assert_allclose(free.rho, dense.rho, rtol=1e-6)
    np.testing.assert_allclose(free.sigmas, dense.sigmas, rtol=1e-9, atol=1e-13)


def test_above_the_dense_size_rho_is_that_of_the_kronecker_period_map():
    """At n = 9 (matrix-free), ρ of a pair is the largest |eigenvalue| of the period map built on
    full matrices from Kronecker products, X -> M_k o (Phi X Phi') step by step."""
    game = random_game(7, n=9)
    em = cost_model(game).error_model
    ref = reference(game)
    for pols in [(Periodic(3, 1), Bernoulli(0.6)), (Bernoulli(0.4), Periodic(2))]:
        got = periodic_covariance(em, *pols)
        assert got.method == "matrix-free"
        op = np.eye(ref.Phi.size)
        kron = np.kron(ref.Phi, ref.Phi)
        for k in range(got.L):
            op = ref.mask(pols[0].keep(k), pols[1].keep(k)).ravel(order="F")[:, None] * (kron @ op)
        np.testing.assert_allclose(got.rho, np.max(np.abs(np.linalg.eigvals(op))), rtol=1e-9)


def test_a_matrix_free_solve_gmres_leaves_unconverged_is_done_on_the_formed_map(monkeypatch):
    """A GMRES that stalls (here: one that returns zero) hands the solve to the formed period map,
    which gives the dense answer; above FORMED_SOLVE_MAX_K the failure is one error naming it."""
    import model.krylov

    game = random_game(2, n=2)
    em = cost_model(game).error_model
    pols = (Periodic(3, 1), Bernoulli(0.7))
    dense = periodic_covariance(em, *pols)
    monkeypatch.setattr("model.periodic.DENSE_MAX_N", 0)
    monkeypatch.setattr(model.krylov, "gmres", lambda op, b, *a, **k: (np.zeros_like(b), 0, 0))
    free = periodic_covariance(em, *pols)
    np.testing.assert_allclose(free.sigmas, dense.sigmas, rtol=1e-9, atol=1e-13)
    monkeypatch.setattr("model.periodic.FORMED_SOLVE_MAX_K", 0)
    with pytest.raises(NumericalRangeError, match="reached a relative residual of 1, above 1e-08"):
        periodic_covariance(em, *pols)


def test_a_pair_outside_the_admissible_set_has_no_cost_and_says_so(scalar_game):
    """The scalar example's A is unstable: a player that almost never transmits leaves D."""
    cm = cost_model(scalar_game)
    ev = cm.evaluate_policies(Bernoulli(0.99), Periodic(2))
    assert not ev.admissible and ev.rho >= 1 and math.isnan(ev.J1) and math.isnan(ev.J2)
    # The period map on full matrices, from the reference: X -> M_1 o (Phi (M_0 o (Phi X Phi')) Phi').
    ref = reference(scalar_game)
    op = np.eye(4)
    for k in range(ev.L):
        op = ref.mask(0.99, Periodic(2).keep(k)).ravel(order="F")[:, None] * np.kron(ref.Phi, ref.Phi) @ op
    np.testing.assert_allclose(ev.rho, np.max(np.abs(np.linalg.eigvals(op))), rtol=1e-10)
    d = ev.to_dict()
    json.dumps(d)
    assert d["J1"] is None and d["Sigma"] is None and d["admissible"] is False
    assert "NOT ADMISSIBLE" in ev.format()
    with pytest.raises(InadmissibleError, match="outside the admissible set: rho = "):
        cm.evaluate_policies(Bernoulli(0.99), Periodic(2), strict=True)


def test_the_evaluation_as_json_and_text(scalar_game):
    ev = cost_model(scalar_game).evaluate_policies(Periodic(4, 1), Bernoulli(0.5))
    d = json.loads(json.dumps(ev.to_dict()))
    assert d["policy1"] == {"kind": "periodic", "period": 4, "offset": 1}
    assert d["policy2"] == {"kind": "bernoulli", "p": 0.5}
    assert d["L"] == 4 and d["rate1"] == 0.25 and d["rate2"] == 0.5 and d["admissible"] is True
    assert "period L = 4 step(s)" in ev.format() and "J1 = " in ev.format()


@dataclass(frozen=True)
class _Triggered(SchedulingPolicy):
    kind: ClassVar[str] = "toy-threshold"
    open_loop: ClassVar[bool] = False

    def keep(self, k: int) -> float:
        return 0.5

    @property
    def rate(self) -> float:
        return 0.5

    @property
    def cycle(self) -> int:
        return 1

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind}

    def label(self) -> str:
        return "toy threshold"


def test_guards_refuse_in_one_line(scalar_game):
    cm = cost_model(scalar_game)
    with pytest.raises(
        PolicyError, match="depends on the estimation error: its costs have no exact evaluation"
    ):
        cm.evaluate_policies(_Triggered(), Periodic(2))
    big = (Periodic(99_991), Periodic(99_989))  # two primes: L = their product
    with pytest.raises(
        PolicyError,
        match=rf"repeats after L = {99_991 * 99_989} steps, beyond the limit of "
        rf"{MAX_SCHEDULE_PERIOD}",
    ):
        cm.evaluate_policies(*big)
    with pytest.raises(PolicyError, match="policy1 must be a scheduling policy or a probability"):
        cm.evaluate_policies("periodic", 0.5)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Periodic(0), "period must be an integer >= 1, got 0"),
        (lambda: Periodic(2.0), "period must be an integer >= 1, got 2.0"),
        (lambda: Periodic(-3), "period must be an integer >= 1, got -3"),
        (lambda: Periodic(3, 3), r"offset must be an integer in \[0, 3\) for period 3, got 3"),
        (lambda: Periodic(3, -1), "offset must be an integer >= 0, got -1"),
        (lambda: Periodic(True), "period must be an integer >= 1, got True"),
        (lambda: policy_from_dict({"kind": "random"}), "policy kind must be one of"),
        (lambda: policy_from_dict({"kind": "periodic", "period": 2, "phase": 1}), "takes period, offset"),
        (lambda: as_policy(None), "must be a scheduling policy or a probability"),
    ],
)
def test_a_bad_policy_is_one_line_naming_the_field(make, match):
    with pytest.raises(PolicyError, match=match):
        make()


def test_policies_round_trip_and_repeat_with_the_least_common_multiple():
    for pol in (Bernoulli(0.3), Periodic(5, 2), Periodic(1)):
        assert policy_from_dict(pol.to_dict()) == pol
    assert (
        schedule_period(Periodic(4), Periodic(6)) == 12 and schedule_period(Bernoulli(0.2), Periodic(7)) == 7
    )
    assert as_policy(0.25) == Bernoulli(0.25) and Periodic(4).rate == 0.25 and Bernoulli(0.25).rate == 0.75


@pytest.mark.parametrize("dense", [True, False], ids=["dense", "matrix-free"])
def test_at_a_huge_h_a_pair_that_resets_every_error_is_an_overflow_not_inadmissible(monkeypatch, dense):
    """At h = 50 the scalar example's Φ is about e^75: coprime periods still have a zero period map
    (rho = 0, the pair is admissible), but the covariances between resets overflow; that is a numerical
    range error, not a pair outside D."""
    from model.errors import NumericalRangeError

    cm = cost_model(Game(**scalar_kwargs(h=50.0)))
    if not dense:
        monkeypatch.setattr("model.periodic.DENSE_MAX_N", 0)
    with pytest.raises(NumericalRangeError, match="overflow double precision"):
        cm.evaluate_policies(Periodic(3), Periodic(4, 1))
    # Both transmitting at every step leaves no error at all: the costs are J~* (finite, huge).
    ev = cm.evaluate_policies(Periodic(1), Periodic(1))
    assert ev.admissible and ev.rho == 0 and np.all(ev.Sigma == 0) and math.isfinite(ev.J1)
