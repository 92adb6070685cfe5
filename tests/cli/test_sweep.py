"""``ccgame sweep`` and ``ccgame plot surface``."""

from __future__ import annotations

import json
import re

import pytest

from nash.sweeps import read_rows
from tests.helpers import SCALAR, one_error_line, run_cli


def test_sweep_then_plot_surface(capsys, tmp_path):
    out = tmp_path / "s.csv"
    code, text, _ = run_cli(
        capsys,
        "sweep",
        str(SCALAR),
        "--param",
        "lambda11=20:30:3",
        "--param",
        "lambda22=10:20:3",
        "--out",
        str(out),
        "--workers",
        "0",
        "--quiet",
    )
    assert code == 0, text
    assert "9 points" in text and "9 with a certified equilibrium" in text and str(out) in text
    names, rows = read_rows(out)
    assert names == ["lambda11", "lambda22"] and len(rows) == 9 and all(r["certified"] for r in rows)
    for style in ("surface", "heatmap"):
        png = tmp_path / f"{style}.png"
        code, text, _ = run_cli(capsys, "plot", "surface", str(out), "--out", str(png), "--style", style)
        assert code == 0 and png.stat().st_size > 10_000, text
    code, text, _ = run_cli(
        capsys,
        "sweep",
        str(SCALAR),
        "--param",
        "lambda11=20:30:3",
        "--param",
        "lambda22=10:20:3",
        "--out",
        str(out),
        "--resume",
        "--json",
        "--quiet",
    )
    d = json.loads(text)
    assert code == 0 and d["n_skipped"] == 9 and d["n_computed"] == 0 and d["complete"]


def test_one_swept_parameter_draws_curves(capsys, tmp_path):
    out = tmp_path / "s.csv"
    assert (
        run_cli(
            capsys,
            "sweep",
            str(SCALAR),
            "--param",
            "h=0.005,0.01,0.02",
            "--out",
            str(out),
            "--workers",
            "0",
            "--quiet",
        )[0]
        == 0
    )
    code, _, _ = run_cli(capsys, "plot", "surface", str(out), "--out", str(tmp_path / "c.png"))
    assert code == 0 and (tmp_path / "c.png").stat().st_size > 10_000


def test_a_point_with_an_invalid_game_exits_1_with_the_row_recorded(capsys, tmp_path):
    out = tmp_path / "s.csv"
    code, text, _ = run_cli(
        capsys,
        "sweep",
        str(SCALAR),
        "--param",
        "lambda22=-1,15",
        "--out",
        str(out),
        "--workers",
        "0",
        "--quiet",
    )
    assert code == 1 and "1 failed" in text
    rows = {r["index"]: r for r in read_rows(out)[1]}
    assert "lambda22 must be > 0" in rows[0]["error"] and rows[1]["certified"]


@pytest.mark.parametrize(
    "args, match",
    [
        (
            ["--param", "lamda11=1:2:2"],
            "unknown parameter 'lamda11'; valid parameters are lambda11, lambda12",
        ),
        (["--param", "lambda11=5:45"], "expected start:stop:count"),
        (["--param", "lambda11=5:45:0"], "count in start:stop:count must be an integer >= 1"),
        (["--param", "A[2,0]=1,2"], r"A is 1x1, so the entry \[2,0\] does not exist"),
        (
            ["--param", "lambda11=1,2", "--workers", "2", "--scheduler", "tcp://x:1"],
            "not allowed with argument",
        ),
        (["--param", "lambda11=1,2", "--workers", "-2"], "--workers must be an integer >= 0"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, args, match):
    code, _, err = run_cli(capsys, "sweep", str(SCALAR), *args, "--out", str(tmp_path / "s.csv"), "--quiet")
    assert code == 2
    assert re.search(match, one_error_line(err))


def test_resume_of_another_sweep_and_an_existing_file_are_refused(capsys, tmp_path):
    out = tmp_path / "s.csv"
    base = ["sweep", str(SCALAR), "--out", str(out), "--workers", "0", "--quiet"]
    assert run_cli(capsys, *base, "--param", "lambda11=20,25")[0] == 0
    code, _, err = run_cli(capsys, *base, "--param", "lambda11=20,25")
    assert code == 2 and "exists; pass --resume" in one_error_line(err)
    code, _, err = run_cli(capsys, *base, "--param", "lambda22=20,25", "--resume")
    assert (
        code == 2
        and "is from a different sweep: it sweeps lambda11 there, lambda22 here" in one_error_line(err)
    )
    assert run_cli(capsys, *base, "--param", "lambda22=20,25", "--overwrite")[0] == 0


def test_an_unreachable_scheduler_is_one_line_within_the_timeout(capsys, tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("nash.sweeps.execution.CONNECT_TIMEOUT_S", 1.0)
    code, _, err = run_cli(
        capsys,
        "sweep",
        str(SCALAR),
        "--param",
        "lambda11=20,25",
        "--out",
        str(tmp_path / "s.csv"),
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--quiet",
    )
    assert code == 2 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 1 s" in one_error_line(
        err
    )
    assert not (tmp_path / "s.csv").exists()


def test_plot_surface_of_a_file_that_is_not_a_sweep(capsys, tmp_path):
    code, _, err = run_cli(capsys, "plot", "surface", str(SCALAR), "--out", str(tmp_path / "x.png"))
    assert code == 2 and "not a CSV written by ccgame sweep" in one_error_line(err)
    code, _, err = run_cli(
        capsys, "plot", "surface", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "x.png")
    )
    assert code == 2 and "cannot read" in one_error_line(err)
