"""Wall time of every equilibrium method against one evaluation of J and ∇J (the floor).

Not a test: timings on shared machines are noisy, so everything is measured in
one run and reported as ratios.  For each example the graphs and solvers are
built first (that one-off cost is reported separately), then each method is
timed as the median of ``--repeat`` runs (``pgd``: ``--pgd-repeat``), with its
certificates included or not (``--no-certify``).  The floor is the median
time of one call of the CasADi function returning ``J1, J2, ∂J1/∂p, ∂J2/∂q``
at the equilibrium.

Run:  python benchmarks/bench_solvers.py [--repeat 5] [--pgd-repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from model import cost_model, load_game
from nash import solve

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {"scalar": ROOT / "examples" / "scalar.toml", "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml"}
METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "pgd")


def floor_time(cm, p: float, q: float, number: int = 2000) -> float:
    f = cm.costs
    f(p, q)
    samples = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(number):
            f(p, q)
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def bench_game(name: str, path: Path, repeat: int, pgd_repeat: int, certify: bool) -> dict:
    game = load_game(path)
    t0 = time.perf_counter()
    ref = solve(game, "mcp-newton")          # builds and caches the exact-backend graphs
    solve(game, "pgd", starts=1)             # and the truncated ones
    build = time.perf_counter() - t0
    e = ref.equilibria[0]
    cm = cost_model(game, "exact")
    floor = floor_time(cm, e.p, e.q)
    rows = []
    for m in METHODS:
        times, last = [], None
        for _ in range(pgd_repeat if m == "pgd" else repeat):
            t1 = time.perf_counter()
            last = solve(game, m, certify_results=certify)
            times.append(time.perf_counter() - t1)
        t = statistics.median(times)
        if last.equilibria:
            err = min(max(abs(x.p - e.p), abs(x.q - e.q)) for x in last.equilibria)
        else:
            err = float("nan")
        rows.append({
            "method": m, "sigma": last.sigma, "truncation": last.truncation, "wall_time_s": t,
            "solve_time_s": last.solve_time_s, "certify_time_s": last.certify_time_s,
            "floor_evaluations": t / floor, "error": err, "nit": last.nit, "nfev": last.nfev,
            "ngev": last.ngev, "certified": bool(last.equilibria) and all(x.certified for x in last.equilibria),
            "n_starts": len(last.runs),
        })
    by = {r["method"]: r for r in rows}
    return {
        "example": name, "p": e.p, "q": e.q, "build_time_s": build, "floor_s": floor, "rows": rows,
        "pgd_over_mcp": by["pgd"]["wall_time_s"] / by["mcp"]["wall_time_s"],
        "pgd_over_mcp_newton": by["pgd"]["wall_time_s"] / by["mcp-newton"]["wall_time_s"],
    }


def report(results: list[dict]) -> str:
    out = [f"machine: {platform.machine()} {platform.processor() or ''} python {platform.python_version()}"]
    for r in results:
        out.append("")
        out.append(f"## {r['example']}: (p*, q*) = ({r['p']:.10f}, {r['q']:.10f}); build {r['build_time_s']:.2f} s; "
                   f"floor (J, grad J once) {r['floor_s'] * 1e6:.1f} us")
        out.append("| method | Sigma | median wall time | x floor | error vs reference | iterations | evals (f + grad) "
                   "| starts | certified |")
        out.append("|---|---|---|---|---|---|---|---|---|")
        for row in r["rows"]:
            sig = row["sigma"] + (f"({row['truncation']})" if row["truncation"] else "")
            out.append(f"| {row['method']} | {sig} | {row['wall_time_s'] * 1e3:.2f} ms | {row['floor_evaluations']:.0f} "
                       f"| {row['error']:.1e} | {row['nit']} | {row['nfev']} + {row['ngev']} | {row['n_starts']} "
                       f"| {'yes' if row['certified'] else 'no'} |")
        out.append(f"pgd / mcp = {r['pgd_over_mcp']:.0f}x;  pgd / mcp-newton = {r['pgd_over_mcp_newton']:.0f}x")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--pgd-repeat", type=int, default=3)
    ap.add_argument("--no-certify", action="store_true", help="time the methods without their certificates")
    ap.add_argument("--json", type=Path, default=None, help="also write the results as JSON")
    args = ap.parse_args(argv)
    results = [bench_game(n, p, args.repeat, args.pgd_repeat, not args.no_certify) for n, p in EXAMPLES.items()]
    print(report(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, default=float))
    np.seterr(all="warn")
    return results


if __name__ == "__main__":
    main()
