"""Figures: the comparison plot on an Agg canvas, the rows it leaves out, and output errors."""

from __future__ import annotations

import math
import sys

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from nash.compare import compare
from nash.output import OutputError, check_output_path
from nash.plot import ERROR_FLOOR, draw_comparison, plot_comparison


@pytest.fixture(scope="module")
def small(scalar_game):
    """mcp and scipy-br on the exact backend, plus NashOpt's row skipped (no point, no time)."""
    mp = pytest.MonkeyPatch()
    mp.setitem(sys.modules, "nashopt", None)
    try:
        return compare(scalar_game, repeat=1, methods=["mcp", "scipy-br", "nashopt"], backends=["exact"],
                       game_name="examples/scalar.toml")
    finally:
        mp.undo()


def test_draw_comparison_marks_every_row_with_a_point_and_lists_the_others(small):
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    left_out = draw_comparison(small, ax)
    assert left_out == ["nashopt (exact)"]
    drawn = [r for r in small.rows if math.isfinite(r.error)]
    assert len(ax.collections) == len(drawn) == 2
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert "scalar.toml" in ax.get_title()
    # An error below the floor (the reference's own row can be exactly 0) is drawn at the floor.
    ys = [c.get_offsets()[0][1] for c in ax.collections]
    assert min(ys) >= ERROR_FLOOR


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_plot_comparison_writes_the_format_of_the_suffix(small, tmp_path, suffix, magic):
    path = plot_comparison(small, tmp_path / f"plot{suffix}")
    assert path.read_bytes()[: len(magic)] == magic


def test_unwritable_plot_paths_raise_output_error(small, tmp_path):
    with pytest.raises(OutputError, match="it is a directory"):
        plot_comparison(small, tmp_path)
    with pytest.raises(OutputError, match=r"unsupported format '\.xyz'"):
        plot_comparison(small, tmp_path / "plot.xyz")
    missing = tmp_path / "no_such_dir" / "p.png"
    with pytest.raises(OutputError, match="cannot write the plot file .*does not exist"):
        plot_comparison(small, missing)


def test_output_path_under_a_file_is_not_a_directory(tmp_path):
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(OutputError, match="is not a directory"):
        check_output_path(tmp_path / "a_file" / "rows.csv", "CSV file")
    assert check_output_path(tmp_path / "rows.csv", "CSV file") == tmp_path / "rows.csv"


def test_the_analyses_draw_nothing_and_plot_reexports_every_figure():
    """nash.analysis comes before nash.plot: it imports neither matplotlib nor nash.plot (checked in the source
    and in a fresh interpreter), and ``from nash.plot import X`` finds every figure function of its submodules."""
    import ast
    import subprocess
    from pathlib import Path

    import nash.analysis
    import nash.plot

    root = Path(nash.analysis.__file__).parent
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [("." * node.level) + (node.module or "")] if isinstance(node, ast.ImportFrom) else [])
            for n in names:
                assert not n.startswith("matplotlib") and "plot" not in n, f"{path.name} imports {n}"
    code = ("import sys, nash.analysis; bad = [m for m in sys.modules if m.startswith(('matplotlib', 'nash.plot'))]; "
            "print(bad); sys.exit(1 if bad else 0)")
    run = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    for sub in ("base", "comparison", "paper", "surface", "analysis"):
        module = __import__(f"nash.plot.{sub}", fromlist=["__all__"])
        for name in module.__all__:
            assert getattr(nash.plot, name) is getattr(module, name), f"nash.plot.{name}"
