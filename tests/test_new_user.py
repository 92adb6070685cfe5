"""Bad input and odd games, as a new user meets them: one test per behaviour.

The rule: bad input raises a specific :class:`model.CcgameError` whose message
names the field, the expected and the found (the CLI prints it as one line and
exits 2); a valid request gets a right answer or an honest "no answer"
(exit 1) — never NaN reported as a result, never a traceback.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

from model import CcgameError, Game, GameError, cost_model, discretize, load_game, saddle_point
from model.discretization import error_drift
from model.errors import NumericalRangeError
from nash.cli import main
from tests.helpers import EXAMPLES, scalar_kwargs

SCALAR = EXAMPLES / "scalar.toml"

#: A non-finite number as printed (text) or dumped (JSON would say null).
NON_FINITE = re.compile(r"(?<![A-Za-z_])-?(nan|inf|infinity)(?![A-Za-z_])", re.IGNORECASE)

#: Agreement of the error model with its closed form (eigen-decomposition) at long steps.
CLOSED_FORM_RTOL = 1e-10


def write_game(tmp_path, name="game.toml", **changes):
    """A copy of the scalar example's TOML with some fields changed; returns the path."""
    game = Game(**scalar_kwargs(**changes))
    path = tmp_path / name
    path.write_text(game.to_toml())
    return path


def run_cli(capsys, *argv):
    """``ccgame argv`` in-process: (status, stdout, stderr)."""
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(err: str, *fragments: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("ccgame: error:"), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def closed_form_error_model(game: Game):
    """Φ, W, Λ̄, φ from the eigen-decomposition of Ā (valid for diagonalisable Ā).

    With ``Ā = V D V⁻¹`` and ``s_ij = d_i + conj(d_j)``:
    ``W = V [C_ij (e^{s_ij h} − 1)/s_ij] V^H`` with ``C = V⁻¹ ḠḠ' V^-H``, and
    ``φ(h) = Σ_ij tr-weights · ((e^{s_ij h} − 1)/s_ij − h)/s_ij``.
    """
    A_bar, G_bar, Lam = error_drift(game)
    h = game.h
    d, V = np.linalg.eig(A_bar)
    Vi = np.linalg.inv(V)
    s = d[:, None] + d.conj()[None, :]
    C = Vi @ G_bar @ G_bar.T @ Vi.conj().T
    W = (V @ (C * np.expm1(s * h) / s) @ V.conj().T).real
    # Λ̄ = ∫ e^{Ā's} Λ e^{Ās} ds = V^-H [B_ij (e^{s_ij h} − 1)/s_ij] V^-1 with B = V^H Λ V.
    B = V.conj().T @ Lam @ V
    Lbar = (Vi.conj().T @ (B * np.expm1(s.conj() * h) / s.conj()) @ Vi).real
    # tr(Λ W(t)) = Σ_ij K_ij (e^{s_ij t} − 1)/s_ij with K = (V^H Λ V)^T ∘ C entrywise.
    K = (V.conj().T @ Lam @ V).T * C
    phi = float(np.sum(K * (np.expm1(s * h) / s - h) / s).real)
    Phi = (V @ np.diag(np.exp(d * h)) @ Vi).real
    return Phi, W, Lbar, phi


# --------------------------------------------------------------------------
# Long steps: exact values, or a one-line error naming h
# --------------------------------------------------------------------------


@pytest.mark.parametrize("h", [20.0, 50.0, 200.0])
def test_error_model_is_exact_at_long_steps(h):
    # A single Van Loan block exponential lost every digit of Λ̄ by h = 50 (relative error 9e7).
    game = Game(**scalar_kwargs(h=h))
    em = discretize(game)
    Phi, W, Lbar, phi = closed_form_error_model(game)
    np.testing.assert_allclose(em.Phi, Phi, rtol=CLOSED_FORM_RTOL, atol=0)
    np.testing.assert_allclose(em.W, W, rtol=CLOSED_FORM_RTOL, atol=0)
    np.testing.assert_allclose(em.Lambda_bar, Lbar, rtol=CLOSED_FORM_RTOL, atol=1e-12 * np.abs(Lbar).max())
    np.testing.assert_allclose(em.phi, phi, rtol=CLOSED_FORM_RTOL)


def test_cost_at_h_200_with_both_always_transmitting_is_finite_and_exact():
    # p = q = 0: Σ∞ = M∘W = 0, so J1 = J̃* + λ11 + λ12, astronomically large but finite.
    game = Game(**scalar_kwargs(h=200.0))
    ev = cost_model(game).evaluate(0.0, 0.0)
    _, _, _, phi = closed_form_error_model(game)
    J_tilde = saddle_point(game).J_star + phi / 200.0
    assert ev.admissible
    np.testing.assert_array_equal(ev.Sigma, 0.0)
    np.testing.assert_allclose(ev.J1, J_tilde + 25.0 + 17.0, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(ev.J2, J_tilde - 25.0 - 15.0, rtol=CLOSED_FORM_RTOL)
    assert 1e259 < ev.J1 < 1e261


def test_derivative_that_overflows_raises_instead_of_nan():
    # dJ1/dp(0, 0) = tr(Λ̃ W11) − λ11 ≈ 1e520 at h = 200: not a double.
    cm = cost_model(Game(**scalar_kwargs(h=200.0)))
    with pytest.raises(
        NumericalRangeError, match=r"grad_J1 at \(p, q\) = \(0, 0\) is not a finite number.*h = 200"
    ):
        cm.evaluate(0.0, 0.0, derivatives=True)


@pytest.mark.parametrize("h", [236.0, 1e4, 1e300])
def test_step_too_long_names_h_and_the_range_that_works(h):
    with pytest.raises(
        NumericalRangeError,
        match=r"h = .* is too large for this game.*max Re eig\(A_bar\) = 1\.5"
        r".*h up to about 23\d(\.\d+)? works",
    ):
        discretize(Game(**scalar_kwargs(h=h)))


def test_numerical_range_error_is_a_game_error():
    assert issubclass(NumericalRangeError, GameError) and issubclass(NumericalRangeError, CcgameError)


def test_long_step_emits_no_runtime_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(NumericalRangeError):
            discretize(Game(**scalar_kwargs(h=1e4)))
        discretize(Game(**scalar_kwargs(h=200.0)))


def test_stable_game_at_huge_step_reaches_the_stationary_covariance():
    # A Hurwitz A: Φ → 0 and W → the Lyapunov solution; no overflow at any h.
    game = Game(**scalar_kwargs(A=-1.0, h=1e4))
    em = discretize(game)
    A_bar, G_bar, _ = error_drift(game)
    import scipy.linalg as sla

    W_inf = sla.solve_continuous_lyapunov(A_bar, -G_bar @ G_bar.T)
    np.testing.assert_allclose(em.W, W_inf, rtol=1e-10)
    assert np.abs(em.Phi).max() == 0.0
    assert math.isfinite(em.J_tilde_star)


def test_cli_eval_at_h_200_prints_the_finite_cost(tmp_path, capsys):
    status, out, err = run_cli(capsys, "eval", write_game(tmp_path, h=200.0), "--p", "0", "--q", "0")
    assert status == 0, err
    assert not NON_FINITE.search(out), out
    assert "J1 = 8.508" in out


def test_cli_eval_at_h_1e4_is_one_line_naming_h(tmp_path, capsys):
    status, out, err = run_cli(capsys, "eval", write_game(tmp_path, h=1e4), "--p", "0", "--q", "0")
    assert status == 2
    assert out == ""
    assert_one_line_error(err, "h = 10000 is too large", "works for this game")


# --------------------------------------------------------------------------
# Entries of extreme size: exact answers by scale invariance, or a named overflow
# --------------------------------------------------------------------------

#: Agreement of a rescaled game's costs with the base game's (only rounding differs).
INVARIANCE_RTOL = 1e-12


def _scaled_lambdas(k):
    base = scalar_kwargs()
    return {name: base[name] * k for name in ("lambda11", "lambda12", "lambda21", "lambda22")}


@pytest.fixture(scope="module")
def base_costs():
    return cost_model(Game(**scalar_kwargs())).evaluate(0.3, 0.5)


@pytest.mark.parametrize("alpha", [1e150, 1e-150, 1e300, 1e-300])
def test_time_rescaled_game_has_exactly_rescaled_costs(alpha, base_costs):
    # A -> αA, B_i -> √α B_i, Q -> αQ, G -> √α G, h -> h/α, λ -> αλ leaves Φ, W, ρ unchanged and
    # multiplies every cost by α: entries from 1e-300 to 1e300 must give the paper's game back.
    r = math.sqrt(alpha)
    game = Game(
        **scalar_kwargs(
            A=1.5 * alpha, B1=r, B2=0.5 * r, Q=4 * alpha, G=4 * r, h=0.01 / alpha, **_scaled_lambdas(alpha)
        )
    )
    ev = cost_model(game).evaluate(0.3, 0.5)
    np.testing.assert_allclose(ev.rho, base_costs.rho, rtol=INVARIANCE_RTOL)
    np.testing.assert_allclose(
        [ev.J1, ev.J2], alpha * np.array([base_costs.J1, base_costs.J2]), rtol=INVARIANCE_RTOL
    )


@pytest.mark.parametrize("kappa", [1e150, 1e-150, 1e300, 1e-300])
def test_weight_rescaled_game_has_exactly_rescaled_costs(kappa, base_costs):
    # Q, R1, R2, λ -> κ(Q, R1, R2, λ): P -> κP, Ā unchanged, every cost -> κ cost.
    game = Game(**scalar_kwargs(Q=4 * kappa, R1=kappa, R2=0.5 * kappa, **_scaled_lambdas(kappa)))
    ev = cost_model(game).evaluate(0.3, 0.5)
    np.testing.assert_allclose(
        [ev.J1, ev.J2], kappa * np.array([base_costs.J1, base_costs.J2]), rtol=INVARIANCE_RTOL
    )


@pytest.mark.parametrize("gamma", [1e150, 1e-150, 1e75])
def test_noise_rescaled_game_has_exactly_rescaled_costs(gamma, base_costs):
    # G -> γG, λ -> γ²λ: W, Σ∞, J* and every cost -> γ² times.
    game = Game(**scalar_kwargs(G=4 * gamma, **_scaled_lambdas(gamma * gamma)))
    ev = cost_model(game).evaluate(0.3, 0.5)
    np.testing.assert_allclose(
        [ev.J1, ev.J2], gamma**2 * np.array([base_costs.J1, base_costs.J2]), rtol=INVARIANCE_RTOL
    )


@pytest.mark.parametrize(
    "changes, P",
    [
        # Scalar GARE 2aP + Q − sP² = 0, s = B1²/R1 − B2²/R2: P = (a + √(a² + sQ))/s.
        ({"Q": 4e-150}, 6.0),
        ({"Q": 4e150}, (1.5 + math.sqrt(1.5**2 + 0.5 * 4e150)) / 0.5),
        ({"R1": 1e-150}, (1.5 + math.sqrt(1.5**2 + (1e150 - 0.5) * 4)) / (1e150 - 0.5)),
        ({"B1": 1e150}, (1.5 + math.sqrt(1.5**2 + (1e300 - 0.5) * 4)) / (1e300 - 0.5)),
        ({"A": 1.5e150}, 6e150),
    ],
)
def test_gare_with_weights_of_very_different_sizes_is_solved(changes, P):
    # control.care on the unscaled equation failed on every one of these ("no saddle point").
    np.testing.assert_allclose(saddle_point(Game(**scalar_kwargs(**changes))).P, [[P]], rtol=1e-12)


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"B1": 1e300}, r"B1 R1\^-1 B1' is not finite: the entries of B1 \(largest \|B1\| = 1e\+300\)"),
        ({"B2": 5e299}, r"B2 R2\^-1 B2' is not finite"),
        ({"G": 4e300}, r"J\* = tr\(P G G'\) is not finite \(largest \|G\| = 4e\+300.*rescale G"),
        ({"A": 1.5e300}, r"the GARE does not fit in double precision.*largest \|A\| = 1.5e\+300"),
    ],
)
def test_entries_too_large_for_double_precision_name_the_field(changes, match):
    with pytest.raises(NumericalRangeError, match=match):
        discretize(Game(**scalar_kwargs(**changes)))


@pytest.mark.parametrize("changes", [{"R1": 1e150}, {"R2": 5e-151}, {"B1": 1e-150}, {"B2": 5e149}])
def test_weights_without_a_saddle_point_still_say_so(changes):
    # Here s = B1²/R1 − B2²/R2 < 0: both roots of the scalar GARE are negative.
    with pytest.raises(GameError, match="no saddle point with these weights"):
        saddle_point(Game(**scalar_kwargs(**changes)))


def test_overflow_from_entries_blames_the_entries_not_h():
    with pytest.raises(
        NumericalRangeError,
        match=r"at h = 1000 because the entries of the game are too large"
        r".*finite only for h up to about 3\.\d",
    ):
        discretize(Game(**scalar_kwargs(A=-1.0, G=1e154, h=1e3)))


def test_marginal_mode_at_an_enormous_step_is_refused():
    # A = 0: Ā's zero eigenvalue is computed as ±1e-16 and e^(Āh) at h = 1e38 came out as 1e190.
    with pytest.raises(
        NumericalRangeError,
        match=r"h = 1e\+07 is too long for this game to be computed "
        r"reliably.*h up to about 2\.\d+e\+06",
    ):
        discretize(Game(**scalar_kwargs(A=0.0, h=1e7)))


@pytest.mark.parametrize("changes", [{"Q": 4e150}, {"R1": 1e-150}, {"B1": 1e150}])
def test_stiff_game_is_refused_with_the_step_that_works(changes):
    # P^-1 Λ_i ~ 1e75 beside the mode A = 1.5: at |Ā| h = 1e73 that mode is rounding noise.
    with pytest.raises(
        NumericalRangeError,
        match=r"h = 0.01 is too long for this game to be computed reliably"
        r".*slow mode of A beside fast estimator gains.*h up to about",
    ):
        discretize(Game(**scalar_kwargs(**changes)))


def test_marginal_mode_at_a_long_step_is_exact():
    # A = 0 at h = 1e4: Φ tends to the projector on the e1 = e2 mode; compare with the closed form.
    game = Game(**scalar_kwargs(A=0.0, h=1e4))
    em = discretize(game)
    A_bar, _, _ = error_drift(game)
    import scipy.linalg as sla

    np.testing.assert_allclose(em.Phi, sla.expm(A_bar * 1e4), rtol=1e-10, atol=1e-12)
    assert math.isfinite(em.J_tilde_star)


@pytest.mark.parametrize("alpha", [1e300, 1e-300])
def test_well_posedness_report_is_scale_invariant(alpha):
    r = math.sqrt(alpha)
    from model import well_posedness

    game = Game(**scalar_kwargs(A=1.5 * alpha, B1=r, B2=0.5 * r, Q=4 * alpha, G=4 * r, h=0.01 / alpha))
    report = well_posedness(game)
    assert report.ok and [c.name for c in report.warnings] == ["thm2_hypothesis"]


# --------------------------------------------------------------------------
# Exit statuses: "none exists" is 1, a request that makes no sense is 2
# --------------------------------------------------------------------------


def test_cli_br_without_an_admissible_response_exits_1(capsys):
    # Against p = 1 every q has rho >= 1 (scalar example): no cost, so no best response, exists.
    status, out, err = run_cli(capsys, "br", SCALAR, "--player", "2", "--against", "1")
    assert status == 1 and err == ""
    assert "NO BEST RESPONSE: no admissible q against p = 1" in out


def test_cli_br_without_an_admissible_response_json(capsys):
    import json

    status, out, _ = run_cli(capsys, "br", SCALAR, "--player", "2", "--against", "1", "--json")
    d = json.loads(out)
    assert status == 1 and d["success"] is False and d["status"] == "no_admissible_point" and d["x"] is None


def test_cli_gradient_outside_the_admissible_set_exits_1(capsys):
    status, out, err = run_cli(capsys, "gradient", SCALAR, "--p", "1", "--q", "1")
    assert status == 1 and err == ""
    assert "NOT ADMISSIBLE" in out and "rho(p, q) = 1.03" in out


def test_cli_gradient_outside_the_admissible_set_json(capsys):
    import json

    status, out, _ = run_cli(capsys, "gradient", SCALAR, "--p", "0.97", "--q", "0.5", "--json")
    d = json.loads(out)
    assert status == 1 and d["admissible"] is False and d["rho"] >= 1


def test_cli_eval_outside_the_admissible_set_exits_1(capsys):
    status, out, err = run_cli(capsys, "eval", SCALAR, "--p", "1", "--q", "1")
    assert status == 1 and err == "" and "NOT ADMISSIBLE" in out


def test_fd_step_too_large_near_the_edge_is_an_option_error(tmp_path, capsys):
    # h = 10: the admissible set is p, q < ~1e-13, so no stencil of step 1e-6 fits around (0, 0).
    status, out, err = run_cli(capsys, "gradient", write_game(tmp_path, h=10.0), "--p", "0", "--q", "0")
    assert status == 2 and out == ""
    assert_one_line_error(err, "fd_step (--fd-step) = 1e-06 is too large at (p, q) = (0, 0)")


def test_cli_gradient_that_overflows_is_one_line(tmp_path, capsys):
    status, out, err = run_cli(capsys, "gradient", write_game(tmp_path, h=200.0), "--p", "0", "--q", "0")
    assert status == 2 and out == ""
    assert_one_line_error(err, "dJ1_dp (ad [exact]) at (p, q) = (0, 0) is not a finite number", "h = 200")


def test_cli_check_names_a_step_that_overflows(tmp_path, capsys):
    status, out, err = run_cli(capsys, "check", write_game(tmp_path, h=1e4))
    assert status == 2 and out == ""
    assert_one_line_error(err, "h = 10000 is too large for this game", "h up to about 23")


def test_cli_check_reports_the_error_model(capsys):
    status, out, _ = run_cli(capsys, "check", SCALAR)
    assert status == 0 and "error model at h = 0.01 (exact): J~* = J* + phi(h)/h = 116.0196" in out


# --------------------------------------------------------------------------
# Game files: every error names the file (and the table of the field)
# --------------------------------------------------------------------------


def _edited_example(tmp_path, old, new, name="edited.toml"):
    text = SCALAR.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        (
            "B1 = [[1.0]]",
            "B1 = [[1.0], [2.0]]",
            "[system] B1 must be 1x(any) (n x m1, n = rows of A), got 2x1",
        ),
        ("A = [[1.5]]", "A = [[1.5, 0.0]]", "[system] A must be square (n x n), got 1x2"),
        ("Q = [[4.0]]", "Q = [[4.0, 1.0], [1.0]]", "[weights] Q must be a real matrix"),
        ("R1 = [[1.0]]", "R1 = [[1.0, 0.0], [0.0, 1.0]]", "[weights] R1 must be 1x1"),
        ("h = 0.01", "h = -0.01", "[discretization] h must be > 0, got -0.01"),
        (
            '# method = "exact"',
            'method = "rk4"',
            "[discretization] method must be one of ['exact', 'euler'], got 'rk4'",
        ),
        ("lambda11 = 25.0", "lambda11 = 0.0", "[communication] lambda11 must be > 0"),
    ],
)
def test_field_error_in_a_game_file_names_the_file_and_table(tmp_path, capsys, old, new, fragment):
    path = _edited_example(tmp_path, old, new)
    with pytest.raises(GameError) as info:
        load_game(path)
    assert str(info.value).startswith(f"{path}: "), str(info.value)
    status, out, err = run_cli(capsys, "check", path)
    assert status == 2 and out == ""
    assert_one_line_error(err, str(path), fragment)


def test_error_found_after_reading_names_the_file(tmp_path, capsys):
    path = _edited_example(tmp_path, "R2 = [[0.5]]", "R2 = [[0.01]]")
    status, _, err = run_cli(capsys, "eval", path, "--p", "0.3", "--q", "0.5")
    assert status == 2
    assert_one_line_error(err, f"{path}: the zero-sum game has no saddle point")


# --------------------------------------------------------------------------
# cost_per = "time" with tiny steps
# --------------------------------------------------------------------------


def test_cost_per_time_with_tiny_h_is_exact(base_costs):
    # c = 1/h: J1 = J̃* + tr(Λ̃Σ∞) + (λ11 (1 − p) + λ12 (1 − q)) / h, however large.
    h = 1e-300
    ev = cost_model(Game(**scalar_kwargs(h=h, cost_per="time"))).evaluate(0.3, 0.5)
    np.testing.assert_allclose(ev.J1, (25.0 * 0.7 + 17.0 * 0.5) / h, rtol=1e-12)
    np.testing.assert_allclose(ev.J2, -(25.0 * 0.7 + 15.0 * 0.5) / h, rtol=1e-12)


def test_cost_per_time_whose_costs_overflow_names_h_and_cost_per():
    with pytest.raises(
        NumericalRangeError,
        match=r"cost_per = 'time' with h = \S+: .*lambda/h.*"
        r"use h >= 1\.39e-307 or cost_per = 'step'",
    ):
        cost_model(Game(**scalar_kwargs(h=1e-307, cost_per="time")))


@pytest.mark.parametrize("h", [1e-9, 1e-100, 1e-300])
def test_tiny_steps_tend_to_the_continuous_limit(h):
    # h -> 0: Λ̃ -> Λ, φ(h)/h -> 0, Σ∞ -> 0: the costs tend to J* plus the transmission costs.
    game = Game(**scalar_kwargs(h=h))
    ev = cost_model(game).evaluate(0.3, 0.5)
    J_star = saddle_point(game).J_star
    np.testing.assert_allclose(ev.J1, J_star + 25.0 * 0.7 + 17.0 * 0.5, rtol=1e-7)
    em = discretize(game)
    np.testing.assert_allclose(em.Lambda_tilde, em.Lambda, rtol=0, atol=1e3 * h)
    np.testing.assert_allclose(em.W, h * em.G_bar @ em.G_bar.T, rtol=1e3 * h)


@pytest.mark.parametrize("h", [1e-320, 5e-324])
def test_subnormal_step_is_refused(h):
    # W ~ 16 h is subnormal: a few significant bits (Λ̃ was 51 for 50.74 at h = 5e-324).
    with pytest.raises(NumericalRangeError, match=r"W underflows at h = .*below the smallest normal double"):
        discretize(Game(**scalar_kwargs(h=h)))


# --------------------------------------------------------------------------
# rho near 1: the digits that are left, or no answer
# --------------------------------------------------------------------------


def _edge_p(q=0.5):
    from scipy.optimize import brentq

    cm = cost_model(load_game(SCALAR))
    return brentq(lambda p: cm.rho(p, q) - 1.0, 0.5, 0.99, xtol=1e-17, rtol=8.9e-16)


def test_cli_eval_near_the_edge_says_how_many_digits_are_left(capsys):
    p = _edge_p() - 1e-11
    status, out, _ = run_cli(capsys, "eval", SCALAR, "--p", repr(p), "--q", "0.5")
    assert status == 0 and "J1 =" in out
    assert re.search(
        r"note: near the edge of the admissible set \(1 - rho = 1\.\de-11\).*about 4 correct", out
    )


def test_cli_eval_at_rounding_distance_from_the_edge_is_no_answer(capsys):
    import json

    # The largest double p with rho(p, 0.5) < 1: 1 - rho is of the order of eps.
    cm = cost_model(load_game(SCALAR))
    p = _edge_p()
    while not cm.rho(p, 0.5) < 1.0:
        p = np.nextafter(p, 0.0)
    assert 1.0 - cm.rho(p, 0.5) < 1e-15
    status, out, _ = run_cli(capsys, "eval", SCALAR, "--p", repr(float(p)), "--q", "0.5", "--json")
    d = json.loads(out)
    assert (
        status == 1 and d["admissible"] is True and d["J1"] is None and "rounding noise" in d["accuracy_note"]
    )


# --------------------------------------------------------------------------
# Odd games in best responses and equilibria (nash/best_response.py, nash/equilibrium/,
# model/admissible.py): thin admissible sets, a best response next to the edge
# --------------------------------------------------------------------------


def test_solve_at_h_10_does_not_claim_an_empty_admissible_set():
    from nash import solve

    res = solve(Game(**scalar_kwargs(h=10.0)))
    assert res is not None  # an equilibrium, or success = False with the reason


def test_cli_solve_at_h_10_is_not_an_input_error(tmp_path, capsys):
    status, out, err = run_cli(capsys, "solve", write_game(tmp_path, h=10.0))
    assert status in (0, 1) and "looks empty" not in out + err


def test_admissible_interval_narrower_than_the_tolerance_is_found():
    from model import admissible_intervals

    em = discretize(Game(**scalar_kwargs(h=10.0)))
    cm = cost_model(Game(**scalar_kwargs(h=10.0)))
    assert cm.rho(2e-14, 0.0) < 1.0  # admissible, by the package's own rho
    ((lo, hi),) = admissible_intervals(em, 1, 0.0)
    assert lo == 0.0 and hi >= 2e-14


def test_best_response_at_h_10_against_zero_is_zero():
    from nash import best_response

    game = Game(**scalar_kwargs(h=10.0))
    cm = cost_model(game)
    assert cm.evaluate(0.0, 0.0).J1 < cm.evaluate(1e-15, 0.0).J1 < cm.evaluate(1e-14, 0.0).J1
    br = best_response(game, 1, 0.0)
    assert br.success and br.x == 0.0


def test_best_response_with_cost_per_time_and_tiny_h_is_found():
    from nash import best_response

    game = Game(**scalar_kwargs(h=1e-6, cost_per="time"))
    br = best_response(game, 1, 0.5)
    assert br.success
    np.testing.assert_allclose(br.x, 0.9999841785965036, rtol=0, atol=1e-9)


def test_best_response_at_h_200_against_zero_is_zero():
    from nash import best_response

    game = Game(**scalar_kwargs(h=200.0))
    cm = cost_model(game)
    assert cm.evaluate(0.0, 0.0).J1 <= cm.evaluate(1e-270, 0.0).J1
    br = best_response(game, 1, 0.0)
    assert br.success and br.x == 0.0 and math.isfinite(br.J)


def test_best_response_at_h_234_finds_the_only_admissible_point():
    from nash import best_response

    game = Game(**scalar_kwargs(h=234.0))
    assert cost_model(game).evaluate(0.0, 0.0).admissible
    br = best_response(game, 1, 0.0)
    assert br.success and br.x == 0.0


def test_cli_solve_at_h_200_keeps_stderr_clean(tmp_path, capfd):
    status = main(["solve", str(write_game(tmp_path, h=200.0))])
    _out, err = capfd.readouterr()
    assert status == 1 and err == ""


def test_solve_at_h_234_emits_no_runtime_warning():
    from nash import solve

    game = Game(**scalar_kwargs(h=234.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        solve(game)


@pytest.mark.parametrize(
    "changes, error, match",
    [
        (
            {"Q": 1.5e308},
            NumericalRangeError,
            r"the GARE does not fit in double precision.*\|Q\| = 1\.5e\+308",
        ),
        (
            {
                "A": [[1.5, 0.0], [0.0, 1.5]],
                "B1": [[1.0], [1.0]],
                "B2": [[0.5], [0.5]],
                "G": [[4.0, 0.0], [0.0, 4.0]],
                "Q": [[1e308, 1e308], [-1e308, 1e308]],
            },
            GameError,
            r"Q must be symmetric, got max \|Q - Q'\| = 2 \* 1e\+308",
        ),
    ],
)
def test_entries_near_the_largest_double_raise_without_runtime_warnings(changes, error, match):
    # Q + Q' overflowed into inf and eigvalsh raised LinAlgError (a traceback, exit 3).
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(error, match=match):
            discretize(Game(**scalar_kwargs(**changes)))
