"""Figures: every plot draws the result it is given into the axes it is given and computes nothing;
the results they draw serialise to JSON; the comparison plot, its left-out rows and output errors."""

from __future__ import annotations

import json
import math
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

import model
import nash
from model import OptionError, simulate
from nash import solve
from nash.analysis import (
    cost_landscape,
    design,
    efficiency,
    efficiency_sweep,
    no_equilibrium,
    reachable_rates,
)
from nash.best_response import best_response_curves
from nash.compare import compare_solvers
from nash.output import OutputError, check_output_path
from nash.plot import (
    ERROR_FLOOR,
    new_figure,
    plot_best_responses,
    plot_comparison,
    plot_design,
    plot_efficiency,
    plot_landscape,
    plot_no_equilibrium,
    plot_surface,
    plot_tradeoff,
    plot_trajectories,
    save_figure,
)
from nash.schedules import tradeoff
from nash.sweeps import read_surface, sweep
from tests.helpers import EXAMPLES, ROOT

#: Functions that compute a result; no plot may call one (checked by profiling the plot call).
COMPUTATIONS = frozenset(
    {
        "solve",
        "simulate",
        "best_response",
        "best_response_curve",
        "best_response_curves",
        "cost_grid",
        "cost_landscape",
        "cost_model",
        "spectral_radii",
        "spectral_radius",
        "admissible_grid",
        "admissible_intervals",
        "reachable_rates",
        "read_rows",
        "read_surface",
        "efficiency",
        "efficiency_sweep",
        "no_equilibrium",
        "compare",
        "certify",
        "design",
        "discretize",
        "player_problem",
        "evaluate_policies",
        "solve_schedules",
        "tradeoff",
    }
)
PACKAGE_ROOTS = tuple(str(Path(m.__file__).parent) for m in (model, nash))


@contextmanager
def computations_recorded():
    """Every call of a :data:`COMPUTATIONS` function of the package made inside the block, by name."""
    called: list[str] = []

    def profile(frame, event, arg):
        code = frame.f_code
        if event == "call" and code.co_name in COMPUTATIONS and code.co_filename.startswith(PACKAGE_ROOTS):
            called.append(f"{code.co_name} ({code.co_filename})")

    sys.setprofile(profile)
    try:
        yield called
    finally:
        sys.setprofile(None)


@pytest.fixture(scope="module")
def small(scalar_game):
    """mcp and scipy-br on the exact backend, plus NashOpt's row skipped (no point, no time)."""
    mp = pytest.MonkeyPatch()
    mp.setitem(sys.modules, "nashopt", None)
    try:
        return compare_solvers(
            scalar_game,
            repeat=1,
            methods=["mcp", "scipy-br", "nashopt"],
            backends=["exact"],
            game_name="examples/scalar.toml",
        )
    finally:
        mp.undo()


@pytest.fixture(scope="module")
def results(scalar_game, tmp_path_factory):
    """One small result of every kind a figure draws, computed once."""
    from model import load_game

    tmp = tmp_path_factory.mktemp("surfaces")
    sweep(scalar_game, {"lambda11": "20:30:3"}, tmp / "one.csv", workers=0, overwrite=True, progress=False)
    sweep(
        scalar_game,
        {"lambda11": "20:30:3", "lambda22": "10:20:3"},
        tmp / "two.csv",
        workers=0,
        overwrite=True,
        progress=False,
    )
    res = design(scalar_game, (0.5, 0.5))
    return {
        "curves": best_response_curves(
            scalar_game, 11, equilibria=solve(scalar_game).equilibria, edge_points=31
        ),
        "landscape": cost_landscape(scalar_game, 11),
        "simulation": simulate(
            scalar_game, 0.4, 0.5, horizon=2.0, paths=3, seed=1, keep_trajectories=True, progress=False
        ),
        "efficiency": efficiency(scalar_game, grid=21, frontier_points=5),
        "sweep": efficiency_sweep(scalar_game, (0.5, 2.0), grid=11),
        "no_equilibrium": no_equilibrium(
            load_game(EXAMPLES / "no_equilibrium.toml"), points=11, mixed_grids=(11,)
        ),
        "design": res,
        "reach": reachable_rates(scalar_game, res.free, res.bounds, points=3),
        "surface1": read_surface(tmp / "one.csv"),
        "surface2": read_surface(tmp / "two.csv"),
        "tradeoff": tradeoff(scalar_game, points=11, max_period=4),
    }


#: (name, the plot called on the results and the axes, its panels, their projection).
FIGURES = [
    ("br", lambda r, ax: plot_best_responses(r["curves"], ax=ax), 1, None),
    ("landscape", lambda r, ax: plot_landscape(r["landscape"], ax=ax), 2, None),
    ("trajectories", lambda r, ax: plot_trajectories(r["simulation"], ax=ax, path_index=2), 4, None),
    ("efficiency", lambda r, ax: plot_efficiency(r["efficiency"], ax=ax), 1, None),
    ("efficiency with a sweep", lambda r, ax: plot_efficiency(r["efficiency"], r["sweep"], ax=ax), 2, None),
    ("no-equilibrium", lambda r, ax: plot_no_equilibrium(r["no_equilibrium"], ax=ax), 1, None),
    ("design", lambda r, ax: plot_design(r["design"], r["reach"], ax=ax), 1, None),
    ("surface, one parameter", lambda r, ax: plot_surface(r["surface1"], ax=ax), 1, None),
    ("surface, two", lambda r, ax: plot_surface(r["surface2"], ax=ax), 2, "3d"),
    ("heat map, two", lambda r, ax: plot_surface(r["surface2"], ax=ax, style="heatmap"), 2, None),
    ("tradeoff", lambda r, ax: plot_tradeoff(r["tradeoff"], ax=ax), 2, None),
]


def _drawn(ax) -> int:
    return len(ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.images)


@pytest.mark.parametrize("name, draw, panels, projection", FIGURES, ids=[f[0] for f in FIGURES])
def test_each_plot_draws_its_result_into_the_given_axes_and_computes_nothing(
    results, name, draw, panels, projection
):
    fig = new_figure(8.0, 6.0)
    axes = [fig.add_subplot(1, panels, k + 1, projection=projection) for k in range(panels)]
    with computations_recorded() as called:
        out = draw(results, axes[0] if panels == 1 else axes)
    assert called == [], called
    assert out is fig
    assert all(_drawn(ax) > 0 for ax in axes), [_drawn(ax) for ax in axes]


@pytest.mark.parametrize("name, draw, panels, projection", FIGURES, ids=[f[0] for f in FIGURES])
def test_without_axes_each_plot_makes_its_own_figure_and_computes_nothing(
    results, name, draw, panels, projection
):
    with computations_recorded() as called:
        fig = draw(results, None)
    assert called == [], called
    # Colour bars and twin axes are axes of the figure too: at least the panels are there, all drawn.
    panels_drawn = [ax for ax in fig.axes if _drawn(ax) > 0]
    assert len(panels_drawn) >= panels


def test_a_figure_given_the_wrong_axes_says_what_it_needs(results):
    fig = new_figure(6.0, 4.0)
    one = fig.add_subplot()
    with pytest.raises(OptionError, match="ax must be 2 matplotlib Axes"):
        plot_landscape(results["landscape"], ax=one)
    with pytest.raises(OptionError, match="ax must be one matplotlib Axes"):
        plot_best_responses(results["curves"], ax=[one, one])
    flat = [fig.add_subplot(1, 2, k + 1) for k in range(2)]
    with pytest.raises(OptionError, match="projection='3d'"):
        plot_surface(results["surface2"], ax=flat)
    with pytest.raises(OptionError, match="path_index must be an integer in \\[0, 2\\]"):
        plot_trajectories(results["simulation"], path_index=3)


def test_trajectories_need_a_result_that_kept_them(scalar_game):
    r = simulate(scalar_game, 0.4, 0.5, horizon=1.0, paths=2, progress=False)
    with pytest.raises(OptionError, match="keep_trajectories=True"):
        plot_trajectories(r)


@pytest.mark.parametrize(
    "key",
    [
        "curves",
        "landscape",
        "reach",
        "surface1",
        "surface2",
        "simulation",
        "efficiency",
        "no_equilibrium",
        "design",
    ],
)
def test_the_results_figures_draw_round_trip_through_json(results, key):
    d = results[key].to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert results[key].format()


def test_the_drawn_data_are_the_results(results):
    """What the best-response figure draws is the curves of the result, point for point."""
    c = results["curves"]
    ax = plot_best_responses(c).axes[0]
    exists = np.array(c.player1.kind) == "exists"
    x, y = ax.lines[0].get_data()
    np.testing.assert_array_equal(np.asarray(y), c.player1.against)
    np.testing.assert_array_equal(np.asarray(x)[exists], c.player1.x[exists])
    assert np.isnan(np.asarray(x)[~exists]).all()
    gold = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert [(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in gold] == [(p, q) for p, q, _, _ in c.equilibria]


def test_plot_comparison_marks_every_row_with_a_point_and_lists_the_others(small):
    fig = new_figure(6.0, 4.0)
    ax = fig.add_subplot()
    assert plot_comparison(small, ax=ax) is fig
    drawn = [r for r in small.rows if math.isfinite(r.error)]
    assert len(ax.collections) == len(drawn) == 2
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert "scalar.toml" in ax.get_title()
    assert any("not shown (no point or no time): nashopt (exact)" in t.get_text() for t in ax.texts)
    # An error below the floor (the reference's own row can be exactly 0) is drawn at the floor.
    ys = [c.get_offsets()[0][1] for c in ax.collections]
    assert min(ys) >= ERROR_FLOOR


@pytest.mark.parametrize(
    "suffix, magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".svg", b"<?xml"), (".pdf", b"%PDF")]
)
def test_save_figure_writes_the_format_of_the_suffix(small, tmp_path, suffix, magic):
    path = save_figure(plot_comparison(small), tmp_path / f"plot{suffix}")
    assert path.read_bytes()[: len(magic)] == magic


def test_unwritable_plot_paths_raise_output_error(small, tmp_path):
    fig = plot_comparison(small)
    with pytest.raises(OutputError, match="it is a directory"):
        save_figure(fig, tmp_path)
    with pytest.raises(OutputError, match=r"unsupported format '\.xyz'"):
        save_figure(fig, tmp_path / "plot.xyz")
    missing = tmp_path / "no_such_dir" / "p.png"
    with pytest.raises(OutputError, match="cannot write the plot file .*does not exist"):
        save_figure(fig, missing)


def test_output_path_under_a_file_is_not_a_directory(tmp_path):
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(OutputError, match="is not a directory"):
        check_output_path(tmp_path / "a_file" / "rows.csv", "CSV file")
    assert check_output_path(tmp_path / "rows.csv", "CSV file") == tmp_path / "rows.csv"


def test_what_figures_draw_is_computed_without_matplotlib_and_plot_reexports_every_figure():
    """The computations come before nash.plot: nash.analysis, nash.best_response and nash.sweeps import neither
    matplotlib nor nash.plot (checked in the source and in a fresh interpreter), and ``from nash.plot import X``
    finds every figure function of its submodules."""
    import ast
    import subprocess

    import nash.plot

    for package in ("analysis", "analysis/results", "best_response", "sweeps"):
        for path in (ROOT / "nash" / package).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [("." * node.level) + (node.module or "")]
                    if isinstance(node, ast.ImportFrom)
                    else []
                )
                for n in names:
                    assert not n.startswith("matplotlib") and "plot" not in n, f"{path.name} imports {n}"
    code = (
        "import sys, nash.analysis, nash.best_response, nash.sweeps; "
        "bad = [m for m in sys.modules if m.startswith(('matplotlib', 'nash.plot'))]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stdout + run.stderr
    for sub in ("base", "comparison", "paper", "surface", "analysis"):
        module = __import__(f"nash.plot.{sub}", fromlist=["__all__"])
        for name in module.__all__:
            assert getattr(nash.plot, name) is getattr(module, name), f"nash.plot.{name}"


def test_the_comparison_legend_names_each_backend_as_results_print_it(scalar_game):
    """One legend entry per backend, each its label as results print it (no sliced strings)."""
    res = compare_solvers(
        scalar_game, repeat=1, methods=["mcp"], backends=["exact", "exact-symbolic", "truncated:25"]
    )
    fig = plot_comparison(res)
    labels = {t.get_text() for t in fig.axes[0].get_legend().get_texts()}
    assert {"exact", "exact-symbolic", "truncated(t_p=25)"} <= labels
    points = {t.get_text() for t in fig.axes[0].texts}
    assert {"mcp/e", "mcp/es", "mcp/t25"} <= points
