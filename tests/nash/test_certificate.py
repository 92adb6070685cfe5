"""Certificates against the reference: deviation gains from brute-force best responses, the
distance estimate against the true distance to the reference equilibrium, and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import nash
from model import OptionError, ProbabilityError
from nash import best_response, certify
from tests.helpers import random_game
from tests.reference import reference, reference_equilibrium

#: Gains are differences of costs of size ~100 at two best responses, each accurate to
#: ~1e-12 relative (package and reference): 1e-9 absolute leaves a wide margin.
GAIN_ATOL = 1e-9


def _reference_gains(game, p, q):
    ref = reference(game)
    J1, J2 = ref.costs(p, q)
    return J1 - ref.best_response(1, q).f, -ref.best_response(2, p).f - J2


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_reference_equilibrium_is_certified(games, which):
    game = games[which]
    p, q = reference_equilibrium(game)
    c = certify(game, p, q)
    assert c.certified, c.reason
    assert max(c.deviation_gain) <= max(c.tolerance)
    ref = reference(game)
    np.testing.assert_allclose([c.J1, c.J2], ref.costs(p, q), rtol=1e-12)
    np.testing.assert_allclose(
        c.best_deviation, [ref.best_response(1, q).x, ref.best_response(2, p).x], atol=1e-8
    )
    assert max(c.kkt_residual) <= 1e-9 * max(1.0, abs(c.J1), abs(c.J2))
    assert c.distance_estimate <= c.xtol and c.truncation_bound is None and c.rho < 1


def test_certificate_rejects_a_point_that_is_not_an_equilibrium(scalar_game):
    c = certify(scalar_game, 0.3, 0.6)
    assert not c.certified and "player 1 gains" in c.reason
    np.testing.assert_allclose(c.deviation_gain, _reference_gains(scalar_game, 0.3, 0.6), atol=GAIN_ATOL)
    assert c.deviation_gain[0] > 1e-3


def test_distance_estimate_is_the_distance_to_the_equilibrium(scalar_game):
    """3e-5 off: the gains (quadratic, ~1e-8) are within tolerance, the distance is not."""
    pe, qe = reference_equilibrium(scalar_game)
    p, q = pe + 3e-5, qe - 3e-5
    c = certify(scalar_game, p, q)
    assert not c.certified and "estimated distance" in c.reason and "gains" not in c.reason
    np.testing.assert_allclose(c.distance_estimate, 3e-5, rtol=0.05)  # a Newton step: error O(distance^2)
    np.testing.assert_allclose(c.deviation_gain, _reference_gains(scalar_game, p, q), atol=GAIN_ATOL)


def test_looser_tolerances_accept_a_nearby_point(scalar_game):
    pe, qe = reference_equilibrium(scalar_game)
    p, q = pe + 1e-3, qe
    strict = certify(scalar_game, p, q)
    assert not strict.certified and "gains" in strict.reason
    loose = certify(scalar_game, p, q, rtol=1e-5, xtol=1e-2)
    assert loose.certified, loose.reason
    np.testing.assert_allclose(loose.tolerance, [1e-5 * abs(loose.J1), 1e-5 * abs(loose.J2)], rtol=1e-12)
    assert loose.xtol == 1e-2


def test_inadmissible_point_is_not_certified(scalar_game):
    assert reference(scalar_game).rho(0.97, 0.5) >= 1
    c = certify(scalar_game, 0.97, 0.5)
    assert not c.certified and "not admissible" in c.reason
    assert math.isnan(c.J1) and c.deviation_gain == (math.inf, math.inf)


def test_missing_best_response_is_an_infinite_gain():
    """random_game(8): against p = 1 player 2's J2 grows without bound towards an edge of D."""
    game = random_game(8)
    c = certify(game, 1.0, 0.999)
    assert not c.certified and c.deviation_gain[1] == math.inf
    assert "player 2 has no best response" in c.reason
    assert reference(game).best_response(2, 1.0).at_edge


def test_truncated_certificate_reports_its_bound(scalar_game):
    p, q = reference_equilibrium(scalar_game)
    c = certify(scalar_game, p, q, "truncated", 25)
    assert c.sigma == "truncated" and c.truncation == 25
    assert 0 < c.truncation_bound < 1e-6
    assert c.certified, c.reason


def test_certificate_dict_is_json_ready(scalar_game):
    d = certify(scalar_game, 0.3, 0.6).to_dict()
    json.dumps(d)
    assert d["certified"] is False and len(d["deviation_gain"]) == 2 and "reason" in d


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"p": 1.5}, ProbabilityError, r"p must be a number in \[0, 1\], got 1.5"),
        ({"p": "x"}, ProbabilityError, r"p must be a number in \[0, 1\]"),
        ({"q": -0.1}, ProbabilityError, r"q must be a number in \[0, 1\], got -0.1"),
        ({"q": float("nan")}, ProbabilityError, r"q must be a number in \[0, 1\]"),
        (
            {"sigma": "dense"},
            OptionError,
            r"sigma must be one of \['auto', 'exact', 'exact-symbolic', 'structured', 'truncated'\], got 'dense'",
        ),
        ({"sigma": "truncated", "truncation": 0}, OptionError, "truncation must be an integer >= 1, got 0"),
        ({"truncation": 25}, OptionError, "truncation applies only to sigma='truncated'"),
        ({"rtol": 0.0}, OptionError, "rtol must be a positive number, got 0.0"),
        ({"rtol": "tight"}, OptionError, "rtol must be a positive number"),
        ({"xtol": -1e-7}, OptionError, "xtol must be a positive number"),
        ({"xtol": float("nan")}, OptionError, "xtol must be a positive number"),
    ],
)
def test_bad_input_is_rejected_naming_the_argument(scalar_game, kwargs, error, match):
    args = {"p": 0.4, "q": 0.5, **kwargs}
    p, q = args.pop("p"), args.pop("q")
    with pytest.raises(error, match=match):
        certify(scalar_game, p, q, **args)


def test_newton_polished_certificate_equals_one_from_ipopt_best_responses(pe_game):
    """The certificate polishes its scans by Newton; handing it IPOPT's best responses gives
    the same gains to rounding."""
    p, q = reference_equilibrium(pe_game)
    light = certify(pe_game, p, q)
    brs = (best_response(pe_game, 1, q, "ipopt"), best_response(pe_game, 2, p, "ipopt"))
    heavy = certify(pe_game, p, q, best_responses=brs)
    assert light.certified and heavy.certified
    np.testing.assert_allclose(light.best_deviation, heavy.best_deviation, atol=1e-9)
    np.testing.assert_allclose(light.deviation_gain, heavy.deviation_gain, atol=1e-10 * abs(light.J1))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda g, p, q: "junk", "best_responses must be a pair"),
        (lambda g, p, q: (1, 2), r"best_responses\[0\] must be a BestResponseResult"),
        (
            lambda g, p, q: (best_response(g, 1, 0.3), best_response(g, 2, p)),
            "player 1's best response against q",
        ),
        (
            lambda g, p, q: (best_response(g, 2, p), best_response(g, 1, q)),
            "player 1's best response against q",
        ),
        (
            lambda g, p, q: (
                best_response(g, 1, q, sigma="truncated", truncation=25),
                best_response(g, 2, p),
            ),
            "computed on sigma='truncated'",
        ),
    ],
)
def test_supplied_best_responses_must_belong_to_the_point(scalar_game, make, match):
    """Best responses against another opponent would certify anything (negative gains)."""
    p, q = reference_equilibrium(scalar_game)
    with pytest.raises(OptionError, match=match):
        certify(scalar_game, p, q, best_responses=make(scalar_game, p, q))


def test_a_certified_solve_is_the_same_on_one_process_and_on_two(monkeypatch):
    # From FORK_MIN_N states on, the certificate's two deviation searches and the structured
    # backend's batches run in forked copies; the answer must not depend on it.
    from model.cache import clear_caches
    from model.parallel import ENV_WORKERS, FORK_MIN_N
    from tests.helpers import formation_game

    game = formation_game(FORK_MIN_N)
    out = {}
    for workers in ("1", "2"):
        monkeypatch.setenv(ENV_WORKERS, workers)
        clear_caches()
        res = nash.solve(game, sigma="structured")
        out[workers] = [
            (
                e.p,
                e.q,
                e.J1,
                e.J2,
                e.certificate.deviation_gain,
                e.certificate.best_deviation,
                e.certificate.reason,
            )
            for e in res.equilibria
        ]
        assert res.equilibria and all(e.certificate.certified for e in res.equilibria)
    assert out["1"] == out["2"]
