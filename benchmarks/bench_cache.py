"""What the disk cache of built games saves a new process: whole-process times, cold and warm, beside the goals.

Each case is a whole process, timed from start to exit, several times after one
warm-up run (so that ``__pycache__`` holds the bytecode: caching on, as an
installed package has it), with the machine's one-minute load before it:

* ``ccgame solve examples/scalar.toml`` with the cache warm — goal: at most
  :data:`WARM_GOAL_S`;
* the same with the cache cold (an empty cache directory each run: it builds
  and writes) — goal: no slower than today;
* today: the same command on the code this branch started from (``git archive``
  of the merge base with ``main``, no cache), and with ``--no-cache``;
* from Python, a game whose structure is cached: ``load_game`` and the first
  ``solve`` timed inside the process, after the imports — goal: at most
  :data:`PYTHON_GOAL_MS`; the imports are reported beside it;
* with ``--formation``: ``ccgame solve examples/formation_30.toml``, today, cold and warm.

Cases compared with each other run in turn, round by round (today, cold,
``--no-cache``, warm, then again), so that they see the same load.

Wall time is what a user waits for; CPU time (user + system, of the process and
its children) is printed beside it because on a shared machine the wall time
of a run also holds the time it waited for a core.  The numbers and the
machine go to ``docs/data/bench_cache.json``.

Run:  python benchmarks/bench_cache.py [--runs 7] [--formation [--formation-runs 5]] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from stamp import data_table, write_record

ROOT = Path(__file__).resolve().parents[1]
#: Whole-process wall time of ``ccgame solve examples/scalar.toml`` with the cache warm.
WARM_GOAL_S = 1.0
#: ``load_game`` + first ``solve`` of a cached structure, inside a process whose imports are done.
PYTHON_GOAL_MS = 50.0
#: "No slower than today" holds within this fraction: the run-to-run spread of a whole process
#: on a shared machine is larger, so a stricter test would report the noise.
SAME_RTOL = 0.05
DEFAULT_RUNS = 7
DEFAULT_FORMATION_RUNS = 5
DEFAULT_JSON = ROOT / "docs" / "data" / "bench_cache.json"
SCALAR = "examples/scalar.toml"
FORMATION = "examples/formation_30.toml"

#: The in-process probe: imports, then load_game + the first solve, each timed; prints JSON.
PYTHON_PROBE = """
import json, sys, time
t0 = time.perf_counter()
from model import load_game
from nash import solve
import model.costs, nash.certificate, nash.equilibrium.dispatch, nash.equilibrium.mcp, nash.kkt
t1 = time.perf_counter()
result = solve(load_game(sys.argv[1]))
t2 = time.perf_counter()
assert result.equilibria and all(e.certified for e in result.equilibria)
print(json.dumps({"imports_s": t1 - t0, "ready_ms": 1e3 * (t2 - t1)}))
"""


def _environment(root: Path, cache_dir: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # bytecode caching on
    env.pop("CCGAME_NO_CACHE", None)
    env["PYTHONPATH"] = str(root)
    env["MPLBACKEND"] = "Agg"
    if cache_dir is not None:
        env["CCGAME_CACHE_DIR"] = str(cache_dir)
    return env


def _load() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _one(command: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, str]:
    """Wall time, CPU time (user + system of the child) and stdout of one whole process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} exited {out.returncode}: {out.stderr.strip()[-300:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out.stdout


def _cases(cases: list[tuple], runs: int) -> list[dict]:
    """Each case ``(name, command, env, cwd, fresh_cache)`` run once to warm up, then ``runs`` rounds
    in which every case runs once, in turn: cases compared with each other see the same load.

    ``fresh_cache`` (a directory, or ``None``) is emptied before every run of its case.
    """
    for _, command, env, cwd, fresh in cases:
        if fresh is not None:
            shutil.rmtree(fresh, ignore_errors=True)
        _one(command, env, cwd)  # __pycache__ (and, unless emptied below, the cache) warm
    load = _load()
    times: list[list[tuple[float, float]]] = [[] for _ in cases]
    for _ in range(runs):
        for k, (_, command, env, cwd, fresh) in enumerate(cases):
            if fresh is not None:
                shutil.rmtree(fresh, ignore_errors=True)
            wall, cpu, _ = _one(command, env, cwd)
            times[k].append((wall, cpu))
    after = _load()
    rows = []
    for (name, command, *_), measured in zip(cases, times):
        walls, cpus = [w for w, _ in measured], [c for _, c in measured]
        row = {
            "case": name,
            "command": command,
            "runs": runs,
            "load_before": load,
            "load_after": after,
            "min_s": min(walls),
            "median_s": statistics.median(walls),
            "cpu_median_s": statistics.median(cpus),
            "times_s": walls,
            "cpu_s": cpus,
        }
        print(
            f"{name:<58} {row['min_s']:7.3f} {row['median_s']:8.3f} {row['cpu_median_s']:8.3f}"
            f"   load {load} -> {after}",
            flush=True,
        )
        rows.append(row)
    return rows


def _today(work: Path) -> Path:
    """This branch's merge base with ``main``, unpacked: the code as it was before the cache."""
    base = subprocess.run(
        ["git", "merge-base", "HEAD", "main"], cwd=ROOT, capture_output=True, text=True, check=False
    ).stdout.strip()
    base = base or "HEAD"
    archive = work / "today.tar"
    with open(archive, "wb") as f:
        subprocess.run(
            ["git", "archive", base, "model", "nash", "ccgame", "examples"], cwd=ROOT, stdout=f, check=True
        )
    target = work / "today"
    with tarfile.open(archive) as tar:
        tar.extractall(target, filter="data")
    return target


def _python_case(env, runs) -> dict:
    command = [sys.executable, "-c", PYTHON_PROBE, SCALAR]
    _one(command, env, ROOT)
    load = _load()
    probes = [json.loads(_one(command, env, ROOT)[2]) for _ in range(runs)]
    ready = [p["ready_ms"] for p in probes]
    imports = [p["imports_s"] for p in probes]
    row = {
        "case": "python: load_game + first solve, structure cached (ms)",
        "runs": runs,
        "load_before": load,
        "load_after": _load(),
        "min_ms": min(ready),
        "median_ms": statistics.median(ready),
        "ready_ms": ready,
        "imports_median_s": statistics.median(imports),
        "imports_s": imports,
    }
    print(
        f"{row['case']:<58} {row['min_ms']:7.1f} {row['median_ms']:8.1f}   (imports before it: median "
        f"{row['imports_median_s']:.3f} s)   load {load} -> {row['load_after']}",
        flush=True,
    )
    return row


def _rows(args, work: Path) -> list[dict]:
    warm_dir, cold_dir = work / "warm", work / "cold"
    solve = [sys.executable, "-m", "ccgame", "solve"]
    today = _today(work)
    before, cold, warm = _environment(today, None), _environment(ROOT, cold_dir), _environment(ROOT, warm_dir)
    no_cache = [sys.executable, "-m", "ccgame", "--no-cache", "solve"]
    rows = _cases(
        [
            ("today (before the cache): solve scalar", [*solve, SCALAR], before, today, None),
            ("cold cache: solve scalar", [*solve, SCALAR], cold, ROOT, cold_dir),
            ("--no-cache: solve scalar", [*no_cache, SCALAR], warm, ROOT, None),
            ("warm cache: solve scalar", [*solve, SCALAR], warm, ROOT, None),
        ],
        args.runs,
    )
    rows.append(_python_case(warm, args.runs))
    if args.formation:
        rows += _cases(
            [
                ("today (before the cache): solve formation_30", [*solve, FORMATION], before, today, None),
                ("cold cache: solve formation_30", [*solve, FORMATION], cold, ROOT, cold_dir),
                ("warm cache: solve formation_30", [*solve, FORMATION], warm, ROOT, None),
            ],
            args.formation_runs,
        )
    return rows


def _verdicts(rows: list[dict]) -> dict[str, str]:
    by = {r["case"]: r for r in rows}
    today = by["today (before the cache): solve scalar"]["median_s"]
    cold = by["cold cache: solve scalar"]["median_s"]
    cpu_ratio = (
        by["cold cache: solve scalar"]["cpu_median_s"]
        / by["today (before the cache): solve scalar"]["cpu_median_s"]
    )
    warm = by["warm cache: solve scalar"]["median_s"]
    ready = by["python: load_game + first solve, structure cached (ms)"]["median_ms"]
    out = {
        "warm cache: solve scalar": f"<= {WARM_GOAL_S} s: {'met' if warm <= WARM_GOAL_S else 'NOT met'}",
        "cold cache: solve scalar": f"<= today ({today:.2f} s) +5 %: {'met' if cold <= today * (1 + SAME_RTOL) else 'NOT met'} "
        f"({cold / today:.2f} x wall, {cpu_ratio:.2f} x CPU)",
        "python: load_game + first solve, structure cached (ms)": (
            f"<= {PYTHON_GOAL_MS:g} ms: {'met' if ready <= PYTHON_GOAL_MS else 'NOT met'}"
        ),
    }
    if "cold cache: solve formation_30" in by:
        t_row, c_row = (
            by["today (before the cache): solve formation_30"],
            by["cold cache: solve formation_30"],
        )
        t, c = t_row["median_s"], c_row["median_s"]
        out["cold cache: solve formation_30"] = (
            f"<= today ({t:.2f} s) +5 %: {'met' if c <= t * (1 + SAME_RTOL) else 'NOT met'} ({c / t:.2f} x wall, "
            f"{c_row['cpu_median_s'] / t_row['cpu_median_s']:.2f} x CPU)"
        )
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=DEFAULT_RUNS, help=f"timed runs per case (default {DEFAULT_RUNS})"
    )
    ap.add_argument("--formation", action="store_true", help="also time examples/formation_30.toml")
    ap.add_argument(
        "--formation-runs",
        type=int,
        default=DEFAULT_FORMATION_RUNS,
        help=f"rounds of the formation_30 cases (default {DEFAULT_FORMATION_RUNS})",
    )
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the numbers")
    args = ap.parse_args(argv)
    print(f"{'case':<58} {'min (s)':>7} {'median':>8} {'cpu med':>8}")
    with tempfile.TemporaryDirectory(prefix="ccgame-bench-cache-") as tmp:
        rows = _rows(args, Path(tmp))
    verdicts = _verdicts(rows)
    for case, verdict in verdicts.items():
        print(f"goal: {case} {verdict}")
    table = data_table(
        ["case", "min", "median", "CPU (median)", "load", "goal"],
        [
            [
                r["case"],
                f"{r['min_ms']:.1f} ms" if "min_ms" in r else f"{r['min_s']:.3f} s",
                f"{r['median_ms']:.1f} ms" if "median_ms" in r else f"{r['median_s']:.3f} s",
                f"imports {r['imports_median_s']:.3f} s"
                if "imports_median_s" in r
                else f"{r['cpu_median_s']:.3f} s",
                f"{r['load_before']}",
                verdicts.get(r["case"], ""),
            ]
            for r in rows
        ],
        caption=f"Whole processes after a warm-up (bytecode cached), {args.runs} rounds (formation_30: "
        f"{args.formation_runs}) in which the cases run in turn; the load is the one-minute load average "
        "before the rounds (2 cores).",
    )
    write_record(
        args.json,
        command="python benchmarks/bench_cache.py" + (" --formation" if args.formation else ""),
        tables={"cache": table},
        results={
            "goals": {"warm_s": WARM_GOAL_S, "python_ms": PYTHON_GOAL_MS},
            "verdicts": verdicts,
            "rows": [{k: v for k, v in r.items() if k != "stdout"} for r in rows],
        },
    )
    print(f"written to {args.json}")


if __name__ == "__main__":
    main()
