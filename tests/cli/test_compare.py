"""``ccgame compare``: JSON, table, CSV and plot files; exit 1 without a certified reference."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from model import Game
from tests.helpers import SCALAR, one_error_line, run_cli, scalar_kwargs, write_game
from tests.reference import reference_equilibrium

QUICK = ("--methods", "mcp,scipy-br", "--backends", "exact", "--repeat", "1")
#: Agreement of the rows with the independent reference equilibrium.
AGREE_ATOL = 1e-6


def test_cli_json_has_the_documented_keys(capsys, scalar_game):
    code, out, _ = run_cli(capsys, "compare", SCALAR, *QUICK, "--json")
    d = json.loads(out)
    assert code == 0
    assert {"reference", "machine", "repeat", "timing", "gains", "rows"} <= set(d)
    assert d["reference"]["certified"] is True and d["reference"]["method"] == "mcp"
    assert [(r["method"], r["sigma"]) for r in d["rows"]] == [("mcp", "exact"), ("scipy-br", "exact")]
    keys = {"method", "sigma", "truncation", "p", "q", "error", "deviation_gain", "wall_time_s", "success"}
    want = reference_equilibrium(scalar_game)
    for r in d["rows"]:
        assert keys <= set(r)
        assert r["success"] is True
        np.testing.assert_allclose([r["p"], r["q"]], want, atol=AGREE_ATOL)


def test_cli_table_and_files(capsys, tmp_path, scalar_game):
    csv_path, plot_path = tmp_path / "rows.csv", tmp_path / "accuracy.png"
    code, out, err = run_cli(
        capsys, "compare", SCALAR, *QUICK, "--csv", str(csv_path), "--plot", str(plot_path)
    )
    assert code == 0 and err == ""
    assert "reference: mcp on exact Sigma, certified" in out and "scipy-br" in out
    assert f"CSV written to {csv_path}" in out and f"plot written to {plot_path}" in out
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["method"] for r in rows] == ["mcp", "scipy-br"]
    want = reference_equilibrium(scalar_game)
    for r in rows:
        np.testing.assert_allclose([float(r["p"]), float(r["q"])], want, atol=AGREE_ATOL)
    assert plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_without_certified_reference_exits_1(capsys, tmp_path):
    """Costs per unit time: no equilibrium, so no certified reference to measure against."""
    path = write_game(tmp_path, Game(**scalar_kwargs(cost_per="time")))
    code, out, err = run_cli(
        capsys, "compare", path, "--methods", "mcp", "--backends", "exact", "--repeat", "1"
    )
    assert code == 1 and err == ""
    assert "reference: mcp on exact Sigma, NOT certified" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--methods", "mcp,simplex"], r"unknown method\(s\) \['simplex'\]: methods must be among \['mcp'"),
        (["--repeat", "0"], "--repeat must be an integer >= 1, got 0"),
        (["--backends", "dense"], "sigma must be one of"),
        (["--csv", "/nonexistent_dir/rows.csv"], "cannot write the CSV file '/nonexistent_dir/rows.csv'"),
        (["--plot", "/nonexistent_dir/p.png"], "cannot write the plot file '/nonexistent_dir/p.png'"),
        (["--plot", "out.xyz"], r"unsupported format '\.xyz'"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    code, out, err = run_cli(capsys, "compare", SCALAR, *argv)
    assert code == 2 and re.search(message, one_error_line(err)), err
    assert out == ""
