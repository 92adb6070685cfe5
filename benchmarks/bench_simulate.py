"""Simulation throughput against the floor of drawing the same Gaussian noise with numpy.

Not a test.  For each example at its certified equilibrium, ``model.simulate``
runs ``--paths`` paths over ``--horizon`` seconds; the floor is one call of
``numpy.random.Generator.standard_normal`` drawing every number the simulation
draws (``fine steps × paths × 3n``), in the same run.  Goal: at most 3× the floor.

Run:  python benchmarks/bench_simulate.py [--horizon 100] [--paths 100] [--substeps 4] [--json FILE]

The results go to ``docs/data/bench_simulate.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from model import load_game, simulate
from nash import solve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}
GOAL = 3.0


def median_time(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=100.0)
    ap.add_argument("--paths", type=int, default=100)
    ap.add_argument("--substeps", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_simulate.json",
        help="the stamped data record to write (default docs/data/bench_simulate.json)",
    )
    args = ap.parse_args(argv)
    rows, results = [], []
    for name, path in EXAMPLES.items():
        game = load_game(path)
        e = solve(game).equilibria[0]
        fine = round(args.horizon / game.h) * args.substeps
        count = fine * args.paths * 3 * game.n
        rng = np.random.default_rng(0)
        floor = median_time(lambda rng=rng, count=count: rng.standard_normal(count), args.repeat)
        sim = median_time(
            lambda game=game, e=e: simulate(
                game,
                e.p,
                e.q,
                horizon=args.horizon,
                paths=args.paths,
                substeps=args.substeps,
                seed=0,
                progress=False,
            ),
            args.repeat,
        )
        ratio = sim / floor
        print(
            f"{name}: {args.paths} paths x {args.horizon:g} s ({fine} fine steps): simulate {sim:.3f} s, "
            f"noise floor ({count:.3g} normals) {floor:.3f} s, ratio {ratio:.1f}x "
            f"(goal <= {GOAL:g}x: {'met' if ratio <= GOAL else 'NOT met'})"
        )
        results.append(
            {
                "example": name,
                "paths": args.paths,
                "horizon": args.horizon,
                "fine_steps": fine,
                "normals": count,
                "simulate_s": sim,
                "floor_s": floor,
                "ratio": ratio,
            }
        )
        rows.append(
            [
                name,
                f"{args.paths} x {args.horizon:g} s",
                f"{sim:.3f}",
                f"{floor:.3f}",
                f"{ratio:.1f}x",
                f"<= {GOAL:g}x",
                "met" if ratio <= GOAL else "not met",
            ]
        )
    command = (
        f"python benchmarks/bench_simulate.py --horizon {args.horizon:g} --paths {args.paths} "
        f"--substeps {args.substeps}"
    )
    table = data_table(
        ["example", "paths x horizon", "simulate (s)", "noise floor (s)", "ratio", "goal", "verdict"],
        rows,
        "Simulation time against one numpy call drawing the same Gaussian numbers "
        f"(median of {args.repeat}).",
    )
    write_record(args.json, command=command, tables={"throughput": table}, results=results)
    print(f"results written to {args.json}")
    return results


if __name__ == "__main__":
    main()
