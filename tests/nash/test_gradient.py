"""Gradient inspection: five derivative sources (AD on the exact and on the structured backend,
truncated AD, Sylvester solve, finite differences) against each other and against the
reference's docs/model.md §6 derivatives; above the sources' sizes, the ones that fit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from model import InadmissibleError, OptionError, ProbabilityError, admissible_intervals, discretize
from nash.gradient import SOURCES, discrepancy, inspect_gradients, sylvester_derivatives
from tests.reference import reference

# Tolerances, all in the metric of `discrepancy` (|a - b| / max(1, |a|, |b|)).
#
# AD on the exact graph, the dense Sylvester solve and AD on the t_p = 400 series
# differ only by rounding: each is a few hundred flops on O(1)-conditioned
# systems (measured <= 1e-14).  The series' own truncation error is O(t_p rho^t_p)
# for the derivatives, below 1e-50 at the interior points used here (rho <= 0.8),
# so it does not enter.
EXACT_TOL = 1e-10
# Central differences with h = 1e-6: rounding eps |J| / h ~ 1e-16 * 1e2 / 1e-6 =
# 1e-8 (relative to |J'| >= 1), truncation h^2 |J'''| / 6 ~ 1e-12 (measured <= 3e-9).
FD_GRAD_TOL = 1e-7
# Second differences with h = 1e-4: rounding 4 eps |J| / h^2 ~ 4e-6 absolute, i.e.
# ~1e-7 relative to |H| ~ 10-100, plus truncation h^2 |J''''| / 12; one-sided
# stencils near the box edges have a ~10x larger truncation constant (measured
# <= 3.2e-5 at (0, 1) on the n = 3 game, 5e-7 in the interior).
FD_HESS_TOL = 1e-4
# Hessians of the reference: central differences (step 1e-5) of its exact gradients,
# accurate to ~eps |J'| / h + h^2 |J''''| ~ 1e-9 relative.
REF_HESS_STEP = 1e-5
REF_HESS_TOL = 1e-6

INTERIOR_POINTS = [(0.3, 0.6), (0.5, 0.5), (0.7, 0.2)]


def _check_agreement(report, exact_tol=EXACT_TOL, fd_grad_tol=FD_GRAD_TOL, fd_hess_tol=FD_HESS_TOL):
    for pair, d in report.discrepancy.items():
        tol = fd_grad_tol if "fd" in pair else exact_tol
        assert d <= tol, (pair, d)
    for pair, d in report.hessian_discrepancy.items():
        tol = fd_hess_tol if "fd" in pair else exact_tol
        assert d <= tol, (pair, d)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_every_source_agrees_at_interior_points(which, games):
    game = games[which]
    for p, q in INTERIOR_POINTS:
        report = inspect_gradients(game, p, q)
        assert report.rho <= 0.8  # the premise of EXACT_TOL for the truncated source
        assert set(report.sources) == set(SOURCES)
        assert report.fd_stencil["gradient"] == {"p": "central", "q": "central"}
        _check_agreement(report)
        assert report.max_discrepancy == max(report.discrepancy.values())
        assert len(report.discrepancy) == 10 and not report.not_run


@pytest.mark.parametrize(
    "which, point, stencil",
    [
        ("scalar", (0.0, 0.4), ("forward", "central")),
        ("scalar", (0.8, 1.0), ("central", "backward")),
        ("pe", (0.0, 1.0), ("forward", "backward")),
        ("n3", (1e-7, 0.999_999_9), ("forward", "backward")),
    ],
)
def test_finite_differences_go_one_sided_at_the_box_edges(which, point, stencil, games):
    game = games[which]
    report = inspect_gradients(game, *point)
    for part in ("gradient", "hessian"):
        assert (report.fd_stencil[part]["p"], report.fd_stencil[part]["q"]) == stencil
    assert discrepancy(report["ad"].gradient, report["sylvester"].gradient) <= EXACT_TOL
    assert discrepancy(report["ad"].hessians, report["sylvester"].hessians) <= EXACT_TOL
    assert discrepancy(report["ad"].gradient, report["fd"].gradient) <= FD_GRAD_TOL
    assert discrepancy(report["ad"].hessians, report["fd"].hessians) <= FD_HESS_TOL


def test_finite_differences_go_one_sided_at_the_edge_of_the_admissible_set(scalar_game):
    em = discretize(scalar_game)
    q = 0.5
    edge = admissible_intervals(em, 1, q)[0][1]
    p = edge - 5e-5  # the central Hessian stencil (step 1e-4) would cross rho = 1
    ref = reference(scalar_game)
    assert ref.rho(p + 1e-4, q) >= 1.0 > ref.rho(p, q)
    report = inspect_gradients(scalar_game, p, q)
    assert report.fd_stencil["hessian"]["p"] == "backward"
    assert report.fd_stencil["gradient"]["p"] == "central"
    # Near rho = 1 the derivatives are large and (I - L) ill-conditioned (1 - rho ~ 1e-4).
    assert discrepancy(report["ad"].gradient, report["sylvester"].gradient) <= 1e-8
    assert np.all(np.isfinite(report["fd"].hessians))


def test_hessians_are_symmetric_and_equal_for_both_players(scalar_game, n3_game):
    # The transmission terms are affine in (p, q): J1 and J2 share their curvature.
    for game in (scalar_game, n3_game):
        report = inspect_gradients(game, 0.4, 0.5)
        for name in ("ad", "truncated", "sylvester"):
            d = report[name]
            np.testing.assert_allclose(d.hess_J1, d.hess_J1.T, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(d.hess_J1, d.hess_J2, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cost_per", ["step", "time"])
def test_transmission_terms_have_the_cost_formulas_signs(scalar_game, cost_per):
    game = scalar_game.replace(cost_per=cost_per)
    c = game.cost_scale
    r = inspect_gradients(game, 0.3, 0.6)
    for name in SOURCES:
        d = r[name]
        # dJ1/dp = tr(Λ̃Σ_p) − cλ11 and dJ2/dp = tr(Λ̃Σ_p) + cλ21: the difference is c(λ11 + λ21).
        np.testing.assert_allclose(d.dJ2_dp - d.dJ1_dp, c * (game.lambda11 + game.lambda21), rtol=1e-8)
        np.testing.assert_allclose(d.dJ2_dq - d.dJ1_dq, c * (game.lambda12 + game.lambda22), rtol=1e-8)


def test_truncated_source_departs_near_the_edge_and_converges_with_t_p(scalar_game):
    # At rho = 0.99 the t_p = 400 series still misses a visible part of dΣ∞.
    near_edge = inspect_gradients(scalar_game, 0.9, 0.5)
    assert near_edge.rho > 0.98
    assert near_edge.discrepancy["ad-truncated"] > 1e-3
    assert near_edge.discrepancy["ad-sylvester"] <= EXACT_TOL
    errs = [
        inspect_gradients(scalar_game, 0.5, 0.5, truncation=t).discrepancy["ad-truncated"]
        for t in (5, 25, 100)
    ]
    assert errs[0] > errs[1] > errs[2] and errs[2] <= EXACT_TOL


def test_report_to_dict_is_json_ready(scalar_game):
    d = inspect_gradients(scalar_game, 0.3, 0.6).to_dict()
    json.dumps(d, allow_nan=False)
    for name in SOURCES:
        assert set(d[name]) == {"dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq"}
        assert np.shape(d["hessian"][name]["J1"]) == (2, 2)
    assert d["t_p"] == 400 and d["fd_step"] == 1e-6


def test_discrepancy_is_relative_above_one_and_absolute_below():
    assert discrepancy([100.0], [101.0]) == pytest.approx(1 / 101)
    assert discrepancy([1e-3], [2e-3]) == pytest.approx(1e-3)


@pytest.mark.parametrize(
    "p, q, error, match",
    [
        (1.5, 0.5, ProbabilityError, "p must be a number in \\[0, 1\\]"),
        (0.5, float("nan"), ProbabilityError, "q must be"),
        (0.97, 0.5, InadmissibleError, "rho\\(p, q\\) = 1.0\\d+ >= 1.*nothing meaningful to inspect"),
    ],
)
def test_bad_points_raise(scalar_game, p, q, error, match):
    with pytest.raises(error, match=match):
        inspect_gradients(scalar_game, p, q)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fd_step": 0.0}, "fd_step"),
        ({"fd_hessian_step": 0.5}, "fd_hessian_step"),
        ({"truncation": 0}, "truncation"),
    ],
)
def test_bad_options_raise(scalar_game, kwargs, match):
    with pytest.raises(OptionError, match=match):
        inspect_gradients(scalar_game, 0.3, 0.6, **kwargs)


def _reference_derivatives(ref, p, q):
    """Gradient [dJ1_dp, dJ1_dq, dJ2_dp, dJ2_dq] and both Hessians from the reference."""
    G = ref.gradients(p, q)
    h = REF_HESS_STEP
    dp = (ref.gradients(p + h, q) - ref.gradients(p - h, q)) / (2 * h)
    dq = (ref.gradients(p, q + h) - ref.gradients(p, q - h)) / (2 * h)
    H = np.stack([np.column_stack([dp[k], dq[k]]) for k in range(2)])
    return G.ravel(), H


@pytest.mark.parametrize("which", ["scalar", "pe", "n3"])
def test_every_source_matches_the_reference_derivatives(which, games):
    game = games[which]
    ref = reference(game)
    for p, q in INTERIOR_POINTS:
        report = inspect_gradients(game, p, q)
        grad, hess = _reference_derivatives(ref, p, q)
        for name in SOURCES:
            d = report[name]
            tol = FD_GRAD_TOL if name == "fd" else EXACT_TOL
            assert discrepancy(d.gradient, grad) <= tol, (name, p, q)
            htol = FD_HESS_TOL if name == "fd" else REF_HESS_TOL
            assert discrepancy(d.hessians, hess) <= htol, (name, p, q)


def test_sylvester_derivatives_alone_match_the_reference(scalar_game, pe_game):
    for game in (scalar_game, pe_game):
        d = sylvester_derivatives(game, 0.4, 0.5)
        grad, hess = _reference_derivatives(reference(game), 0.4, 0.5)
        assert discrepancy(d.gradient, grad) <= EXACT_TOL
        assert discrepancy(d.hessians, hess) <= REF_HESS_TOL


def test_report_text_names_every_source(scalar_game):
    text = inspect_gradients(scalar_game, 0.3, 0.6).format()
    for name in ("dJ1_dp", "sylvester", "max"):
        assert name in text


def test_unknown_source_is_rejected(scalar_game):
    report = inspect_gradients(scalar_game, 0.3, 0.6)
    with pytest.raises(
        OptionError, match=r"source must be one of \['ad', 'structured', 'truncated', 'sylvester', 'fd'\]"
    ):
        report["adjoint"]


def test_above_their_sizes_sources_are_not_run_and_say_why_the_others_agree():
    """n = 12: the series at the largest t_p does not fit (its work per evaluation), the exact LU
    node, the structured backend, the dense Sylvester solve and finite differences do, and agree."""
    from model.sigma import MAX_TRUNCATION
    from tests.helpers import random_game

    game = random_game(5, 12)
    report = inspect_gradients(game, 0.4, 0.7, truncation=MAX_TRUNCATION)
    assert set(report.sources) == {"ad", "structured", "sylvester", "fd"}
    assert (
        set(report.not_run) == {"truncated"}
        and "too large for sigma='truncated" in report.not_run["truncated"]
    )
    assert report.truncation_bound is None and report.values == "exact"
    _check_agreement(report)
    with pytest.raises(OptionError, match="'truncated' was not run: n = 12 is too large"):
        report["truncated"]
    text = report.format()
    assert "truncated" in text and "not run: n = 12" in text
    assert json.loads(json.dumps(report.to_dict()))["not_run"] == report.not_run


@pytest.mark.slow
def test_at_n_30_the_structured_derivatives_agree_with_finite_differences_of_its_values():
    """Only the structured backend and finite differences of its values fit n = 30 (exact: 2.5e10
    flops an evaluation; Sylvester: 3600 unknowns).  Its implicit derivatives against central
    differences of its values.  A value's error is its residual times the condition of I - L
    (relative 1e-13 times ~1/(1 - rho) = 2.5 here, and correlated between nearby points, which
    the difference cancels in part): measured 3.0e-9 for the gradients (|J'| ~ 10-40 at
    h = 1e-6) and 3.6e-6 for the Hessians (h = 1e-4, where rounding grows as 1/h^2)."""
    from tests.helpers import formation_game

    report = inspect_gradients(formation_game(30), 0.5, 0.6)
    assert set(report.sources) == {"structured", "fd"} and report.values == "structured"
    assert set(report.not_run) == {"ad", "truncated", "sylvester"}
    assert report.discrepancy["structured-fd"] <= 1e-6
    assert report.hessian_discrepancy["structured-fd"] <= 1e-4


def test_above_the_dense_size_a_stencil_past_the_edge_of_D_gives_way_to_a_one_sided_one():
    """Above n = 8 the stencils are checked by the exact admissibility test (no eigenvalue).  Half a
    Hessian step inside player 1's edge of D the central Hessian stencil reaches past it, as the
    reference's dense rho confirms, so the backward one is taken; the gradient's stencil, a hundred
    times narrower, stays central."""
    from model.admissible import DENSE_MAX_N
    from nash.gradient.finite_differences import finite_difference_derivatives
    from nash.names import DEFAULT_FD_HESSIAN_STEP
    from tests.helpers import random_game

    game = random_game(0, DENSE_MAX_N + 1)
    q = 0.3
    ((_, hi),) = admissible_intervals(discretize(game), 1, q)
    p = hi - 0.5 * DEFAULT_FD_HESSIAN_STEP
    ref = reference(game)
    assert ref.rho(p + DEFAULT_FD_HESSIAN_STEP, q) > 1.0 > ref.rho(p - 3 * DEFAULT_FD_HESSIAN_STEP, q)
    _, stencil = finite_difference_derivatives(game, p, q)
    assert stencil["hessian"] == {"p": "backward", "q": "central"}
    assert stencil["gradient"] == {"p": "central", "q": "central"}
