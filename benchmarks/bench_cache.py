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
* with ``--formation``: ``ccgame solve examples/formation_30.toml``, cold and warm.

Wall time is what a user waits for; CPU time (user + system, of the process and
its children) is printed beside it because on a shared machine the wall time
of a run also holds the time it waited for a core.  The numbers and the
machine go to ``docs/data/bench_cache.json``.

Run:  python benchmarks/bench_cache.py [--runs 7] [--formation] [--json FILE]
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
DEFAULT_RUNS = 7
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


def _case(name, command, env, cwd, runs, fresh_cache=None) -> dict:
    """``runs`` timed runs after one warm-up; ``fresh_cache`` empties that directory before every run."""
    if fresh_cache is not None:
        shutil.rmtree(fresh_cache, ignore_errors=True)
    _one(command, env, cwd)  # __pycache__ (and, unless emptied below, the cache) warm
    load = _load()
    walls, cpus, outs = [], [], []
    for _ in range(runs):
        if fresh_cache is not None:
            shutil.rmtree(fresh_cache, ignore_errors=True)
        wall, cpu, out = _one(command, env, cwd)
        walls.append(wall)
        cpus.append(cpu)
        outs.append(out)
    row = {
        "case": name,
        "command": command,
        "runs": runs,
        "load_before": load,
        "load_after": _load(),
        "min_s": min(walls),
        "median_s": statistics.median(walls),
        "cpu_median_s": statistics.median(cpus),
        "times_s": walls,
        "cpu_s": cpus,
    }
    print(
        f"{name:<58} {row['min_s']:7.3f} {row['median_s']:8.3f} {row['cpu_median_s']:8.3f}"
        f"   load {load} -> {row['load_after']}",
        flush=True,
    )
    return {**row, "stdout": outs}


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
    rows = []
    today = _today(work)
    rows.append(
        _case(
            "today (before the cache): solve scalar",
            [*solve, SCALAR],
            _environment(today, None),
            today,
            args.runs,
        )
    )
    rows.append(
        _case(
            "cold cache: solve scalar",
            [*solve, SCALAR],
            _environment(ROOT, cold_dir),
            ROOT,
            args.runs,
            cold_dir,
        )
    )
    rows.append(
        _case(
            "--no-cache: solve scalar",
            [sys.executable, "-m", "ccgame", "--no-cache", "solve", SCALAR],
            _environment(ROOT, warm_dir),
            ROOT,
            args.runs,
        )
    )
    rows.append(
        _case("warm cache: solve scalar", [*solve, SCALAR], _environment(ROOT, warm_dir), ROOT, args.runs)
    )
    rows.append(_python_case(_environment(ROOT, warm_dir), args.runs))
    if args.formation:
        f_runs = max(2, args.runs // 3)
        rows.append(
            _case(
                "today (before the cache): solve formation_30",
                [*solve, FORMATION],
                _environment(today, None),
                today,
                f_runs,
            )
        )
        rows.append(
            _case(
                "cold cache: solve formation_30",
                [*solve, FORMATION],
                _environment(ROOT, cold_dir),
                ROOT,
                f_runs,
                cold_dir,
            )
        )
        rows.append(
            _case(
                "warm cache: solve formation_30",
                [*solve, FORMATION],
                _environment(ROOT, warm_dir),
                ROOT,
                f_runs,
            )
        )
    return rows


def _verdicts(rows: list[dict]) -> dict[str, str]:
    by = {r["case"]: r for r in rows}
    today = by["today (before the cache): solve scalar"]["median_s"]
    cold = by["cold cache: solve scalar"]["median_s"]
    warm = by["warm cache: solve scalar"]["median_s"]
    ready = by["python: load_game + first solve, structure cached (ms)"]["median_ms"]
    out = {
        "warm cache: solve scalar": f"<= {WARM_GOAL_S} s: {'met' if warm <= WARM_GOAL_S else 'NOT met'}",
        "cold cache: solve scalar": f"<= today ({today:.2f} s): {'met' if cold <= today else 'NOT met'} "
        f"({cold / today:.2f} x)",
        "python: load_game + first solve, structure cached (ms)": (
            f"<= {PYTHON_GOAL_MS:g} ms: {'met' if ready <= PYTHON_GOAL_MS else 'NOT met'}"
        ),
    }
    if "cold cache: solve formation_30" in by:
        t = by["today (before the cache): solve formation_30"]["median_s"]
        c = by["cold cache: solve formation_30"]["median_s"]
        out["cold cache: solve formation_30"] = (
            f"<= today ({t:.2f} s): {'met' if c <= t else 'NOT met'} ({c / t:.2f} x)"
        )
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=DEFAULT_RUNS, help=f"timed runs per case (default {DEFAULT_RUNS})"
    )
    ap.add_argument("--formation", action="store_true", help="also time examples/formation_30.toml")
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
        caption=f"Whole processes, {args.runs} runs each after a warm-up (bytecode cached); the load is the "
        "one-minute load average before the case (2 cores).",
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
