"""``ccgame simulate``: the closed loop at the certified equilibrium (default) or a given point."""

from __future__ import annotations

import json

import numpy as np

from tests.helpers import SCALAR, one_error_line, run_cli
from tests.reference import reference, reference_equilibrium


def test_simulate_defaults_to_the_certified_equilibrium_and_prints_both_costs(capsys, scalar_game):
    code, out, err = run_cli(capsys, "simulate", SCALAR, "--horizon", "20", "--paths", "50", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    np.testing.assert_allclose([d["p"], d["q"]], reference_equilibrium(scalar_game), atol=1e-8)
    assert {"J1", "J2", "J1_mc", "J2_mc", "J1_ci", "J2_ci", "rate1", "rate2", "Sigma_mc", "Sigma"} <= set(d)
    np.testing.assert_allclose(d["J1"], reference(scalar_game).costs(d["p"], d["q"])[0], rtol=1e-10)
    code, out, _ = run_cli(capsys, "simulate", SCALAR, "--horizon", "5", "--paths", "20")
    assert code == 0 and "analytic" in out and "simulated" in out and "99% CI" in out


def test_simulate_outside_D_is_one_error_line(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--p", "0.99", "--q", "0.5")
    assert code == 2 and "outside the admissible set" in one_error_line(err)


def test_simulate_needs_both_or_neither_probability(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--p", "0.4")
    assert code == 2 and "--p and --q go together" in one_error_line(err)


def test_simulate_rejects_a_bad_horizon(capsys):
    code, _, err = run_cli(capsys, "simulate", SCALAR, "--horizon", "-1")
    assert code == 2 and "--horizon must be a positive number" in one_error_line(err)


def test_simulate_plot_writes_one_path(capsys, tmp_path):
    out = tmp_path / "path.png"
    code, stdout, err = run_cli(
        capsys, "simulate", SCALAR, "--horizon", "3", "--paths", "10", "--plot", str(out)
    )
    assert code == 0 and err == "" and "drawn to" in stdout
    assert out.read_bytes().startswith(b"\x89PNG")


def test_simulate_with_plot_simulates_once_and_prints_the_numbers_it_prints_without(
    capsys, tmp_path, monkeypatch
):
    """--plot keeps the first path of the one run: one call of model.simulate, and the same seed gives the
    same printed numbers with and without the figure."""
    import sys

    import model

    real = model.simulate
    calls = []

    def counting(*args, **kwargs):
        calls.append(kwargs)
        return real(*args, **kwargs)

    # Wherever the command finds simulate: the package, its module, the command's own module.
    monkeypatch.setattr(model, "simulate", counting)
    monkeypatch.setattr(sys.modules["model.simulate"], "simulate", counting)
    monkeypatch.setattr(sys.modules["nash.cli.simulate"], "simulate", counting, raising=False)
    argv = (
        "simulate",
        SCALAR,
        "--p",
        "0.4",
        "--q",
        "0.5",
        "--horizon",
        "4",
        "--paths",
        "12",
        "--seed",
        "5",
        "--json",
    )
    code, out, err = run_cli(capsys, *argv, "--plot", str(tmp_path / "path.png"))
    assert code == 0 and err == "" and len(calls) == 1 and calls[0]["keep_trajectories"] is True
    with_plot = json.loads(out)
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0 and len(calls) == 2 and calls[1]["keep_trajectories"] is False
    without = json.loads(out)
    for d in (with_plot, without):
        d.pop("wall_time_s")
    assert with_plot == without
    assert (tmp_path / "path.png").read_bytes().startswith(b"\x89PNG")
