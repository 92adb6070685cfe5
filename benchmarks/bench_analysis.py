"""Cost of the analyses (efficiency, design), in equilibrium solves and in outer iterations.

* efficiency: wall time of :func:`nash.analysis.efficiency` (frontier of 31 points, the three points of
  the dominating set, the 101x101 check grid) against one warm :func:`nash.solve` of the same game —
  the frontier's cost expressed in equilibrium solves — and its IPOPT solves and iterations;
* design: outer IPOPT iterations, inner equilibrium solves and wall time for a few targets, with the
  round trip (the game's own rates from other prices) and its price error;
* no-equilibrium: wall time of the diagnosis of examples/no_equilibrium.toml.

Everything is timed warm (graphs and solvers built by a first call, which is reported apart).

Run:  python benchmarks/bench_analysis.py [--json FILE]

The results go to ``docs/data/bench_analysis.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from model import load_game
from nash import solve
from nash.analysis import design, design_for_cost, efficiency, no_equilibrium

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

EFFICIENCY_COLUMNS = [
    "example",
    "solve (ms)",
    "efficiency (ms)",
    "in solves",
    "IPOPT solves",
    "IPOPT iterations",
    "first call (s)",
]
DESIGN_COLUMNS = [
    "start (lambda11, lambda22)",
    "target rates",
    "reached",
    "outer iterations",
    "inner solves",
    "error",
    "time (s)",
]
EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}


def timed(f, repeat: int = 3) -> tuple[float, object]:
    out = None
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples), out


def efficiency_rows() -> list[list[str]]:
    """The efficiency analysis of each example, warm, against one warm solve."""
    rows = []
    print("## efficiency (warm)\n")
    print("| " + " | ".join(EFFICIENCY_COLUMNS) + " |")
    print("|---|---|---|---|---|---|---|")
    for name, path in EXAMPLES.items():
        game = load_game(path)
        t0 = time.perf_counter()
        efficiency(game)
        first = time.perf_counter() - t0
        t_solve, _ = timed(lambda g=game: solve(g), 5)
        t_eff, r = timed(lambda g=game: efficiency(g))
        rows.append(
            [
                name,
                f"{t_solve * 1e3:.1f}",
                f"{t_eff * 1e3:.0f}",
                f"{t_eff / t_solve:.0f}",
                str(r.ipopt_solves),
                str(r.ipopt_iterations),
                f"{first:.2f}",
            ]
        )
        print("| " + " | ".join(rows[-1]) + " |")
    return rows


def design_rows(game) -> list[list[str]]:
    """Designing the scalar example's prices for target rates, from several starts."""
    rows = []
    print("\n## design (scalar example)\n")
    print("| " + " | ".join(DESIGN_COLUMNS) + " |")
    print("|---|---|---|---|---|---|---|")
    eq = solve(game).equilibria[0]
    own = (1 - eq.p, 1 - eq.q)
    cases = [
        ((10.0, 40.0), own),
        ((25.0, 15.0), (0.5, 0.5)),
        ((25.0, 15.0), (0.999, 0.001)),
        ((25.0, 15.0), (0.999, 0.999)),
        ((25.0, 15.0), (0.001, 0.999)),
    ]
    for start, target in cases:
        g = game.replace(lambda11=start[0], lambda22=start[1])
        t0 = time.perf_counter()
        d = design(g, target)
        t = time.perf_counter() - t0
        extra = ""
        if target == own:
            err = max(abs(d.prices[0] / game.lambda11 - 1), abs(d.prices[1] / game.lambda22 - 1))
            extra = f" (round trip: prices {d.prices[0]:.9g}, {d.prices[1]:.9g}; relative error {err:.1e})"
        rows.append(
            [
                str(start),
                f"({target[0]:.6g}, {target[1]:.6g})",
                str(d.reached),
                str(d.nit),
                str(d.inner_solves),
                f"{d.error:.1e}{extra}",
                f"{t:.2f}",
            ]
        )
        print("| " + " | ".join(rows[-1]) + " |")
    return rows


def other_rows(game) -> list[list[str]]:
    """A designer's cost on the scalar example, and the diagnosis of the game without an equilibrium."""
    t0 = time.perf_counter()
    c = design_for_cost(game, {"E": 1.0, "rate1": 20.0, "rate2": 20.0})
    t_cost = time.perf_counter() - t0
    print(
        f"\ndesigner's cost E + 20 rate1 + 20 rate2: {c.start_value:.6g} -> {c.value:.6g} at prices "
        f"{c.prices[0]:.6g}, {c.prices[1]:.6g}; {c.nit} outer iterations, {c.inner_solves} inner solves, "
        f"{t_cost:.2f} s"
    )
    rows = [
        [
            "design_for_cost, E + 20 rate1 + 20 rate2 (scalar)",
            (
                f"cost {c.start_value:.6g} -> {c.value:.6g} at prices {c.prices[0]:.6g}, {c.prices[1]:.6g}; "
                f"{c.nit} outer iterations, {c.inner_solves} inner solves"
            ),
            f"{t_cost:.2f}",
        ]
    ]
    print("\n## no-equilibrium (examples/no_equilibrium.toml)\n")
    g = load_game(ROOT / "examples" / "no_equilibrium.toml")
    t0 = time.perf_counter()
    r = no_equilibrium(g)
    t_no = time.perf_counter() - t0
    print(
        f"diagnosis with mixed grids 21, 51, 101, 201: {t_no:.2f} s; "
        f"smallest pure epsilon {r.epsilon.epsilon:.4g}"
    )
    rows.append(
        [
            "no_equilibrium, examples/no_equilibrium.toml (mixed grids 21, 51, 101, 201)",
            f"smallest pure epsilon {r.epsilon.epsilon:.4g}",
            f"{t_no:.2f}",
        ]
    )
    return rows


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_analysis.json",
        help="the stamped data record to write (default docs/data/bench_analysis.json)",
    )
    args = ap.parse_args(argv)
    eff = efficiency_rows()
    scalar = load_game(EXAMPLES["scalar"])
    des = design_rows(scalar)
    other = other_rows(scalar)
    tables = {
        "efficiency": data_table(
            EFFICIENCY_COLUMNS,
            eff,
            "The efficiency analysis (frontier, dominating set, "
            "check grids), warm, against one warm equilibrium solve.",
        ),
        "design": data_table(DESIGN_COLUMNS, des, "Designing the prices for target rates (scalar example)."),
        "other": data_table(["analysis", "result", "time (s)"], other, "The other analyses, warm."),
    }
    write_record(
        args.json,
        command="python benchmarks/bench_analysis.py",
        tables=tables,
        results={"efficiency": eff, "design": des, "other": other},
    )
    print(f"results written to {args.json}")
    return tables


if __name__ == "__main__":
    main()
