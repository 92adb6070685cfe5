"""The admissible set D = {rho < 1}: the spectral radius, the admissible intervals and the
truncation bound, against the reference (full Kronecker eigenvalues, bisection on rho)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from model import (
    OptionError,
    admissible_intervals,
    discretize,
    spectral_radii,
    spectral_radius,
    truncation_bound,
)
from model.admissible import EDGE_MARGIN
from tests.helpers import random_game
from tests.reference import RHO_ROUNDING, reference

#: Eigenvalues of the vech operator and of the full Kronecker matrix agree to rounding.
RHO_RTOL = 1e-9
#: An end of an admissible interval sits where rho = 1 - EDGE_MARGIN; the reference's
#: bisection finds rho = 1.  |d rho / dx| is O(1) here, so the ends differ by about
#: EDGE_MARGIN; this allows a factor 100 for a flatter rho.
EDGE_ATOL = 100 * EDGE_MARGIN

GRID = [(0.0, 0.0), (0.2, 0.9), (0.5, 0.5), (0.8, 0.3), (0.95, 0.5), (1.0, 1.0), (0.3, 1.0)]


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_spectral_radius_matches_the_kronecker_eigenvalues(games, which):
    game = games[which]
    em, ref = discretize(game), reference(game)
    want = [ref.rho(p, q) for p, q in GRID]
    got = [spectral_radius(em, p, q) for p, q in GRID]
    np.testing.assert_allclose(got, want, rtol=RHO_RTOL)
    ps, qs = np.array(GRID).T
    np.testing.assert_allclose(spectral_radii(em, ps, qs), want, rtol=RHO_RTOL)


def test_admissible_set_shapes(scalar_game, pe_game):
    # docs/model.md §4: unstable scalar A -> roughly p < 0.91; pursuit-evasion excludes the corner (1, 1).
    em = discretize(scalar_game)
    ((lo, hi),) = admissible_intervals(em, 1, 0.5)
    assert lo == 0.0 and 0.90 < hi < 0.92
    ref = reference(scalar_game)
    assert ref.rho(hi, 0.5) < 1 <= ref.rho(hi + 1e-6, 0.5)
    ref2 = reference(pe_game)
    # rho(1, 1) = 1 exactly (A = 0: Phi has the eigenvalue 1), computed to within rounding of it.
    assert ref2.rho(1.0, 1.0) >= 1 - RHO_ROUNDING and ref2.rho(0.9, 0.9) < 1
    assert not spectral_radius(discretize(pe_game), 1.0, 1.0) < 1 - EDGE_MARGIN
    assert admissible_intervals(discretize(pe_game), 2, 0.5) == [(0.0, 1.0)]


CASES = [
    ("scalar", 1, 0.5),
    ("scalar", 2, 0.9),
    ("scalar", 1, 1.0),
    ("pe", 1, 0.9),
    ("pe", 2, 1.0),
    ("n3", 1, 0.5),
    ("n3", 2, 0.95),
]


@pytest.mark.parametrize("which, player, other", CASES)
def test_admissible_intervals_match_bisection_on_rho(games, which, player, other):
    game = games[which]
    em, ref = discretize(game), reference(game)
    got = admissible_intervals(em, player, other)
    want = ref.admissible_interval_ends(player, other)
    assert len(got) == len(want), (got, want)
    for (lo, hi), (rlo, rhi) in zip(got, want):
        np.testing.assert_allclose([lo, hi], [rlo, rhi], atol=EDGE_ATOL)
        for end in (lo, hi):
            assert ref.rho_own(player, end, other) <= 1 - EDGE_MARGIN * (1 - 1e-6)


@pytest.mark.parametrize("seed", [3, 8, 13])
def test_admissible_intervals_of_random_games(seed):
    """Random games, both players, several opponents: every interval matches bisection, and
    a midpoint between two intervals (if any) is really outside D."""
    game = random_game(seed)
    em, ref = discretize(game), reference(game)
    for player in (1, 2):
        for other in (0.0, 0.5, 1.0):
            got = admissible_intervals(em, player, other)
            want = ref.admissible_interval_ends(player, other)
            assert len(got) == len(want), (player, other, got, want)
            for (lo, hi), (rlo, rhi) in zip(got, want):
                np.testing.assert_allclose([lo, hi], [rlo, rhi], atol=EDGE_ATOL)
            for (_, a), (b, _) in itertools.pairwise(got):
                assert ref.rho_own(player, 0.5 * (a + b), other) >= 1


@pytest.mark.parametrize("seed", [1, 4, 9, 21])
def test_admissible_intervals_classify_a_dense_grid_like_the_reference(seed):
    """The edges come from one generalised eigenvalue problem, not a grid: on random lines a
    dense grid of the reference's rho agrees with the intervals at every point not within
    EDGE_ATOL of an edge, so no component of D, however narrow, is missed."""
    game = random_game(seed, n=2)
    em, ref = discretize(game), reference(game)
    rng = np.random.default_rng(seed)
    xs = np.linspace(0.0, 1.0, 2001)
    checked = 0
    for player in (1, 2):
        for other in rng.random(3):
            ivs = admissible_intervals(em, player, other)
            ys = np.full(len(xs), other)
            rho = ref.rho_many(xs, ys) if player == 1 else ref.rho_many(ys, xs)
            inside = np.zeros(len(xs), dtype=bool)
            near_edge = np.zeros(len(xs), dtype=bool)
            for lo, hi in ivs:
                inside |= (xs >= lo) & (xs <= hi)
                near_edge |= (np.abs(xs - lo) <= EDGE_ATOL) | (np.abs(xs - hi) <= EDGE_ATOL)
            far = ~near_edge
            assert np.array_equal(inside[far], (rho < 1.0)[far]), (player, other, ivs)
            checked += int(far.sum())
    assert checked > 10_000


def test_no_admissible_interval_when_rho_exceeds_one_everywhere():
    game = random_game(3)
    em, ref = discretize(game), reference(game)
    assert admissible_intervals(em, 2, 0.5) == []
    assert all(ref.rho(0.5, x) >= 1 for x in np.linspace(0, 1, 101))


@pytest.mark.parametrize("which", ["scalar", "pe"])
def test_truncation_bound_holds_and_is_at_least_the_papers(games, which):
    game = games[which]
    em, ref = discretize(game), reference(game)
    for p, q in [(0.4, 0.5), (0.8, 0.85), (0.88, 0.6)]:
        exact = ref.Sigma(p, q)
        for t in (5, 25, 100):
            err = np.linalg.norm(ref.truncated_Sigma(p, q, t) - exact)
            bound = truncation_bound(em, p, q, t)
            assert err <= bound * (1 + 1e-9) + 1e-13, (p, q, t, err, bound)
            assert bound >= truncation_bound(em, p, q, t, kind="paper") * (1 - 1e-12)


def test_truncation_bound_is_infinite_outside_D(scalar_game):
    em = discretize(scalar_game)
    assert reference(scalar_game).rho(0.95, 0.5) >= 1
    assert truncation_bound(em, 0.95, 0.5, 25) == float("inf")


def test_truncation_bound_rejects_an_unknown_kind(scalar_game):
    with pytest.raises(OptionError, match="kind must be 'rigorous' or 'paper', got 'loose'"):
        truncation_bound(discretize(scalar_game), 0.4, 0.5, 25, kind="loose")
