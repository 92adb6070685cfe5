"""Scaling in n: one cost evaluation and a full certified solve per Σ∞ backend, and NashOpt.

Games: the seeded formation games of ``examples/make_formation.py`` with
n ∈ {1, 2, 4, 5, 8, 16, 32, 50} (n = 5 is where the former symbolic exact
solve still builds).  Per game and backend (``exact``: one LU node;
``exact-symbolic``: the former SX symbolic solve, up to n = 5;
``structured``), in a fresh process:

* build: the cost graphs (``CostModel``), seconds;
* eval: one ``J1`` and ``∇J1`` evaluation, the median over calls at points
  that differ by 1e-9 (the structured backend keeps its last points' solves,
  so a repeated point would be free);
* mem: the process's peak resident memory above its size after the imports (MiB);
* solve: ``nash.solve(game, sigma=backend)`` (method ``mcp``, screened starts,
  certified), seconds;
* start: one uncertified start from (0.5, 0.5)
  (``starts=[(0.5, 0.5)], certify_results=False``), seconds: the like-for-like
  figure against NashOpt, which solves from one start and certifies nothing.

A backend whose size estimate exceeds its limits is shown as refused (the
size guard's message), except the former symbolic exact solve at n = 5
(:data:`GUARD_LIFTED`), the baseline of the n = 5 goal, whose build and one
evaluation are measured past the guard (4.3 GiB).  NashOpt (extra ``peers``), where installed, solves the
same game (``GNEP.solve``, ``solver="dogbox"``) from (0.5, 0.5) up to
n = :data:`NASHOPT_MAX_N` (its objective is the dense vech solve in JAX,
O(n⁶)); its JIT compilation (first call) and one solve after it are timed
apart.  Growth exponents are least-squares slopes of log(time) against log(n)
over n ≥ 4.  The n = 5 goal's ratio comes from :func:`paired`, which evaluates
the structured backend and the former symbolic solve interleaved in one
process, so that the machine's load falls on both alike (measured apart, in
fresh processes, that baseline moved between 5.4 and 15 ms with the load).
The speed goals are printed beside the measured values.

Run:  python benchmarks/bench_scale.py            (about 10 minutes on 2 cores)
      python benchmarks/bench_scale.py --quick    (n ≤ 8)
      python benchmarks/bench_scale.py --json FILE

The results go to ``docs/data/bench_scale.json`` (``--json`` for another
file; with ``--quick``, ``docs/data/bench_scale_quick.json``), a stamped
record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

SCALE_COLUMNS = [
    "n",
    "backend",
    "build (s)",
    "J1 + grad J1 (ms)",
    "peak mem (MiB)",
    "certified solve (s)",
    "certified",
    "one start (s)",
]
NS = (1, 2, 4, 5, 8, 16, 32, 50)
BACKENDS = ("exact", "exact-symbolic", "structured")
NASHOPT_MAX_N = 16
#: The one (n, backend) measured past the size guard: the former symbolic exact solve at n = 5,
#: the baseline of the goal "structured <= 1/10 of exact at n = 5" (one J1 + grad J1 only).
GUARD_LIFTED = (5, "exact-symbolic")
TIMEOUT_S = 900


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def one(n: int, sigma: str) -> dict:
    """Measure one (n, backend) in this process."""
    sys.path.insert(0, str(ROOT / "examples"))
    from make_formation import formation_game

    from model import CostModel, ProblemSizeError
    from model.sigma import check_size, make_sigma_backend
    from nash import solve

    game = formation_game(n)
    out: dict = {"n": n, "sigma": sigma}
    eval_only = False
    try:
        check_size(make_sigma_backend(sigma), n)
    except ProblemSizeError as exc:
        if (n, sigma) != GUARD_LIFTED:
            return {**out, "refused": str(exc)}
        # The baseline of the n = 5 goal: its graph builds in 4.3 GiB, past the guard's 2 GiB;
        # the guard is lifted here for this one measurement, and the certified solve (59-137 s)
        # is skipped.
        import model.sigma.base as limits

        limits.MAX_MEMORY = 8 * 2**30
        out["guard"] = str(exc)
        eval_only = True
    base = _rss_mib()
    t0 = time.perf_counter()
    cm = CostModel(game, sigma)
    out["build_s"] = time.perf_counter() - t0
    th = cm.theta
    samples = []
    for k in range(7 if n >= 16 else 25):
        p, q = 0.4 + 1e-9 * k, 0.6
        t0 = time.perf_counter()
        cm.J1(p, q, th)
        cm.grad_J1(p, q, th)
        samples.append(time.perf_counter() - t0)
    out["eval_s"] = statistics.median(samples[1:])
    if eval_only:
        out["mem_mib"] = _rss_mib() - base
        return out
    t0 = time.perf_counter()
    res = solve(game, sigma=sigma)
    out["solve_s"] = time.perf_counter() - t0
    out["certified"] = bool(res.success)
    out["equilibria"] = [[e.p, e.q] for e in res.equilibria]
    out["mem_mib"] = _rss_mib() - base
    t0 = time.perf_counter()
    one_start = solve(game, sigma=sigma, starts=[(0.5, 0.5)], certify_results=False)
    out["start_s"] = time.perf_counter() - t0
    out["start_found"] = bool(one_start.equilibria)
    return out


def paired(n: int = 5, rounds: int = 12, block: int = 11) -> dict:
    """The n = 5 goal's ratio, from evaluations interleaved in one process.

    The structured backend, the former symbolic exact solve (past its size
    guard, :data:`GUARD_LIFTED`) and the LU node are evaluated in turn, a
    block of ``block`` J1 + grad J1 evaluations each per round, at points no
    evaluation repeats, so that the machine's load falls on all three alike.
    The first evaluation of each block is dropped (the symbolic solve's
    megabytes of work memory leave the others' caches cold: interleaving
    single calls made the structured evaluation twice as slow as alone).
    Each backend's time is the median over its evaluations; the ratio, the
    median over rounds of the ratio of the rounds' medians.
    """
    sys.path.insert(0, str(ROOT / "examples"))
    from make_formation import formation_game

    import model.sigma.base as limits
    from model import CostModel

    limits.MAX_MEMORY = 8 * 2**30
    game = formation_game(n)
    models = {s: CostModel(game, s) for s in ("structured", "exact-symbolic", "exact")}
    times: dict[str, list[list[float]]] = {s: [] for s in models}
    k = 0
    for _ in range(rounds):
        for s, cm in models.items():
            ts = []
            for _ in range(block):
                k += 1
                p, q = 0.4 + 1e-9 * k, 0.6
                t0 = time.perf_counter()
                cm.J1(p, q, cm.theta)
                cm.grad_J1(p, q, cm.theta)
                ts.append(time.perf_counter() - t0)
            times[s].append(ts[1:])
    out: dict = {"n": n, "rounds": rounds, "block": block}
    for s, blocks in times.items():
        out[f"{s}_s"] = statistics.median(t for b in blocks for t in b)
    med = {s: [statistics.median(b) for b in blocks] for s, blocks in times.items()}
    for s in ("exact-symbolic", "exact"):
        out[f"ratio_{s}"] = statistics.median(a / b for a, b in zip(med["structured"], med[s]))
    return out


def nashopt(n: int) -> dict:
    """NashOpt (dogbox) on the same game, or why not."""
    sys.path.insert(0, str(ROOT / "examples"))
    import numpy as np
    from make_formation import formation_game

    from nash.compare.peers import import_nashopt, jax_objectives

    module, why = import_nashopt()
    if module is None:
        return {"n": n, "skipped": why}
    game = formation_game(n)
    f1, f2 = jax_objectives(game)
    gnep = module.GNEP([1, 1], f=[f1, f2], lb=np.zeros(2), ub=np.ones(2))
    t0 = time.perf_counter()
    sol = gnep.solve(x0=np.array([0.5, 0.5]), solver="dogbox", verbose=0)  # JIT on the first call
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = gnep.solve(x0=np.array([0.5, 0.5]), solver="dogbox", verbose=0)
    wall = time.perf_counter() - t0
    st = sol.stats
    return {
        "n": n,
        "solve_s": wall - float(st.jax_jit_time),
        "first_s": first,
        "x": [float(v) for v in sol.x],
        "residual": float(sol.norm_residual),
    }


def _child(args: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        r = subprocess.run(
            [sys.executable, __file__, *args],
            check=False,
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
            env=env,
        )
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {TIMEOUT_S} s"}
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    if r.returncode != 0 or not lines:
        return {"error": (r.stderr.strip().splitlines() or ["failed"])[-1][:200]}
    return json.loads(lines[-1])


def _slope(ns: list[int], ts: list[float], first: int = 4) -> float:
    xs = [math.log(n) for n, t in zip(ns, ts) if n >= first and t > 0]
    ys = [math.log(t) for n, t in zip(ns, ts) if n >= first and t > 0]
    if len(xs) < 2:
        return math.nan
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def measure(ns: list[int]) -> tuple[dict, dict]:
    """Every row, each in a fresh process, and the paired n = 5 evaluation."""
    rows = {}
    pair = _child(["--paired"])
    print(f"  measured paired n = 5: {pair}", file=sys.stderr, flush=True)
    for n in ns:
        for sigma in BACKENDS:
            if sigma == "exact-symbolic" and n > 5:
                continue
            rows[(n, sigma)] = _child(["--one", str(n), sigma])
            print(f"  measured n = {n} {sigma}: {rows[(n, sigma)]}", file=sys.stderr, flush=True)
        if n <= NASHOPT_MAX_N:
            rows[(n, "nashopt")] = _child(["--nashopt", str(n)])
            print(f"  measured n = {n} nashopt: {rows[(n, 'nashopt')]}", file=sys.stderr, flush=True)

    return rows, pair


def _cell(r: dict, key: str, fmt: str) -> str:
    if "refused" in r:
        return "refused"
    if "error" in r or "skipped" in r:
        return "—"
    v = r.get(key)
    return "—" if v is None else format(v, fmt)


def scale_rows(rows: dict) -> list[list[str]]:
    """The table of every n and backend."""
    scale_rows = []
    print("| " + " | ".join(SCALE_COLUMNS) + " |")
    print("|---|---|---|---|---|---|---|---|")
    for (n, sigma), r in rows.items():
        if sigma == "nashopt":
            note = (
                f"residual {r['residual']:.1e}" if "residual" in r else r.get("skipped", r.get("error", ""))
            )
            scale_rows.append(
                [
                    str(n),
                    "NashOpt (dogbox)",
                    f"{_cell(r, 'first_s', '.3f')} (JIT + 1st start)",
                    "—",
                    "—",
                    "—",
                    note,
                    _cell(r, "solve_s", ".3f"),
                ]
            )
            print("| " + " | ".join(scale_rows[-1]) + " |")
            continue
        ev = r.get("eval_s")
        status = r.get("certified", r.get("refused", r.get("error", "")))
        if "guard" in r:
            status = "size guard lifted for this row; solve not run"
        scale_rows.append(
            [
                str(n),
                sigma,
                _cell(r, "build_s", ".3f"),
                "—" if ev is None else f"{ev * 1e3:.3f}",
                _cell(r, "mem_mib", ".0f"),
                _cell(r, "solve_s", ".2f"),
                str(status),
                _cell(r, "start_s", ".3f"),
            ]
        )
        print("| " + " | ".join(scale_rows[-1]) + " |")
    print()
    return scale_rows


def growth_rows(rows: dict) -> list[list[str]]:
    """Least-squares growth exponents per backend."""
    growth_rows = []
    for sigma in ("exact", "structured"):
        pts = [(n, r["eval_s"]) for (n, s), r in rows.items() if s == sigma and "eval_s" in r]
        sol = [(n, r["solve_s"]) for (n, s), r in rows.items() if s == sigma and "solve_s" in r]
        for first in (4, 16):
            e = _slope(*zip(*pts), first) if len(pts) > 1 else math.nan
            c = _slope(*zip(*sol), first) if len(sol) > 1 else math.nan
            if math.isnan(e) and math.isnan(c):
                continue  # fewer than two sizes measured (exact is refused above n = 28)
            print(f"growth exponent ({sigma}, n >= {first}): eval {e:.2f}, certified solve {c:.2f}")
            growth_rows.append([sigma, f"n >= {first}", f"{e:.2f}", f"{c:.2f}"])
    print()
    return growth_rows


def goal_rows(rows: dict, pair: dict, ns: list[int]) -> list[list[str]]:
    """Each scaling goal beside its measured value."""
    from model.sigma import AUTO_EXACT_MAX_N

    goal_rows = []
    if "ratio_exact-symbolic" in pair:
        print(
            f"goal: structured <= 1/10 of exact-symbolic (the former exact) at n = 5, one J1 + grad J1, "
            f"interleaved in one process over {pair['rounds']} rounds: measured "
            f"{pair['ratio_exact-symbolic']:.3g} ({pair['structured_s'] * 1e3:.3f} ms against "
            f"{pair['exact-symbolic_s'] * 1e3:.2f} ms; against the LU node's "
            f"{pair['exact_s'] * 1e3:.3f} ms: {pair['ratio_exact']:.3g})"
        )
        ratio = pair["ratio_exact-symbolic"]
        goal_rows.append(
            [
                "structured <= 1/10 of exact-symbolic at n = 5 (one J1 + grad J1, interleaved)",
                (
                    f"{ratio:.3g} ({pair['structured_s'] * 1e3:.3f} ms against "
                    f"{pair['exact-symbolic_s'] * 1e3:.2f} ms; the LU node: {pair['exact_s'] * 1e3:.3f} ms)"
                ),
                "met" if ratio <= 0.1 else "not met",
            ]
        )
    else:
        print(f"goal: structured <= 1/10 of exact-symbolic at n = 5: not measured ({pair.get('error', '')})")
    for n in ns:
        no = rows.get((n, "nashopt"), {})
        # What a user gets: the backend sigma="auto" takes at this n.
        auto = "exact" if n <= AUTO_EXACT_MAX_N else "structured"
        ours = rows.get((n, auto), {})
        if n >= 4 and "solve_s" in no and "start_s" in ours:
            print(
                f"goal: ahead of NashOpt at n = {n} ({auto}, sigma='auto'): one start "
                f"{ours['start_s']:.3f} s vs NashOpt's {no['solve_s']:.3f} s after JIT "
                f"({'ahead' if ours['start_s'] < no['solve_s'] else 'behind'}); build + certified solve "
                f"{ours['build_s'] + ours['solve_s']:.2f} s vs NashOpt's JIT + one start {no['first_s']:.2f} s "
                f"({'ahead' if ours['build_s'] + ours['solve_s'] < no['first_s'] else 'behind'})"
            )
            ahead = ours["start_s"] < no["solve_s"] and ours["build_s"] + ours["solve_s"] < no["first_s"]
            goal_rows.append(
                [
                    f"ahead of NashOpt at n = {n} (sigma='auto': {auto})",
                    (
                        f"one start {ours['start_s']:.3f} s against {no['solve_s']:.3f} s; build + certified "
                        f"solve {ours['build_s'] + ours['solve_s']:.2f} s against JIT + one start "
                        f"{no['first_s']:.2f} s"
                    ),
                    "met" if ahead else "not met",
                ]
            )
    pts = [(n, r["eval_s"]) for (n, s), r in rows.items() if s == "structured" and "eval_s" in r]
    if len(pts) > 1:
        print(
            f"goal: growth exponent <= 3.5: structured eval {_slope(*zip(*pts)):.2f} (n >= 4), "
            f"{_slope(*zip(*pts), 16):.2f} (n >= 16)"
        )
        slopes = [_slope(*zip(*pts)), _slope(*zip(*pts), 16)]
        worst = max((v for v in slopes if not math.isnan(v)), default=math.nan)
        goal_rows.append(
            [
                "growth exponent of the structured evaluation <= 3.5",
                f"{slopes[0]:.2f} (n >= 4), {slopes[1]:.2f} (n >= 16)",
                "met" if worst <= 3.5 else "not met",
            ]
        )
    s50 = rows.get((50, "structured"), {})
    if "solve_s" in s50:
        print(
            f"goal: certified solve at n = 50 under 10 s on 2 cores: {s50['solve_s']:.1f} s "
            f"(certified: {s50['certified']})"
        )
        goal_rows.append(
            [
                "certified solve at n = 50 under 10 s on 2 cores",
                f"{s50['solve_s']:.1f} s (certified: {s50['certified']})",
                "met" if s50["solve_s"] < 10 and s50["certified"] else "not met",
            ]
        )
    return goal_rows


def main() -> None:
    quick = "--quick" in sys.argv
    out_path = DATA_DIR / ("bench_scale_quick.json" if quick else "bench_scale.json")
    if "--json" in sys.argv:
        out_path = Path(sys.argv[sys.argv.index("--json") + 1])
    ns = [n for n in NS if n <= 8] if quick else list(NS)
    rows, pair = measure(ns)
    scale = scale_rows(rows)
    growth = growth_rows(rows)
    goals = goal_rows(rows, pair, ns)
    tables = {
        "scale": data_table(
            SCALE_COLUMNS,
            scale,
            "Per n and Sigma backend, each in a fresh process, on the "
            "seeded formation games; NashOpt (dogbox) beside it up to n = 16.",
        ),
        "growth": data_table(
            ["backend", "over", "one J1 + grad J1", "certified solve"],
            growth,
            "Growth exponents: least-squares slopes of log time against log n.",
        ),
        "goals": data_table(["goal", "measured", "verdict"], goals, "The scaling goals."),
    }
    write_record(
        out_path,
        command="python benchmarks/bench_scale.py" + (" --quick" if quick else ""),
        tables=tables,
        results={"rows": [{"n": n, "sigma": sg, **r} for (n, sg), r in rows.items()], "paired": pair},
    )
    print(f"results written to {out_path}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        print(json.dumps(one(int(sys.argv[2]), sys.argv[3])))
    elif len(sys.argv) > 1 and sys.argv[1] == "--paired":
        print(json.dumps(paired()))
    elif len(sys.argv) > 1 and sys.argv[1] == "--nashopt":
        print(json.dumps(nashopt(int(sys.argv[2]))))
    else:
        main()
