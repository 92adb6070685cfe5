"""Solver comparison on the paper's two examples.

Every equilibrium method of the package (``mcp``, ``mcp-newton``,
``iterative``, ``exhaustive``, ``pgd``), scipy's bounded scalar minimiser
driving best-response iteration (``scipy-br``) and, when the ``peers`` extra
is installed, NashOpt (``nashopt``) are run on every Σ∞ backend (exact, and
the truncated series with ``t_p`` = 25, 100, 400).  Each row is measured
against the certified equilibrium of ``solve(game, "mcp", "exact")``: its
distance to it, the players' largest deviation gain on its own backend and on
the exact one, and the median time of the method itself.

The pursuit–evasion game is ``examples/pursuit_evasion.toml``, whose noise
``G = 4 I`` and transmission costs are assumptions (the paper does not give
them; see that file).  Its equilibrium lies where ``ρ`` is close to 1, so the
truncated series converges slowly there: at ``t_p = 25`` every method finds
the equilibrium of the truncated game, a few 1e-3 away from the true one.

Run with ``python examples/compare_solvers.py [PLOT] [--quick] [--json FILE]``;
the plot (both games side by side, error against time on log axes) goes to
``PLOT``, by default ``out/compare_solvers.png``.  ``--quick`` times one repeat
on the exact and ``t_p = 25`` backends only.  ``--json FILE`` also writes both
tables, with their note column and the notes, as a stamped data record
(machine and date), the one the documentation's "Solvers and certificates"
page renders (``docs/data/compare_solvers.json``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from model import load_game
from nash.compare import DEFAULT_REPEAT, compare_solvers
from nash.output import check_output_path
from nash.plot import plot_comparison, save_figure

HERE = Path(__file__).resolve().parent
GAMES = ("scalar.toml", "pursuit_evasion.toml")
DEFAULT_PLOT = HERE.parent / "out" / "compare_solvers.png"
QUICK_BACKENDS = ("exact", "truncated:25")
COLUMNS = (
    "method",
    "Sigma",
    "p",
    "q",
    "error",
    "gain",
    "gain (exact)",
    "time (s)",
    "setup (s)",
    "nit",
    "nfev",
    "ngev",
    "certified (on its own Sigma)",
    "note",
)
#: What the "certified" column means, under every table.
CERTIFIED_NOTE = (
    "certified: the point's certificate (nash.certify) on the row's own Sigma backend; a truncated:25 "
    "row is certified for the truncated game, not the exact one ('gain (exact)' is its gain there)"
)


def _e(x) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1e}"


def table_rows(res) -> list[list[str]]:
    """The cells of one comparison's table (see :data:`COLUMNS`); the notes are :func:`table_notes`."""
    out = []
    marks, _ = res.note_marks()
    for r, mark in zip(res.rows, marks):
        out.append(
            [
                r.method,
                r.backend,
                "—" if math.isnan(r.p) else f"{r.p:.10f}",
                "—" if math.isnan(r.q) else f"{r.q:.10f}",
                _e(r.error),
                _e(r.deviation_gain),
                _e(r.deviation_gain_exact),
                _e(r.wall_time_s),
                _e(r.setup_time_s),
                "—" if r.nit is None else str(r.nit),
                "—" if r.nfev is None else str(r.nfev),
                "—" if r.ngev is None else str(r.ngev),
                "yes" if r.certified else "no",
                mark,
            ]
        )
    return out


def table_notes(res) -> list[str]:
    """What the note column's marks refer to (``"[1] approximate by construction ..."``), and what
    "certified" means: on the row's own backend (a truncated row is certified for the truncated game)."""
    _, notes = res.note_marks()
    return [*notes, CERTIFIED_NOTE]


def write_json(path: str, results: list, quick: bool) -> None:
    """Both comparisons' tables and raw rows as a stamped record (``benchmarks/stamp.py``)."""
    sys.path.insert(0, str(HERE.parent))
    from benchmarks.stamp import data_table, write_record

    tables = {}
    for name, res in zip(GAMES, results):
        key = name.removesuffix(".toml")
        tables[key] = data_table(
            COLUMNS,
            table_rows(res),
            f"Every method on every Sigma backend, examples/{name}: median of "
            f"{res.repeat} timed run(s) each.",
        )
        tables[key]["notes"] = table_notes(res)
    write_record(
        path,
        command="python examples/compare_solvers.py" + (" --quick" if quick else ""),
        tables=tables,
        results=[res.to_dict() for res in results],
    )


def main(argv: Sequence[str] | None = None) -> list:
    """Run the comparison on both games, print the tables, write the plot.

    Returns the two :class:`nash.compare.CompareResult` objects.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plot", nargs="?", default=str(DEFAULT_PLOT), help=f"plot file (default {DEFAULT_PLOT})")
    ap.add_argument(
        "--quick", action="store_true", help="one repeat, exact and t_p = 25 backends only (for tests)"
    )
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write the tables as a stamped data record"
    )
    args = ap.parse_args(argv)
    plot = Path(args.plot)
    if plot == DEFAULT_PLOT:
        plot.parent.mkdir(parents=True, exist_ok=True)
    check_output_path(plot, "plot file", plot=True)

    repeat = 1 if args.quick else DEFAULT_REPEAT
    backends = QUICK_BACKENDS if args.quick else None
    results = []
    for name in GAMES:
        res = compare_solvers(
            load_game(HERE / name), repeat=repeat, backends=backends, game_name=f"examples/{name}"
        )
        results.append(res)
        print(res.format())
        exact = [r for r in res.rows if r.method != "pgd" and r.sigma == "exact" and r.n_found]
        worst = max(exact, key=lambda r: r.error, default=None)
        if worst is not None:
            print(
                f"largest error of an exact-backend method other than pgd: {worst.error:.1e} ({worst.method})"
            )
        print()

    # One figure of our own, both comparisons side by side: each plot draws into the axes it is given.
    fig = Figure(figsize=(14.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    for k, res in enumerate(results):
        plot_comparison(res, ax=fig.add_subplot(1, len(results), k + 1))
    save_figure(fig, plot)
    print(f"plot written to {plot}")
    if args.json:
        write_json(args.json, results, args.quick)
    return results


if __name__ == "__main__":
    main()
