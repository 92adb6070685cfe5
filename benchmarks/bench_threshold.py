"""Monte Carlo throughput of threshold policies against the floor of drawing the same Gaussian numbers with numpy.

Not a test.  For each example, a batch of ``--pairs`` threshold pairs (player 1's threshold on a
grid, player 2's fixed: the batch of a best-response search) runs ``--paths`` paths of
``--steps`` steps with common random numbers (:meth:`model.CostModel.estimate_batch`).  The
throughput is counted in *error-steps* (one pair, one path, one step).

The goal (issue 19): at most 3× the floor of drawing the same Gaussian numbers with numpy, in one
run.  The batch draws ``paths × steps × 2n`` numbers (every pair shares them: common random
numbers), so the goal's floor is one call of ``numpy.random.Generator.standard_normal`` drawing
that many, timed in the same run.  Beside it, a secondary column: the floor of drawing
``pairs × paths × steps × 2n`` numbers, what simulating each pair on noise of its own would draw
(far easier to beat, and not the goal).

Run:  python benchmarks/bench_threshold.py [--pairs 16] [--paths 1000] [--steps 2000] [--formation 4 10] [--json FILE]

The results go to ``docs/data/bench_threshold.json`` (``--json`` for another file), a stamped
record (``benchmarks/stamp.py``, with the load average) the documentation renders.  The floors and
the batch are timed in turn, ``--repeat`` times, and each is the median of its times.  Each
example's first call, which compiles the step loop or loads it from numba's cache, is timed apart.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from model import cost_model, load_game
from model.policies import Threshold

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record
from examples.make_formation import formation_game

EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}
GOAL = 3.0
#: Formation games (``examples/make_formation.py``) measured beside the examples, where the step
#: loop's arithmetic (``Φ e`` and ``vech(e e')``, about ``3(2n)²`` flops a pair and step), not
#: drawing the numbers, sets the pace: the goal is the examples'; these rows show the throughput.
FORMATION_SIZES = (4, 10)


def timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def measure(name: str, path: Path | None, args: argparse.Namespace, game=None) -> dict:
    cm = cost_model(load_game(path) if game is None else game)
    n = cm.error_model.n
    sigma = float(np.sqrt(cm.error_model.W[0, 0]))
    pairs = [(Threshold(sigma * (0.5 + k / args.pairs)), Threshold(sigma)) for k in range(args.pairs)]
    t0 = time.perf_counter()
    cm.estimate_batch(pairs[:1], paths=10, steps=20, seed=0, progress=False)
    first = time.perf_counter() - t0
    total = args.steps + args.steps // 10  # the burn-in is simulated too
    error_steps = args.pairs * args.paths * total
    drawn = args.paths * total * 2 * n
    rng = np.random.default_rng(0)
    times: dict[str, list[float]] = {"floor": [], "run": [], "floor_each": []}
    for _ in range(args.repeat):  # interleaved, so that a change of the machine's load hits all three
        times["floor"].append(timed(lambda: rng.standard_normal(drawn)))
        times["run"].append(
            timed(
                lambda: cm.estimate_batch(pairs, paths=args.paths, steps=args.steps, seed=0, progress=False)
            )
        )
        times["floor_each"].append(timed(lambda: rng.standard_normal(drawn * args.pairs)))
    floor, run, floor_each = (statistics.median(times[k]) for k in ("floor", "run", "floor_each"))
    return {
        "example": name,
        "pairs": args.pairs,
        "paths": args.paths,
        "steps": total,
        "error_steps": error_steps,
        "normals_drawn": drawn,
        "run_s": run,
        "floor_s": floor,
        "ratio": run / floor,
        "goal": GOAL if game is None else None,
        "met": run / floor <= GOAL if game is None else None,
        "floor_independent_s": floor_each,
        "ratio_independent": run / floor_each,
        "error_steps_per_s": error_steps / run,
        "first_call_s": first,
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=16)
    ap.add_argument("--paths", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--formation",
        type=int,
        nargs="*",
        default=list(FORMATION_SIZES),
        help="formation games measured beside the examples (their rows have no goal)",
    )
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_threshold.json",
        help="the stamped data record to write (default docs/data/bench_threshold.json)",
    )
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    results = [measure(name, path, args) for name, path in EXAMPLES.items()]
    results += [measure(f"formation, n = {n}", None, args, formation_game(n)) for n in args.formation]
    rows = []
    for r in results:
        verdict = (
            "no goal" if r["met"] is None else f"goal <= {GOAL:g}x: " + ("met" if r["met"] else "NOT met")
        )
        print(
            f"{r['example']}: {r['pairs']} threshold pairs x {r['paths']} paths x {r['steps']} steps "
            f"({r['error_steps']:.3g} error-steps): {r['run_s']:.3f} s, {r['error_steps_per_s']:.3g} error-steps/s; "
            f"floor (the {r['normals_drawn']:.3g} normals the batch draws) {r['floor_s']:.3f} s: "
            f"ratio {r['ratio']:.2f}x ({verdict}); secondary, against drawing "
            f"{r['pairs']}x as many (noise per pair, {r['floor_independent_s']:.3f} s): "
            f"{r['ratio_independent']:.2f}x; first call {r['first_call_s']:.2f} s"
        )
        rows.append(
            [
                r["example"],
                f"{r['pairs']} x {r['paths']} x {r['steps']}",
                f"{r['run_s']:.3f}",
                f"{r['error_steps_per_s']:.3g}",
                f"{r['floor_s']:.3f}",
                f"{r['ratio']:.2f}x",
                "" if r["goal"] is None else f"<= {GOAL:g}x",
                "" if r["met"] is None else "met" if r["met"] else "not met",
                f"{r['ratio_independent']:.2f}x",
            ]
        )
    command = (
        f"python benchmarks/bench_threshold.py --pairs {args.pairs} --paths {args.paths} --steps {args.steps}"
    )
    table = data_table(
        [
            "example",
            "pairs x paths x steps",
            "batch (s)",
            "error-steps/s",
            "floor: numbers drawn (s)",
            "ratio (the goal's)",
            "goal",
            "verdict",
            "vs a floor of noise per pair",
        ],
        rows,
        "Monte Carlo of a batch of threshold pairs with common random numbers against one numpy call "
        "drawing the Gaussian numbers the batch draws (the goal's floor; median of "
        f"{args.repeat}); the last column, secondary, against drawing {args.pairs}x as many, the numbers "
        "of every pair simulated on noise of its own.",
    )
    write_record(args.json, command=command, tables={"throughput": table}, results=results)
    print(f"results written to {args.json}")
    return results


if __name__ == "__main__":
    main()
