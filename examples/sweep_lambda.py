"""The paper's surface figure: the scalar example's equilibrium (p*, q*) over a grid of (lambda11, lambda22).

    python examples/sweep_lambda.py                        # 41 x 41 grid, every core
    python examples/sweep_lambda.py --points 11 --workers 0
    python examples/sweep_lambda.py --scheduler tcp://127.0.0.1:8786
    python examples/sweep_lambda.py --json docs/data/sweep_lambda.json   # also a stamped record

Writes the rows (one per certified equilibrium) to a CSV and draws p* and q*
as surfaces, as ``ccgame sweep`` and ``ccgame plot surface`` do.  It then
checks the paper's reading of its figure: both players transmit less as their
own transmission cost grows, i.e. p* increases with lambda11 and q* with
lambda22.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from model import load_game
from nash.plot import plot_surface, save_figure
from nash.sweeps import read_rows, read_surface, sweep

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=41, help="values per parameter, from 5 to 45 (default 41)")
    ap.add_argument("--out", default="sweep_lambda.csv", help="CSV of the rows (default sweep_lambda.csv)")
    ap.add_argument("--figure", default="sweep_lambda.png", help="the surfaces (default sweep_lambda.png)")
    ap.add_argument(
        "--workers", type=int, default=None, help="local processes (default: every core; 0: here)"
    )
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler's address instead of local processes")
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write the summary as a stamped data record"
    )
    args = ap.parse_args(argv)

    game = load_game(ROOT / "examples" / "scalar.toml")
    grid = {"lambda11": f"5:45:{args.points}", "lambda22": f"5:45:{args.points}"}
    res = sweep(game, grid, args.out, workers=args.workers, scheduler=args.scheduler, overwrite=True)
    print(res.format())
    save_figure(plot_surface(read_surface(args.out)), args.figure)
    print(f"surfaces written to {args.figure}")

    _, rows = read_rows(args.out)
    first = [r for r in rows if r["k"] == 0]
    lam = np.array(sorted({r["lambda11"] for r in first}))
    P = np.full((len(lam), len(lam)), np.nan)
    Q = np.full_like(P, np.nan)
    at = {v: i for i, v in enumerate(lam)}
    for r in first:
        P[at[r["lambda11"]], at[r["lambda22"]]] = r["p"]
        Q[at[r["lambda11"]], at[r["lambda22"]]] = r["q"]
    p_rises = bool(np.all(np.diff(P, axis=0) >= -1e-12))
    q_rises = bool(np.all(np.diff(Q, axis=1) >= -1e-12))
    print(
        f"p* rises with lambda11 at every lambda22: {p_rises}; q* rises with lambda22 at every lambda11: {q_rises}"
    )
    print(
        f"p* from {np.nanmin(P):.4f} to {np.nanmax(P):.4f}, q* from {np.nanmin(Q):.4f} to {np.nanmax(Q):.4f}; "
        f"more than one equilibrium at {sum(r['n_equilibria'] > 1 for r in first)} points"
    )
    if args.json:
        write_json(args.json, args.points, res, P, Q, p_rises, q_rises)
    return {"result": res, "p_rises": p_rises, "q_rises": q_rises, "P": P, "Q": Q}


def write_json(path: str, points: int, res, P, Q, p_rises: bool, q_rises: bool) -> None:
    """The sweep's summary as a stamped record (``benchmarks/stamp.py``)."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.stamp import data_table, write_record

    summary = {
        "points": res.n_points,
        "all_certified": res.all_certified,
        "wall_time_s": res.wall_time_s,
        "executor": res.executor,
        "p_min": np.nanmin(P),
        "p_max": np.nanmax(P),
        "q_min": np.nanmin(Q),
        "q_max": np.nanmax(Q),
        "p_rises": p_rises,
        "q_rises": q_rises,
        "n_warm": res.n_warm,
        "n_cold": res.n_cold,
    }
    rows = [
        ["grid", f"lambda11 x lambda22 = 5..45, {points} x {points} = {res.n_points} points"],
        ["certified equilibrium at every point", "yes" if res.all_certified else "no"],
        ["continued from a neighbour / solved from scratch", f"{res.n_warm} / {res.n_cold}"],
        ["p* range", f"{summary['p_min']:.4f} to {summary['p_max']:.4f}"],
        ["q* range", f"{summary['q_min']:.4f} to {summary['q_max']:.4f}"],
        ["p* rises with lambda11 at every lambda22", "yes" if p_rises else "no"],
        ["q* rises with lambda22 at every lambda11", "yes" if q_rises else "no"],
        ["wall time", f"{res.wall_time_s:.2f} s ({res.executor})"],
    ]
    write_record(
        path,
        command=f"python examples/sweep_lambda.py --points {points}",
        tables={
            "summary": data_table(
                ("quantity", "value"),
                rows,
                "The scalar example's equilibrium over a grid of its own transmission costs.",
            )
        },
        results=summary,
    )


if __name__ == "__main__":
    main()
