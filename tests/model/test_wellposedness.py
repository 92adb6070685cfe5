"""The well-posedness report: every assumption, its verdict, and the games that fail one."""

from __future__ import annotations

import numpy as np
import pytest

from model import Game, GameError, well_posedness
from tests.helpers import scalar_kwargs


def test_report_on_scalar_example(scalar_game):
    r = well_posedness(scalar_game)
    names = [c.name for c in r.checks]
    assert names == [
        "stabilisable_A_B1",
        "observable_A_Qhalf",
        "gare_residual",
        "gare_psd",
        "gare_stabilising",
        "P_invertible",
        "thm2_hypothesis",
        "A_tilde_hurwitz",
    ]
    assert r.ok
    assert not r["thm2_hypothesis"].passed and r["thm2_hypothesis"].severity == "warning"
    # The roots of 0.5 X^2 + 3 X + 4 = 0 are -2 and -4: no X >= 0.
    assert "[-2]" in r["thm2_hypothesis"].detail and "[-4]" in r["thm2_hypothesis"].detail
    d = r.to_dict()
    assert d["checks"]["thm2_hypothesis"] is False and d["warnings"] == ["thm2_hypothesis"]


def test_report_on_pursuit_evasion_fails_thm2_only(pe_game):
    r = well_posedness(pe_game)
    failed = [c.name for c in r.checks if not c.passed]
    assert failed == ["thm2_hypothesis"]  # I + 2 X^2 = 0 has no real solution


def test_thm2_hypothesis_passes_when_a_psd_solution_exists():
    # A = -2, S = B2 R2^-1 B2' = 0.5, Q = 1: 0.5 X^2 - 4 X + 1 = 0 has roots 4 +- sqrt(14) > 0.
    game = Game(**scalar_kwargs(A=-2.0, Q=1.0, B2=0.5, R2=0.5))
    r = well_posedness(game)
    assert r["thm2_hypothesis"].passed
    assert r["thm2_hypothesis"].severity == "warning" and not r.warnings


def test_report_refuses_a_game_without_saddle_point():
    game = Game(**scalar_kwargs(R2=0.01))
    with pytest.raises(GameError, match="no saddle point"):
        well_posedness(game)


def test_unobservable_Q_is_reported():
    """Q = 0 with A = 1.5: the GARE 3P - P^2/2 = 0 has the stabilising root P = 6, so the
    report runs, and the unstable mode is invisible to Q^1/2."""
    game = Game(**scalar_kwargs(Q=0.0))
    r = well_posedness(game)
    np.testing.assert_allclose(r.saddle.P, [[6.0]], rtol=1e-12)
    assert not r["observable_A_Qhalf"].passed and r["observable_A_Qhalf"].severity == "error"
    assert "1.5" in r["observable_A_Qhalf"].detail
    assert not r.ok and "NOT well posed" in r.verdict
    assert [c.name for c in r.checks if not c.passed] == ["observable_A_Qhalf"]


def test_unstabilisable_mode_is_refused_as_no_saddle_point():
    """The second mode (eigenvalue 0.5) is reachable only by player 2, and Q sees it.

    Such a game never gets as far as a report whose ``stabilisable_A_B1`` fails: with
    F = A - S1 P (S1 = B1 R1^-1 B1'), the GARE reads F'P + PF = -(Q + P S1 P + P S2 P) <= 0.
    The unstabilisable eigenvalue 0.5 of A is also one of F (its left eigenvector w has
    w'B1 = 0); for its right eigenvector v, 2 * 0.5 * v'Pv <= 0 forces Pv = 0, and then the
    GARE applied to v gives Qv = 0, impossible with Q = I. So no PSD solution exists and the
    refusal must be the no-saddle-point error.
    """
    game = Game(
        A=np.diag([-1.0, 0.5]),
        B1=[[1.0], [0.0]],
        B2=[[0.0], [0.2]],
        G=np.eye(2),
        Q=np.eye(2),
        R1=1.0,
        R2=1.0,
        lambda11=1.0,
        lambda12=0.0,
        lambda21=0.0,
        lambda22=1.0,
        h=0.01,
    )
    with pytest.raises(
        GameError, match="zero-sum game has no saddle point.*no stabilising positive semidefinite"
    ):
        well_posedness(game)


def test_report_format_and_dict_agree(scalar_game):
    r = well_posedness(scalar_game)
    text = r.format()
    for c in r.checks:
        mark = "pass" if c.passed else ("WARN" if c.severity == "warning" else "FAIL")
        assert f"[{mark}] {c.name}" in text
    assert r.verdict in text and "well posed (warnings: thm2_hypothesis)" in text
    d = r.to_dict()
    assert d["ok"] is True and set(d["checks"]) == {c.name for c in r.checks}


def _both_pbh_tests(fn, A, M, monkeypatch):
    """The direct rank test (an SVD per eigenvalue) and the eigenspace one that serves large n."""
    import model.wellposedness as wp

    direct = fn(A, M)
    monkeypatch.setattr(wp, "PBH_DIRECT_MAX_N", 0)
    eigenspace = fn(A, M)
    return direct, eigenspace


@pytest.mark.parametrize("seed", range(4))
def test_the_large_n_pbh_test_agrees_with_the_direct_one_on_random_systems(seed, monkeypatch):
    import model.wellposedness as wp

    rng = np.random.default_rng(seed)
    n = 12
    A, B, C = rng.standard_normal((n, n)), rng.standard_normal((n, 2)), rng.standard_normal((3, n))
    for fn, M in ((wp.pbh_stabilisable, B), (wp.pbh_observable, C)):
        direct, eigenspace = _both_pbh_tests(fn, A, M, monkeypatch)
        assert direct == eigenspace and direct[0] is True


def test_the_large_n_pbh_test_sees_a_direction_of_a_repeated_mode_that_no_input_reaches(monkeypatch):
    """A double unstable eigenvalue whose two-dimensional eigenspace one input column cannot span: the
    rank test fails at it, and so must the eigenspace test (on the whole eigenspace, not one vector)."""
    import model.wellposedness as wp

    rng = np.random.default_rng(0)
    n = 10
    T = rng.standard_normal((n, n))
    Ti = np.linalg.inv(T)
    A = T @ np.diag([1.0, 1.0, *(-np.arange(2.0, n))]) @ Ti
    B = (T[:, 0] + T[:, 2:] @ rng.standard_normal(n - 2))[:, None]
    direct, eigenspace = _both_pbh_tests(wp.pbh_stabilisable, A, B, monkeypatch)
    assert direct == eigenspace and direct[0] is False and "[1, 1]" in direct[1]
    C = Ti[2:3]  # sees one stable mode only: every other mode is unobservable
    monkeypatch.setattr(wp, "PBH_DIRECT_MAX_N", 60)
    direct, eigenspace = _both_pbh_tests(wp.pbh_observable, A, C, monkeypatch)
    assert direct == eigenspace and direct[0] is False


def test_thm2_search_stops_at_its_work_bound_and_says_it_is_incomplete(monkeypatch):
    """Each candidate subspace costs O(n³): at large n the enumeration stops at THM2_WORK and reports
    an incomplete search (the check's warning says so) instead of running for minutes."""
    import model.wellposedness as wp

    game = Game(**scalar_kwargs())
    sols, complete = wp.thm2_solutions(game)
    assert complete and len(sols) == 2
    monkeypatch.setattr(wp, "THM2_WORK", 10.0)  # one candidate at n = 1
    sols, complete = wp.thm2_solutions(game)
    # Cut short, the search still has the solutions of the stable and unstable subspaces:
    # 0.5 X^2 + 3 X + 4 = 0 (S = B2^2/R2 = 0.5), X = -2 and X = -4.
    assert not complete
    np.testing.assert_allclose(sorted(float(X[0, 0]) for X in sols), [-4.0, -2.0], rtol=1e-12)


def test_thm2_at_large_n_finds_the_psd_solution_from_the_stable_subspace(monkeypatch):
    """Above THM2_ENUMERATE_MAX_N only the two extreme subspaces are tried; on a stable game with a
    small S = B2 R2^-1 B2' the stabilising solution is PSD, and the check passes with it."""
    import scipy.linalg as sla

    import model.wellposedness as wp

    rng = np.random.default_rng(7)
    n = 6
    A = -2.0 * np.eye(n) + 0.3 * rng.normal(size=(n, n))
    B2 = 0.2 * rng.normal(size=(n, 2))
    game = Game(
        **scalar_kwargs(A=A, B1=np.eye(n), B2=B2, G=np.eye(n), Q=np.eye(n), R1=np.eye(n), R2=np.eye(2))
    )
    monkeypatch.setattr(wp, "THM2_ENUMERATE_MAX_N", 0)
    sols, complete = wp.thm2_solutions(game)
    assert not complete
    # Independent: the stable invariant subspace of [[A, S], [-Q, -A']] by an ordered Schur form.
    S = B2 @ B2.T
    _, Z, sdim = sla.schur(np.block([[A, S], [-np.eye(n), -A.T]]), sort="lhp")
    assert sdim == n
    X_ref = Z[n:, :n] @ np.linalg.inv(Z[:n, :n])
    assert min(np.abs(X - X_ref).max() for X in sols) <= 1e-10 * np.abs(X_ref).max()
    assert np.linalg.eigvalsh(0.5 * (X_ref + X_ref.T)).min() > 0
    check = {c.name: c for c in wp.well_posedness(game).checks}["thm2_hypothesis"]
    assert check.passed, check.detail
