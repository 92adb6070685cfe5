"""``ccgame plot``: each of the paper's figures renders headless to a non-empty PNG."""

from __future__ import annotations

import pytest

from tests.helpers import PURSUIT_EVASION, SCALAR, one_error_line, run_cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("figure, extra", [
    ("br", ["--points", "11"]),
    ("landscape", ["--points", "21"]),
    ("trajectories", ["--horizon", "5"]),
])
@pytest.mark.parametrize("game", [SCALAR, PURSUIT_EVASION])
def test_each_figure_is_a_nonempty_png(capsys, tmp_path, figure, extra, game):
    out = tmp_path / f"{figure}.png"
    code, stdout, err = run_cli(capsys, "plot", figure, game, "--out", str(out), *extra)
    assert code == 0 and err == "" and "written to" in stdout
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 5_000


def test_unknown_figure_and_bad_output_are_one_line_errors(capsys, tmp_path):
    code, _, err = run_cli(capsys, "plot", "contour", SCALAR, "--out", str(tmp_path / "x.png"))
    assert code == 2 and "figure must be one of" in one_error_line(err)
    code, _, err = run_cli(capsys, "plot", "br", SCALAR, "--out", str(tmp_path / "nodir" / "x.png"))
    assert code == 2 and "cannot write the plot file" in one_error_line(err)
