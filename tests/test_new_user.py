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
from conftest import EXAMPLES, scalar_kwargs

from model import CcgameError, Game, GameError, cost_model, discretize, error_drift, load_game, saddle_point
from model.errors import NumericalRangeError
from nash.cli import main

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
    with pytest.raises(NumericalRangeError, match=r"grad_J1 at \(p, q\) = \(0, 0\) is not a finite number.*h = 200"):
        cm.evaluate(0.0, 0.0, derivatives=True)


@pytest.mark.parametrize("h", [236.0, 1e4, 1e300])
def test_step_too_long_names_h_and_the_range_that_works(h):
    with pytest.raises(NumericalRangeError, match=r"h = .* is too large for this game.*max Re eig\(A_bar\) = 1\.5"
                                                  r".*h up to about 23\d(\.\d+)? works"):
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
