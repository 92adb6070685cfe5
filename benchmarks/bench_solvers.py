"""Wall time of every equilibrium method against one evaluation of J and ∇J (the floor).

Not a test: timings on shared machines are noisy, so everything is measured in
one run and reported as ratios.  For each example the graphs and solvers are
built first (that one-off cost is reported separately), then each method is
timed as the median of ``--repeat`` runs (``pgd``: ``--pgd-repeat``), with its
certificates included or not (``--no-certify``).

The floor is the median time of one call of the CasADi Function ``costs``
(``J1, J2, ∂J1/∂p, ∂J2/∂q``) at the equilibrium, called from Python as a user
would.  Most of that call is Python-side conversion; the solvers evaluate their
graphs through CasADi's buffer interface (:mod:`model.numeric`), whose cost is
printed beside it as the *kernel*.  The paper's algorithm (``pgd``) calls its
derivative Function once per step in the plain way, as when it was first
measured here; its per-step cost through the buffer is printed too, so that the
share of the ratio that is calling convention can be read off.

The default solve is broken down into screening (start points), solve (the
Newton predictor, IPOPT and the final polish) and certificate (two global best
responses and the first-order check), and compared with the goals: at most 150
floors, at least 200 times faster than ``pgd``.

Run:  python benchmarks/bench_solvers.py [--repeat 21] [--pgd-repeat 3] [--json FILE]

The results go to ``docs/data/bench_solvers.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) whose tables the
documentation's performance page renders.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import casadi as ca

from model import cost_model, load_game
from model.numeric import NumericFunction, flat_function
from nash import solve
from nash.best_response import player_problem

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}
METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "pgd")
#: Goals of the default solve on both examples.
GOAL_FLOORS = 150
GOAL_PGD_RATIO = 200


def median_call(f, number: int = 2000) -> float:
    """Median over 7 batches of the time of one call of ``f()``."""
    f()
    samples = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def kernel_time(cm, p: float, q: float) -> float:
    """One evaluation of ``costs`` through the buffer interface (the solvers' path)."""
    sym = cm.graphs.symbol  # MX for the exact backend (one LU node)
    x, y, t = sym.sym("p"), sym.sym("q"), sym.sym("theta", len(cm.theta))
    out = cm.costs.call({"p": x, "q": y, "theta": t})
    fast = NumericFunction(
        flat_function("costs_flat", [x, y, t], list(out.values()), ["p", "q", "theta"]), cm.theta
    )
    return median_call(lambda: fast(p, q))


def pgd_step_times(game, q: float) -> tuple[float, float]:
    """One projected-gradient step's derivative: plain Function call, and through the buffer."""
    problem = player_problem(game, "truncated", 400, 1)
    fast = NumericFunction(problem.df, problem.cm.theta)
    return median_call(lambda: problem.gradient(0.4, q), 500), median_call(
        lambda: float(fast(0.4, q)[0]), 500
    )


def time_method(game, method: str, repeat: int, certify: bool):
    times, last = [], None
    for _ in range(repeat):
        t1 = time.perf_counter()
        last = solve(game, method, certify_results=certify)
        times.append(time.perf_counter() - t1)
    return statistics.median(times), last


def breakdown(game, repeat: int) -> dict:
    """Median of screening / solve / certificate over ``repeat`` default solves."""
    parts = {"screen": [], "solve": [], "certify": [], "total": []}
    for _ in range(repeat):
        t1 = time.perf_counter()
        r = solve(game)
        parts["total"].append(time.perf_counter() - t1)
        parts["screen"].append(r.screen_time_s)
        parts["solve"].append(r.solve_time_s - r.screen_time_s)
        parts["certify"].append(r.certify_time_s)
    return {k: statistics.median(v) for k, v in parts.items()}


def bench_game(name: str, path: Path, repeat: int, pgd_repeat: int, certify: bool) -> dict:
    game = load_game(path)
    t0 = time.perf_counter()
    ref = solve(game, "mcp-newton")  # builds and caches the exact-backend graphs
    solve(game, "pgd", starts=1)  # and the truncated ones
    solve(game)
    build = time.perf_counter() - t0
    e = ref.equilibria[0]
    cm = cost_model(game)  # the backend the default solve takes ("auto")
    theta = ca.DM(cm.theta)  # built once, as a solver holds it
    floor = median_call(lambda: cm.costs(e.p, e.q, theta))
    kernel = kernel_time(cm, e.p, e.q)
    step_plain, step_fast = pgd_step_times(game, e.q)
    rows = []
    for m in METHODS:
        t, last = time_method(game, m, pgd_repeat if m == "pgd" else repeat, certify)
        err = min((max(abs(x.p - e.p), abs(x.q - e.q)) for x in last.equilibria), default=float("nan"))
        rows.append(
            {
                "method": m,
                "sigma": last.sigma,
                "truncation": last.truncation,
                "wall_time_s": t,
                "solve_time_s": last.solve_time_s,
                "certify_time_s": last.certify_time_s,
                "floor_evaluations": t / floor,
                "error": err,
                "nit": last.nit,
                "nfev": last.nfev,
                "ngev": last.ngev,
                "certified": bool(last.equilibria) and all(x.certified for x in last.equilibria),
                "n_starts": len(last.runs),
            }
        )
    by = {r["method"]: r for r in rows}
    parts = breakdown(game, repeat)
    return {
        "example": name,
        "p": e.p,
        "q": e.q,
        "build_time_s": build,
        "floor_s": floor,
        "kernel_s": kernel,
        "pgd_step_plain_s": step_plain,
        "pgd_step_buffer_s": step_fast,
        "rows": rows,
        "breakdown_s": parts,
        "breakdown_floors": {k: v / floor for k, v in parts.items()},
        "pgd_over_mcp": by["pgd"]["wall_time_s"] / by["mcp"]["wall_time_s"],
        "pgd_over_mcp_newton": by["pgd"]["wall_time_s"] / by["mcp-newton"]["wall_time_s"],
    }


def report(results: list[dict]) -> str:
    out = [f"machine: {platform.machine()} {platform.processor() or ''} python {platform.python_version()}"]
    for r in results:
        out.append("")
        out.append(
            f"## {r['example']}: (p*, q*) = ({r['p']:.10f}, {r['q']:.10f}); build {r['build_time_s']:.2f} s; "
            f"floor (J, grad J, one Python call) {r['floor_s'] * 1e6:.1f} us; "
            f"kernel (the same through the buffer) {r['kernel_s'] * 1e6:.2f} us"
        )
        out.append(
            "| method | Sigma | median wall time | x floor | error vs reference | iterations | evals (f + grad) "
            "| starts | certified |"
        )
        out.append("|---|---|---|---|---|---|---|---|---|")
        for row in r["rows"]:
            sig = row["sigma"] + (f"({row['truncation']})" if row["truncation"] else "")
            out.append(
                f"| {row['method']} | {sig} | {row['wall_time_s'] * 1e3:.2f} ms | {row['floor_evaluations']:.0f} "
                f"| {row['error']:.1e} | {row['nit']} | {row['nfev']} + {row['ngev']} | {row['n_starts']} "
                f"| {'yes' if row['certified'] else 'no'} |"
            )
        b, bf = r["breakdown_s"], r["breakdown_floors"]
        out.append(
            f"default solve (mcp), median: screening {b['screen'] * 1e3:.2f} ms ({bf['screen']:.0f} floors), "
            f"solve {b['solve'] * 1e3:.2f} ms ({bf['solve']:.0f}), certificate {b['certify'] * 1e3:.2f} ms "
            f"({bf['certify']:.0f}), total {b['total'] * 1e3:.2f} ms ({bf['total']:.0f} floors)"
        )
        verdict = "met" if bf["total"] <= GOAL_FLOORS else "NOT met"
        out.append(f"goal <= {GOAL_FLOORS} floor evaluations: measured {bf['total']:.0f} -> {verdict}")
        verdict = "met" if r["pgd_over_mcp"] >= GOAL_PGD_RATIO else "NOT met"
        out.append(
            f"goal pgd / mcp >= {GOAL_PGD_RATIO}x: measured {r['pgd_over_mcp']:.0f}x -> {verdict} "
            f"(pgd / mcp-newton = {r['pgd_over_mcp_newton']:.0f}x)"
        )
        out.append(
            f"pgd's derivative per step: {r['pgd_step_plain_s'] * 1e6:.1f} us as a plain call (what pgd does), "
            f"{r['pgd_step_buffer_s'] * 1e6:.2f} us through the buffer"
        )
    return "\n".join(out)


def tables(results: list[dict]) -> dict[str, dict]:
    """The documentation's tables: methods against the floor, the default solve's breakdown, the goals."""
    methods = [
        [
            r["example"],
            f"{r['floor_s'] * 1e6:.1f} us",
            *(f"{row['wall_time_s'] * 1e3:.2f} ms" for row in r["rows"]),
            f"{r['breakdown_floors']['total']:.0f}",
            f"{r['pgd_over_mcp']:.0f}x",
        ]
        for r in results
    ]
    breakdown = [
        [r["example"], *(f"{r['breakdown_floors'][k]:.0f}" for k in ("screen", "solve", "certify", "total"))]
        for r in results
    ]
    goals = []
    for r in results:
        floors, ratio = r["breakdown_floors"]["total"], r["pgd_over_mcp"]
        goals.append(
            [
                f"default solve at most {GOAL_FLOORS} floor evaluations",
                r["example"],
                f"{floors:.0f}",
                "met" if floors <= GOAL_FLOORS else "not met",
            ]
        )
        goals.append(
            [
                f"default solve at least {GOAL_PGD_RATIO}x faster than the paper's algorithm",
                r["example"],
                f"{ratio:.0f}x",
                "met" if ratio >= GOAL_PGD_RATIO else "not met",
            ]
        )
    sigma = ", ".join(sorted({row["sigma"] for r in results for row in r["rows"] if row["method"] == "mcp"}))
    return {
        "methods": data_table(
            ["example", "floor", *METHODS, "mcp in floors", "pgd / mcp"],
            methods,
            f"Median wall time of each method, certificates included, graphs built (Sigma "
            f"backend of the default solve: {sigma}); the floor is one Python call of the "
            f"Function computing J1, J2 and their own derivatives.",
        ),
        "breakdown": data_table(
            ["example", "screening", "solve", "certificate", "total"],
            breakdown,
            "The default solve (mcp) in floor evaluations, median.",
        ),
        "goals": data_table(
            ["goal", "example", "measured", "verdict"], goals, "The speed goals of the default solve."
        ),
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--pgd-repeat", type=int, default=3)
    ap.add_argument("--no-certify", action="store_true", help="time the methods without their certificates")
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_solvers.json",
        help="the stamped data record to write (default docs/data/bench_solvers.json)",
    )
    args = ap.parse_args(argv)
    results = [
        bench_game(n, p, args.repeat, args.pgd_repeat, not args.no_certify) for n, p in EXAMPLES.items()
    ]
    print(report(results))
    command = f"python benchmarks/bench_solvers.py --repeat {args.repeat} --pgd-repeat {args.pgd_repeat}"
    write_record(
        args.json,
        command=command + (" --no-certify" if args.no_certify else ""),
        tables=tables(results),
        results=results,
    )
    print(f"results written to {args.json}")
    return results


if __name__ == "__main__":
    main()
