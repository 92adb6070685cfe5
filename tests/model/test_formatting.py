"""Text of matrices (aligned columns, large ones summarised) and of a Σ∞ backend's name."""

from __future__ import annotations

import re

import numpy as np
import pytest

from model.formatting import EDGE_ITEMS, SUMMARY_THRESHOLD, backend_label, format_matrix
from tests.helpers import formation_game, run_cli

#: Printed entries keep 8 significant digits.
PRINT_RTOL = 1e-7


def _cells(text: str) -> list[list[re.Match]]:
    """The whitespace-separated cells of every line, with their positions."""
    return [list(re.finditer(r"\S+", line)) for line in text.splitlines()]


def _point(cell: re.Match) -> int:
    """Column of the end of a cell's integer part (its decimal point, exponent or last digit)."""
    token = cell.group()
    cut = next((k for k, ch in enumerate(token) if ch in ".e"), len(token))
    return cell.start() + cut


def test_columns_are_aligned_on_the_decimal_point_and_the_entries_read_back():
    M = np.array([[1.5, -20.0, 3e-9, 7.0], [-0.25, 3.0, -1234.5678, 0.0], [100.0, -0.001, 2.0, -5e7]])
    text = format_matrix(M, indent="  ")
    rows = _cells(text)
    assert len(rows) == 3 and all(len(r) == 4 for r in rows)
    for j in range(4):
        assert len({_point(r[j]) for r in rows}) == 1, f"column {j} is not aligned:\n{text}"
    np.testing.assert_allclose([[float(c.group()) for c in r] for r in rows], M, rtol=PRINT_RTOL)
    assert all(line.startswith("  ") for line in text.splitlines())


def test_a_scalar_is_one_row():
    assert format_matrix(np.float64(7.1231056), indent="") == "7.1231056"


@pytest.mark.parametrize("shape", [(120, 120), (20, 5), (5, 40)])
def test_a_large_matrix_shows_its_corners_and_its_shape(shape):
    rows, cols = shape
    M = np.arange(rows * cols, dtype=float).reshape(shape) - 0.5 * rows * cols
    lines = format_matrix(M, indent="").splitlines()
    shown_rows = rows if rows <= SUMMARY_THRESHOLD else 2 * EDGE_ITEMS + 1
    assert len(lines) == shown_rows + 1
    assert lines[-1].startswith(f"({rows} x {cols}") and "--json" in lines[-1]
    first = [c.group() for c in _cells(lines[0])[0]]
    if cols > SUMMARY_THRESHOLD:
        assert first[EDGE_ITEMS] == "..."
        np.testing.assert_allclose([float(v) for v in first[:EDGE_ITEMS]], M[0, :EDGE_ITEMS], rtol=PRINT_RTOL)
        np.testing.assert_allclose(
            [float(v) for v in first[-EDGE_ITEMS:]], M[0, -EDGE_ITEMS:], rtol=PRINT_RTOL
        )
    if rows > SUMMARY_THRESHOLD:
        assert set(lines[EDGE_ITEMS].split()) == {"..."}
        last = [float(c.group()) for c in _cells(lines[-2])[0] if c.group() != "..."]
        np.testing.assert_allclose(last[:EDGE_ITEMS], M[-1, :EDGE_ITEMS], rtol=PRINT_RTOL)
    assert max(len(line) for line in lines[:-1]) < 200


def test_a_matrix_at_the_threshold_is_printed_whole():
    M = np.eye(SUMMARY_THRESHOLD)
    lines = format_matrix(M).splitlines()
    assert len(lines) == SUMMARY_THRESHOLD and "..." not in format_matrix(M)


def test_check_of_an_n120_game_prints_short_lines(capsys, tmp_path):
    path = tmp_path / "formation_120.toml"
    path.write_text(formation_game(120).to_toml())
    code, out, err = run_cli(capsys, "check", str(path))
    assert code == 0 and err == ""
    assert "(120 x 120" in out and max(len(line) for line in out.splitlines()) < 200


def test_backend_label_names_the_truncation():
    assert backend_label("truncated", 400) == "truncated(t_p=400)"
    assert backend_label("structured", None) == "structured"
