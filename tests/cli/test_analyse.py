"""``ccgame analyse efficiency|no-equilibrium``: JSON keys, exit statuses, figures, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers import EXAMPLES, SCALAR, one_error_line, run_cli
from tests.reference import reference

NO_EQ = str(EXAMPLES / "no_equilibrium.toml")


def test_efficiency_json_has_the_documented_keys_and_reference_costs(capsys, scalar_game):
    code, out, err = run_cli(
        capsys, "analyse", "efficiency", SCALAR, "--json", "--frontier", "5", "--grid", "41"
    )
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["dominated"] is True and d["gain1"] >= 0 and d["gain2"] >= 0
    for key in ("dominating", "bargaining"):
        t = d[key]
        assert {"p", "q", "J1", "J2"} <= set(t)
        np.testing.assert_allclose(
            [t["J1"], t["J2"]], reference(scalar_game).costs(t["p"], t["q"]), rtol=1e-8
        )
    assert len(d["frontier"]) >= 3 and {"p", "q", "J1", "J2"} <= set(d["frontier"][0])


def test_efficiency_text_and_figure_with_a_sweep(capsys, tmp_path):
    fig = tmp_path / "eff.png"
    code, out, _ = run_cli(
        capsys,
        "analyse",
        "efficiency",
        SCALAR,
        "--frontier",
        "5",
        "--grid",
        "41",
        "--sweep",
        "0.5,2",
        "--plot",
        str(fig),
    )
    assert code == 0 and "DOMINATED" in out and "overpayment ratio" in out and "factor" in out
    assert fig.stat().st_size > 10_000


def test_efficiency_of_a_game_without_equilibrium_exits_1(capsys):
    code, out, err = run_cli(capsys, "analyse", "efficiency", NO_EQ)
    assert code == 1 and err == "" and "NO CERTIFIED EQUILIBRIUM" in out


def test_no_equilibrium_text_json_and_figure(capsys, tmp_path):
    fig = tmp_path / "noeq.png"
    code, out, _ = run_cli(
        capsys,
        "analyse",
        "no-equilibrium",
        NO_EQ,
        "--points",
        "21",
        "--mixed-grids",
        "11",
        "--plot",
        str(fig),
    )
    assert code == 0 and "NO PURE EQUILIBRIUM" in out and "JUMPS" in out and "UNBOUNDED" in out
    assert "epsilon" in out and "nan" not in out.lower() and fig.stat().st_size > 10_000
    code, out, _ = run_cli(
        capsys, "analyse", "no-equilibrium", NO_EQ, "--points", "21", "--mixed-grids", "11", "--json"
    )
    d = json.loads(out)
    assert code == 0 and d["has_equilibrium"] is False and d["unbounded"] == [2]
    assert d["epsilon_equilibrium"]["epsilon"] > 0 and d["mixed"][0]["support_q"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["analyse", "efficiency", SCALAR, "--p", "0.4", "--q", "0.5"], "is not a certified equilibrium"),
        (["analyse", "efficiency", SCALAR, "--p", "0.4"], "--p and --q go together"),
        (["analyse", "efficiency", SCALAR, "--grid", "100000"], "grid must be at most 501"),
        (["analyse", "no-equilibrium", NO_EQ, "--mixed-grids", "5000"], "mixed grid must be at most 301"),
        (
            ["analyse", "no-equilibrium", NO_EQ, "--mixed-grids", "a,b"],
            "--mixed-grids must be comma-separated",
        ),
        (["analyse", "efficiency", SCALAR, "--sweep", "0,1"], "factor must be a positive number"),
        (["analyse", "pareto", SCALAR], "analysis must be one of"),
        (["analyse", "efficiency", SCALAR, "--plot", "/nonexistent/dir/x.png"], "cannot write the plot file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and message in one_error_line(err)


@pytest.mark.parametrize(
    "argv, limit",
    [
        (
            ["analyse", "efficiency", SCALAR, "--grid", "502"],
            "grid must be at most 501 points per axis (the fixed limit",
        ),
        (
            ["analyse", "no-equilibrium", NO_EQ, "--mixed-grids", "302"],
            ("mixed grid must be at most 301 points per axis (the fixed limit"),
        ),
        (
            ["analyse", "no-equilibrium", NO_EQ, "--points", "1002"],
            ("points must be at most 1001 points per axis (the fixed limit"),
        ),
    ],
)
def test_a_grid_over_its_cap_is_refused_for_the_cap_not_for_memory(capsys, argv, limit):
    """502 needs no more memory than 501 does: the message states the fixed limit, not a memory estimate."""
    code, _, err = run_cli(capsys, *argv)
    line = one_error_line(err)
    assert code == 2 and limit in line and "GB" not in line and "memory" not in line
