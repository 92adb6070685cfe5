"""Cost of a sweep point against a cold solve, and throughput with 1 and 2 workers, in one run.

Not a test: timings on shared machines are noisy, so everything here is
measured in the same run and reported as ratios.

* **floor** — one evaluation of both costs and their own derivatives
  (the Function ``costs``), as in ``bench_solvers.py``.
* **cold solve** — ``nash.solve`` (screening, every equilibrium, certified)
  of a game whose graphs are built already: the median over games that differ
  in ``λ11`` only (since the ``λ``'s are inputs of the graphs, a new ``λ``
  builds nothing).
* **cold solve with a build** — the same for a game with a new ``h``: what
  every ``λ`` point cost before the ``λ``'s were graph inputs, and what each
  point of an ``h`` or matrix-entry sweep still costs.
* **warm point** — a point of a ``λ11 × λ22`` sweep continued from its
  neighbour (predictor from the sensitivity, Newton corrector, certificate):
  the median, and the mean over every point of the sweep including the cold
  solve that starts each chunk.  Goal: at most 1/5 of a cold solve.
* **throughput** — points per second of the same sweep in-process, with a
  pool of 1 and of 2 worker processes (pool start-up included).

Run:  python benchmarks/bench_sweep.py [--points 41] [--json FILE]

The results go to ``docs/data/bench_sweep.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

from model import cost_model, load_game, with_parameters
from nash import solve
from nash.sweeps import sweep

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

GOAL_WARM_RATIO = 0.2


def median_call(f, n: int = 2000) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def solve_time(game) -> float:
    t0 = time.perf_counter()
    solve(game)
    return time.perf_counter() - t0


def measure(points: int) -> dict:
    """Every timing of the benchmark, in one run: the floor, cold solves, the sweeps."""
    game = load_game(ROOT / "examples" / "scalar.toml")
    e = solve(game).equilibria[0]  # builds the graphs and solvers once
    cm = cost_model(game)
    theta = ca.DM(cm.theta)
    floor = median_call(lambda: cm.costs(e.p, e.q, theta))
    lambdas = [20.0 + 0.25 * k for k in range(41)]
    for lam in lambdas[:3]:
        solve(with_parameters(game, {"lambda11": lam}))
    cold = statistics.median(solve_time(with_parameters(game, {"lambda11": lam})) for lam in lambdas)
    hs = [0.01 * (1 + 0.01 * k) for k in range(1, 8)]
    cold_build = statistics.median(solve_time(with_parameters(game, {"h": h})) for h in hs)
    grid = [f"lambda11=5:45:{points}", f"lambda22=5:45:{points}"]
    with tempfile.TemporaryDirectory() as tmp:
        res = sweep(game, grid, workers=0, progress=False)
        warm = [p.wall_time_s for p in res.points if p.start == "warm"]
        per_point = statistics.mean(p.wall_time_s for p in res.points)
        t_in = res.wall_time_s
        t_pool = {
            w: sweep(game, grid, Path(tmp) / f"w{w}.csv", workers=w, progress=False).wall_time_s
            for w in (1, 2)
        }
        h_res = sweep(game, {"h": [0.01 * (1 + 0.002 * k) for k in range(20)]}, workers=0, progress=False)
    warm_med = statistics.median(warm)
    n = res.n_points
    out = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "points": n,
        "floor_s": floor,
        "cold_solve_s": cold,
        "cold_solve_with_build_s": cold_build,
        "warm_point_median_s": warm_med,
        "sweep_point_mean_s": per_point,
        "warm_points": len(warm),
        "cold_points": res.n_cold,
        "all_certified": res.all_certified,
        "warm_over_cold": warm_med / cold,
        "mean_over_cold": per_point / cold,
        "mean_over_cold_with_build": per_point / cold_build,
        "throughput_in_process": n / t_in,
        "throughput_1_worker": n / t_pool[1],
        "throughput_2_workers": n / t_pool[2],
        "h_sweep_point_mean_s": statistics.mean(p.wall_time_s for p in h_res.points),
        "h_sweep_warm": h_res.n_warm,
    }
    return out


def report(out: dict, points: int) -> dict:
    """Print the tables and return them for the data record."""
    floor = out["floor_s"]
    n = out["points"]
    ok = "met" if out["mean_over_cold"] <= GOAL_WARM_RATIO else "NOT met"
    print(
        f"scalar example, {n}-point sweep of lambda11 x lambda22 ({points} x {points}); "
        f"{out['warm_points']} points continued, {out['cold_points']} solved cold; all certified: "
        f"{out['all_certified']}"
    )
    print("| quantity | time | floors |\n|---|---|---|")
    rows = []
    for label, key in (
        ("floor: costs + own derivatives, one call", "floor_s"),
        ("cold solve (graphs built)", "cold_solve_s"),
        ("cold solve of a game with a new h (build included)", "cold_solve_with_build_s"),
        ("warm sweep point (median)", "warm_point_median_s"),
        ("sweep point, mean over the sweep (chunk starts included)", "sweep_point_mean_s"),
        ("h-sweep point, mean (a build per point)", "h_sweep_point_mean_s"),
    ):
        rows.append([label, f"{out[key] * 1e3:.3f} ms", f"{out[key] / floor:.0f}"])
        print("| " + " | ".join(rows[-1]) + " |")
    print(
        f"\nsweep point / cold solve: median warm {out['warm_over_cold']:.3f}, mean {out['mean_over_cold']:.3f} "
        f"(goal <= {GOAL_WARM_RATIO:g}: {ok}); against a cold solve with its build "
        f"{out['mean_over_cold_with_build']:.4f}"
    )
    print(
        f"throughput: in-process {out['throughput_in_process']:.0f} points/s, 1 worker "
        f"{out['throughput_1_worker']:.0f}/s, 2 workers {out['throughput_2_workers']:.0f}/s "
        f"(2 workers / 1 worker = {out['throughput_2_workers'] / out['throughput_1_worker']:.2f}x)"
    )
    goals = [
        [
            f"sweep point (mean) at most {GOAL_WARM_RATIO:g} of a cold solve",
            f"{out['mean_over_cold']:.3f}",
            ok.lower(),
        ],
        ["warm sweep point (median) / cold solve (no goal)", f"{out['warm_over_cold']:.3f}", ""],
    ]
    throughput = [
        ["in-process", f"{out['throughput_in_process']:.0f}"],
        ["1 worker process", f"{out['throughput_1_worker']:.0f}"],
        ["2 worker processes", f"{out['throughput_2_workers']:.0f}"],
    ]
    tables = {
        "sweep": data_table(
            ["quantity", "time", "floors"],
            rows,
            f"A {points} x {points} lambda11 x lambda22 sweep of the scalar example against "
            "a cold solve; all points certified: " + ("yes" if out["all_certified"] else "no") + ".",
        ),
        "goals": data_table(["goal", "measured", "verdict"], goals, "The sweep's speed goal."),
        "throughput": data_table(
            ["where", "points per second"],
            throughput,
            "Throughput of the same sweep (pool start-up included).",
        ),
    }
    return tables


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=41, help="values per swept lambda (default 41)")
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_sweep.json",
        help="the stamped data record to write (default docs/data/bench_sweep.json)",
    )
    args = ap.parse_args(argv)
    out = measure(args.points)
    tables = report(out, args.points)
    write_record(
        args.json,
        command=f"python benchmarks/bench_sweep.py --points {args.points}",
        tables=tables,
        results=out,
    )
    print(f"results written to {args.json}")
    return out


if __name__ == "__main__":
    main()
