"""``ccgame plot``: each of the paper's figures renders headless to a non-empty PNG; ``--json`` is the
result computed (checked against the reference) and the file written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers import EXAMPLES, PURSUIT_EVASION, SCALAR, one_error_line, run_cli
from tests.reference import reference, reference_equilibrium

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "figure, extra",
    [
        ("br", ["--points", "11"]),
        ("landscape", ["--points", "21"]),
        ("trajectories", ["--horizon", "5"]),
    ],
)
@pytest.mark.parametrize("game", [SCALAR, PURSUIT_EVASION])
def test_each_figure_is_a_nonempty_png(capsys, tmp_path, figure, extra, game):
    out = tmp_path / f"{figure}.png"
    code, stdout, err = run_cli(capsys, "plot", figure, game, "--out", str(out), *extra)
    assert code == 0 and err == "" and "written to" in stdout
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 5_000


def test_unknown_figure_and_bad_output_are_one_line_errors(capsys, tmp_path):
    code, _, err = run_cli(capsys, "plot", "contour", SCALAR, "--out", str(tmp_path / "x.png"))
    assert code == 2 and "invalid choice: 'contour'" in one_error_line(err)
    code, _, err = run_cli(capsys, "plot", "br", SCALAR, "--out", str(tmp_path / "nodir" / "x.png"))
    assert code == 2 and "cannot write the plot file" in one_error_line(err)


#: The keys of each figure's --json besides "out" (README, ccgame plot --help).
JSON_KEYS = {
    "br": {"player1", "player2", "equilibria", "edge"},
    "landscape": {"p", "q", "J1", "J2", "rho", "admissible", "equilibria"},
    "trajectories": {
        "p",
        "q",
        "J1",
        "J2",
        "J1_mc",
        "J2_mc",
        "J1_ci",
        "J2_ci",
        "rate1",
        "rate2",
        "Sigma_mc",
        "Sigma",
    },
}


@pytest.mark.parametrize(
    "figure, extra",
    [
        ("br", ["--points", "6"]),
        ("landscape", ["--points", "11"]),
        ("trajectories", ["--horizon", "2"]),
    ],
)
def test_json_is_the_computed_result_and_the_file_written(capsys, tmp_path, scalar_game, figure, extra):
    out = tmp_path / f"{figure}.png"
    code, stdout, err = run_cli(capsys, "plot", figure, SCALAR, "--out", str(out), "--json", *extra)
    assert code == 0 and err == ""
    d = json.loads(stdout)
    assert JSON_KEYS[figure] <= set(d) and d["out"] == str(out) and out.read_bytes().startswith(PNG_MAGIC)
    ref = reference(scalar_game)
    if figure == "br":
        # Each curve's points are best responses by the reference's brute force; the equilibrium is where they cross.
        for key, player in (("player1", 1), ("player2", 2)):
            c = d[key]
            for y, x, kind in zip(c["against"], c["x"], c["kind"]):
                if kind == "exists" and y < 1:
                    assert x == pytest.approx(ref.best_response(player, y).x, abs=1e-8)
        (eq,) = d["equilibria"]
        np.testing.assert_allclose([eq["p"], eq["q"]], reference_equilibrium(scalar_game), atol=1e-8)
    elif figure == "landscape":
        i, j = 3, 5
        np.testing.assert_allclose([d["J1"][i][j], d["J2"][i][j]], ref.costs(d["p"][i], d["q"][j]), rtol=1e-9)
        assert d["admissible"][-1][0] is False and d["J1"][-1][0] is None
    else:
        np.testing.assert_allclose([d["p"], d["q"]], reference_equilibrium(scalar_game), atol=1e-8)
        assert d["paths"] == 1 and d["burn_in"] == 0.0


def test_surface_json_has_the_sweep_grid(capsys, tmp_path, scalar_game):
    from nash.sweeps import sweep

    csv = tmp_path / "s.csv"
    res = sweep(scalar_game, {"lambda11": "20:30:3"}, csv, workers=0, progress=False)
    out = tmp_path / "s.png"
    code, stdout, err = run_cli(capsys, "plot", "surface", str(csv), "--out", str(out), "--json")
    d = json.loads(stdout)
    assert code == 0 and err == "" and d["out"] == str(out) and d["names"] == ["lambda11"]
    assert d["axes"] == [[20.0, 25.0, 30.0]] and len(d["p"]) == 3 and res.all_certified
    for lam, p, q in zip(d["axes"][0], d["p"], d["q"]):
        np.testing.assert_allclose(
            [p, q], reference_equilibrium(scalar_game.replace(lambda11=lam)), atol=1e-8
        )


def test_a_bad_style_is_refused_before_the_file_is_read(capsys, tmp_path):
    code, _, err = run_cli(
        capsys,
        "plot",
        "surface",
        str(tmp_path / "missing.csv"),
        "--out",
        str(tmp_path / "x.png"),
        "--style",
        "contour",
    )
    assert code == 2 and "--style must be one of" in one_error_line(err)


@pytest.mark.parametrize(
    "figure, option",
    [
        ("br", ["--style", "heatmap"]),
        ("br", ["--horizon", "10"]),
        ("landscape", ["--p", "0.3", "--q", "0.4"]),
        ("landscape", ["--seed", "9"]),
        ("trajectories", ["--points", "11"]),
        ("surface", ["--horizon", "10"]),
    ],
)
def test_an_option_of_another_figure_is_refused_in_one_line(capsys, tmp_path, figure, option):
    code, out, err = run_cli(capsys, "plot", figure, SCALAR, "--out", str(tmp_path / "x.png"), *option)
    assert code == 2 and out == "" and "unrecognized arguments" in one_error_line(err)
    assert not (tmp_path / "x.png").exists()


def test_trajectories_of_a_game_without_an_equilibrium_have_no_answer(capsys, tmp_path):
    """Exit 1 with the reason on stdout (as ccgame simulate), not an input error; --json says it too."""
    game = str(EXAMPLES / "no_equilibrium.toml")
    code, out, err = run_cli(capsys, "plot", "trajectories", game, "--out", str(tmp_path / "t.png"))
    assert code == 1 and err == "" and "nothing to draw at: no equilibrium found" in out
    code, out, _ = run_cli(capsys, "plot", "trajectories", game, "--out", str(tmp_path / "t.png"), "--json")
    d = json.loads(out)
    assert code == 1 and d["answered"] is False and "give --p and --q" in d["message"]
    assert not (tmp_path / "t.png").exists()


def test_the_trajectory_horizon_takes_seconds_as_a_real_number(capsys, tmp_path):
    out = tmp_path / "t.png"
    code, stdout, _ = run_cli(
        capsys,
        "plot",
        "trajectories",
        SCALAR,
        "--out",
        str(out),
        "--horizon",
        "2.5",
        "--p",
        "0.4",
        "--q",
        "0.5",
        "--json",
    )
    assert code == 0 and json.loads(stdout)["horizon"] == 2.5 and out.exists()


def test_the_tradeoff_figure_and_its_json(capsys, tmp_path):
    out = tmp_path / "tradeoff.png"
    code, stdout, _ = run_cli(
        capsys, "plot", "tradeoff", SCALAR, "--out", str(out), "--points", "11", "--max-period", "4", "--json"
    )
    d = json.loads(stdout)
    assert code == 0 and out.read_bytes().startswith(PNG_MAGIC)
    assert [p["player"] for p in d["players"]] == [1, 2] and d["max_periods"] == [4, 4]
    assert all(p["prefers"] in ("bernoulli", "periodic") for p in d["players"])
    assert d["players"][0]["periodic"]["period"] == [1, 2, 3, 4]


def test_the_tradeoff_of_a_game_without_an_equilibrium_has_no_answer(capsys, tmp_path):
    """No Bernoulli equilibrium to hold the other player at: exit 1 with the reason, no file."""
    game = str(EXAMPLES / "no_equilibrium.toml")
    code, out, err = run_cli(capsys, "plot", "tradeoff", game, "--out", str(tmp_path / "t.png"))
    assert code == 1 and err == "" and "nothing to hold the other player at: no equilibrium found" in out
    assert not (tmp_path / "t.png").exists()
