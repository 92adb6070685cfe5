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
  neighbour (predictor from the sensitivity, Newton corrector, certificate
  with its deviation searches continued from the neighbour's scans where the
  bound allows, :func:`nash.certificate.continued_certificate`): the median,
  and the mean over every point of the sweep including the cold solve that
  starts each chunk.  Goal (issue 20): a warm point at most 1/5 of a cold
  solve.  The same sweep with every deviation scanned in full
  (``continued_certificates=False``) is measured beside it.
* **repeats** — the cold solves and the in-process sweeps are measured
  ``--repeat`` times, cold solves before and after each sweep; each ratio is
  reported as min / median over the repeats, with the machine's load.
* **throughput** — points per second of the same sweep in-process, with a
  pool of 1 and of 2 worker processes (pool start-up included).

Run:  python benchmarks/bench_sweep.py [--points 41] [--repeat 5] [--json FILE]

The results go to ``docs/data/bench_sweep.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import os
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


def _load() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def measure(points: int, repeat: int = 5) -> dict:
    """Every timing of the benchmark, in one run: the floor, cold solves, the sweeps."""
    game = load_game(ROOT / "examples" / "scalar.toml")
    e = solve(game).equilibria[0]  # builds the graphs and solvers once
    cm = cost_model(game)
    theta = ca.DM(cm.theta)
    floor = median_call(lambda: cm.costs(e.p, e.q, theta))
    lambdas = [20.0 + 0.25 * k for k in range(41)]
    for lam in lambdas[:3]:
        solve(with_parameters(game, {"lambda11": lam}))

    def cold_solves() -> list[float]:
        return [solve_time(with_parameters(game, {"lambda11": lam})) for lam in lambdas]

    grid = [f"lambda11=5:45:{points}", f"lambda22=5:45:{points}"]
    sweep(game, ["lambda11=5:45:5", "lambda22=5:45:5"], workers=0, progress=False)  # first-use builds
    runs, loads, all_cold, all_warm = [], [], [], []
    for _ in range(repeat):
        loads.append(_load())
        before = cold_solves()
        res = sweep(game, grid, workers=0, progress=False)
        full = sweep(game, grid, workers=0, progress=False, continued_certificates=False)
        colds = before + cold_solves()
        all_cold += colds
        all_warm += [p.wall_time_s for p in res.points if p.start == "warm"]
        cold = statistics.median(colds)
        warm = statistics.median(p.wall_time_s for p in res.points if p.start == "warm")
        warm_full = statistics.median(p.wall_time_s for p in full.points if p.start == "warm")
        mean = statistics.mean(p.wall_time_s for p in res.points)
        runs.append((cold, warm, warm_full, mean, res))
    loads.append(_load())
    ratios = sorted(w / c for c, w, _, _, _ in runs)
    ratios_full = sorted(wf / c for c, _, wf, _, _ in runs)
    ratios_mean = sorted(m / c for c, _, _, m, _ in runs)
    cold, warm_med, warm_full, per_point, res = sorted(runs, key=lambda r: r[1] / r[0])[len(runs) // 2]
    kinds = {k: sum(p.certificate == k for p in res.points) for k in ("continued", "mixed", "full")}
    hs = [0.01 * (1 + 0.01 * k) for k in range(1, 8)]
    cold_build = statistics.median(solve_time(with_parameters(game, {"h": h})) for h in hs)
    with tempfile.TemporaryDirectory() as tmp:
        t_in = res.wall_time_s
        t_pool = {
            w: sweep(game, grid, Path(tmp) / f"w{w}.csv", workers=w, progress=False).wall_time_s
            for w in (1, 2)
        }
        h_res = sweep(game, {"h": [0.01 * (1 + 0.002 * k) for k in range(20)]}, workers=0, progress=False)
    n = res.n_points
    out = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "points": n,
        "repeats": repeat,
        "load_1min": [round(v, 2) for v in loads],
        "floor_s": floor,
        "cold_solve_s": cold,
        "cold_solve_with_build_s": cold_build,
        "warm_point_median_s": warm_med,
        "warm_point_full_certificates_median_s": warm_full,
        "sweep_point_mean_s": per_point,
        "warm_points": res.n_warm,
        "cold_points": res.n_cold,
        "certificates_continued": kinds["continued"],
        "certificates_mixed": kinds["mixed"],
        "certificates_full": kinds["full"],
        "all_certified": res.all_certified,
        "warm_over_cold": warm_med / cold,
        "warm_over_cold_min": ratios[0],
        "warm_over_cold_median": statistics.median(ratios),
        "warm_over_cold_pooled": statistics.median(all_warm) / statistics.median(all_cold),
        "warm_full_over_cold_min": ratios_full[0],
        "warm_full_over_cold_median": statistics.median(ratios_full),
        "mean_over_cold": per_point / cold,
        "mean_over_cold_min": ratios_mean[0],
        "mean_over_cold_median": statistics.median(ratios_mean),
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
    ok = "met" if out["warm_over_cold_median"] <= GOAL_WARM_RATIO else "NOT met"
    print(
        f"scalar example, {n}-point sweep of lambda11 x lambda22 ({points} x {points}); "
        f"{out['warm_points']} points continued, {out['cold_points']} solved cold; all certified: "
        f"{out['all_certified']}; certificates continued at {out['certificates_continued']} points, "
        f"partly at {out['certificates_mixed']}, scanned in full at {out['certificates_full']}"
    )
    print(f"{out['repeats']} repeats, load (1 min) {out['load_1min']}; the median repeat:")
    print("| quantity | time | floors |\n|---|---|---|")
    rows = []
    for label, key in (
        ("floor: costs + own derivatives, one call", "floor_s"),
        ("cold solve (graphs built)", "cold_solve_s"),
        ("cold solve of a game with a new h (build included)", "cold_solve_with_build_s"),
        ("warm sweep point (median)", "warm_point_median_s"),
        (
            "warm sweep point, every deviation scanned in full (median)",
            "warm_point_full_certificates_median_s",
        ),
        ("sweep point, mean over the sweep (chunk starts included)", "sweep_point_mean_s"),
        ("h-sweep point, mean (a build per point)", "h_sweep_point_mean_s"),
    ):
        rows.append([label, f"{out[key] * 1e3:.3f} ms", f"{out[key] / floor:.0f}"])
        print("| " + " | ".join(rows[-1]) + " |")

    def mm(key: str) -> str:
        return f"{out[key + '_min']:.3f} / {out[key + '_median']:.3f}"

    print(
        f"\nwarm sweep point / cold solve, min / median over repeats: {mm('warm_over_cold')} "
        f"(goal <= {GOAL_WARM_RATIO:g}: {ok}); pooled over the repeats {out['warm_over_cold_pooled']:.3f}; "
        f"with full certificates {mm('warm_full_over_cold')}; "
        f"mean point {mm('mean_over_cold')}; against a cold solve with its build "
        f"{out['mean_over_cold_with_build']:.4f}"
    )
    print(
        f"throughput: in-process {out['throughput_in_process']:.0f} points/s, 1 worker "
        f"{out['throughput_1_worker']:.0f}/s, 2 workers {out['throughput_2_workers']:.0f}/s "
        f"(2 workers / 1 worker = {out['throughput_2_workers'] / out['throughput_1_worker']:.2f}x)"
    )
    goals = [
        [
            f"warm sweep point at most {GOAL_WARM_RATIO:g} of a cold solve (min / median)",
            mm("warm_over_cold"),
            ok.lower(),
        ],
        [
            "the same, medians pooled over every repeat",
            f"{out['warm_over_cold_pooled']:.3f}",
            "met" if out["warm_over_cold_pooled"] <= GOAL_WARM_RATIO else "not met",
        ],
        ["the same with every deviation scanned in full (no goal)", mm("warm_full_over_cold"), ""],
        ["sweep point, mean with the chunks' cold starts (no goal)", mm("mean_over_cold"), ""],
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
            "a cold solve (the median of "
            f"{out['repeats']} repeats); all points certified: "
            + ("yes" if out["all_certified"] else "no")
            + "; "
            f"certificates continued at {out['certificates_continued']} points, partly at "
            f"{out['certificates_mixed']}, scanned in full at {out['certificates_full']}.",
        ),
        "goals": data_table(
            ["goal", "measured", "verdict"],
            goals,
            f"The sweep's speed goal: ratios to a cold solve, min / median over {out['repeats']} "
            f"repeats, load (1 min) {min(out['load_1min']):.1f} to {max(out['load_1min']):.1f}.",
        ),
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
    ap.add_argument("--repeat", type=int, default=5, help="repeats of the cold solves and sweeps (default 5)")
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_sweep.json",
        help="the stamped data record to write (default docs/data/bench_sweep.json)",
    )
    args = ap.parse_args(argv)
    out = measure(args.points, args.repeat)
    tables = report(out, args.points)
    write_record(
        args.json,
        command=f"python benchmarks/bench_sweep.py --points {args.points} --repeat {args.repeat}",
        tables=tables,
        results=out,
    )
    print(f"results written to {args.json}")
    return out


if __name__ == "__main__":
    main()
