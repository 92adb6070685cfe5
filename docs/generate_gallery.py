"""Run every example script and record what the gallery shows: its output, figures and numbers.

For each ``examples/*.py`` (in :data:`RUNS`, which says with which arguments),
from the repository's root: the script's printed output goes to
``docs/gallery/outputs/<script>.txt``; ``docs/gallery/outputs/<script>.json``
records the command, its exit status and the machine and date (a record of
``benchmarks/stamp.py``); figures go to ``docs/gallery/outputs/<script>*.png``
and the scripts' own numbers to ``docs/data/<script>.json`` (their ``--json``
option).  Scratch files (a sweep's CSV) go to ``out/``, which git ignores.

Run:  python docs/generate_gallery.py [--only NAME ...]      (a few minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.stamp import write_record

OUTPUTS = Path("docs") / "gallery" / "outputs"
DATA = Path("docs") / "data"
#: The arguments each example runs with (paths relative to the repository's root).
RUNS: dict[str, list[str]] = {
    "compare_solvers": [str(OUTPUTS / "compare_solvers.png"), "--json", str(DATA / "compare_solvers.json")],
    "gradient_inspection": ["--json", str(DATA / "gradient_inspection.json")],
    "make_formation": ["30", "--out", "examples/formation_30.toml"],
    "reproduce_paper": ["--json", str(DATA / "reproduce_paper.json")],
    "scheduling_policies": ["--figure-dir", str(OUTPUTS), "--json", str(DATA / "scheduling_policies.json")],
    "simulate_paper": ["--json", str(DATA / "simulate_paper.json")],
    "sweep_lambda": [
        "--out",
        "out/sweep_lambda.csv",
        "--figure",
        str(OUTPUTS / "sweep_lambda.png"),
        "--json",
        str(DATA / "sweep_lambda.json"),
    ],
}
TIMEOUT_S = 1800


def run_example(name: str) -> int:
    """Run one example; write its output and its run record.  Returns its exit status."""
    if name not in RUNS:
        raise SystemExit(
            f"examples/{name}.py has no entry in RUNS of {__file__}: say which arguments it runs with"
        )
    args = RUNS[name]
    command = shlex.join(["python", f"examples/{name}.py", *args])
    (ROOT / "out").mkdir(exist_ok=True)
    (ROOT / OUTPUTS).mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "COLUMNS": "96"}
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, f"examples/{name}.py", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    wall = time.perf_counter() - t0
    (ROOT / OUTPUTS / f"{name}.txt").write_text(proc.stdout, encoding="utf-8")
    write_record(
        ROOT / OUTPUTS / f"{name}.json",
        command=command,
        tables={},
        results={"exit_status": proc.returncode, "wall_time_s": wall},
    )
    if proc.returncode != 0:
        print(f"{command}: exit status {proc.returncode}\n{proc.stderr[-2000:]}", file=sys.stderr)
    else:
        print(f"{command}: {wall:.1f} s")
    return proc.returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME", help="run only these examples")
    args = ap.parse_args(argv)
    names = args.only or sorted(p.stem for p in (ROOT / "examples").glob("*.py"))
    return max((run_example(name) for name in names), default=0)


if __name__ == "__main__":
    sys.exit(main())
