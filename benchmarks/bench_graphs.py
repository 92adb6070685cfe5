"""Time to build the cost graphs and to evaluate ``J1, ∇J1`` once, per backend and example.

Each build is a fresh ``CostGraphs`` of the game's structure, made directly (the
package's cache, :mod:`model.cache`, would answer a second ``cost_model`` call),
after one warm-up build so that imports, the Riccati solution and the
discretisation are not counted.  One
evaluation is the median over many calls of ``J1`` followed by ``grad_J1``.

Run:  python benchmarks/bench_graphs.py [--json FILE]

The results go to ``docs/data/bench_graphs.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from model import CostModel, cost_model, load_game
from model.cost_graphs import CostGraphs, cost_structure

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

COLUMNS = [
    "example",
    "backend",
    "build (s)",
    "hess build (s)",
    "J1 + grad J1 once (us)",
    "instructions J1 / grad J1",
]
EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}
BACKENDS = [("exact", None), ("truncated", 25), ("truncated", 100), ("truncated", 400)]


def eval_time(cm: CostModel, p: float, q: float, number: int = 500) -> float:
    cm.J1(p, q, cm.theta)
    cm.grad_J1(p, q, cm.theta)
    samples = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(number):
            cm.J1(p, q, cm.theta)
            cm.grad_J1(p, q, cm.theta)
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def main(argv: list[str] | None = None) -> list[list[str]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_graphs.json",
        help="the stamped data record to write (default docs/data/bench_graphs.json)",
    )
    args = ap.parse_args(argv)
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    rows = []
    for name, path in EXAMPLES.items():
        game = load_game(path)
        structure = cost_structure(game)
        CostModel(game)  # warm-up: Riccati, discretisation, imports
        for sigma, t in BACKENDS:
            builds = []
            for _ in range(3):
                t0 = time.perf_counter()
                graphs = CostGraphs(structure, sigma, t)
                builds.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            graphs.hess_J1  # noqa: B018 - built on first access
            hess = time.perf_counter() - t0
            cm = cost_model(game, sigma, t)
            label = sigma if t is None else f"{sigma}(t_p={t})"
            rows.append(
                [
                    name,
                    label,
                    f"{statistics.median(builds):.4f}",
                    f"{hess:.4f}",
                    f"{eval_time(cm, 0.4, 0.5) * 1e6:.1f}",
                    f"{cm.J1.n_instructions()} / {cm.grad_J1.n_instructions()}",
                ]
            )
            print("| " + " | ".join(rows[-1]) + " |")
    write_record(
        args.json,
        command="python benchmarks/bench_graphs.py",
        tables={
            "graphs": data_table(
                COLUMNS,
                rows,
                "Building the cost graphs (median of 3 fresh builds) "
                "and one J1 + grad J1 evaluation at (0.4, 0.5), per backend.",
            )
        },
        results=rows,
    )
    print(f"results written to {args.json}")
    return rows


if __name__ == "__main__":
    main()
