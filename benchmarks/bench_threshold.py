"""Monte Carlo throughput of threshold policies against the floor of drawing the same Gaussian numbers with numpy.

Not a test.  For each example, a batch of ``--pairs`` threshold pairs (player 1's threshold on a
grid, player 2's fixed: the batch of a best-response search) runs ``--paths`` paths of
``--steps`` steps with common random numbers (:meth:`model.CostModel.estimate_batch`).  The
throughput is counted in *error-steps* (one pair, one path, one step); the floor is one call of
``numpy.random.Generator.standard_normal`` drawing the ``2n`` numbers each error-step needs,
``pairs × paths × steps × 2n``, in the same run.  Goal: at most 3× the floor.  Beside it, the
ratio against drawing only the numbers the batch does draw (``paths × steps × 2n``: every pair
shares them), which says what the common random numbers save.

Run:  python benchmarks/bench_threshold.py [--pairs 16] [--paths 1000] [--steps 2000] [--json FILE]

The results go to ``docs/data/bench_threshold.json`` (``--json`` for another file), a stamped
record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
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
    ap.add_argument("--pairs", type=int, default=16)
    ap.add_argument("--paths", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_threshold.json",
        help="the stamped data record to write (default docs/data/bench_threshold.json)",
    )
    args = ap.parse_args(argv)
    rows, results = [], []
    for name, path in EXAMPLES.items():
        cm = cost_model(load_game(path))
        n = cm.error_model.n
        sigma = float(np.sqrt(cm.error_model.W[0, 0]))
        pairs = [(Threshold(sigma * (0.5 + k / args.pairs)), Threshold(sigma)) for k in range(args.pairs)]
        total = args.steps + args.steps // 10  # the burn-in is simulated too
        error_steps = args.pairs * args.paths * total
        rng = np.random.default_rng(0)
        floor = median_time(
            lambda rng=rng, count=error_steps * 2 * n: rng.standard_normal(count), args.repeat
        )
        drawn = median_time(
            lambda rng=rng, count=args.paths * total * 2 * n: rng.standard_normal(count), args.repeat
        )
        run = median_time(
            lambda cm=cm, pairs=pairs: cm.estimate_batch(
                pairs, paths=args.paths, steps=args.steps, seed=0, progress=False
            ),
            args.repeat,
        )
        ratio, ratio_drawn = run / floor, run / drawn
        verdict = "met" if ratio <= GOAL else "NOT met"
        print(
            f"{name}: {args.pairs} threshold pairs x {args.paths} paths x {total} steps ({error_steps:.3g} error-steps): "
            f"{run:.3f} s, {error_steps / run:.3g} error-steps/s; floor {floor:.3f} s, ratio {ratio:.2f}x "
            f"(goal <= {GOAL:g}x: {verdict}); against the {args.paths * total * 2 * n:.3g} normals drawn "
            f"({drawn:.3f} s): {ratio_drawn:.1f}x"
        )
        results.append(
            {
                "example": name,
                "pairs": args.pairs,
                "paths": args.paths,
                "steps": total,
                "error_steps": error_steps,
                "run_s": run,
                "floor_s": floor,
                "drawn_s": drawn,
                "ratio": ratio,
                "ratio_drawn": ratio_drawn,
                "error_steps_per_s": error_steps / run,
            }
        )
        rows.append(
            [
                name,
                f"{args.pairs} x {args.paths} x {total}",
                f"{run:.3f}",
                f"{error_steps / run:.3g}",
                f"{floor:.3f}",
                f"{ratio:.2f}x",
                f"<= {GOAL:g}x",
                "met" if ratio <= GOAL else "not met",
                f"{ratio_drawn:.1f}x",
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
            "noise floor (s)",
            "ratio",
            "goal",
            "verdict",
            "vs numbers drawn",
        ],
        rows,
        "Monte Carlo of a batch of threshold pairs with common random numbers against one numpy call "
        f"drawing the Gaussian numbers of every error-step (median of {args.repeat}); the last column "
        "against drawing only the numbers the batch shares.",
    )
    write_record(args.json, command=command, tables={"throughput": table}, results=results)
    print(f"results written to {args.json}")
    return results


if __name__ == "__main__":
    main()
