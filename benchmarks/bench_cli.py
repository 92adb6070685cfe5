"""How fast the command line answers when it has nothing to compute: help, a refused argument, the import.

Each case is a whole process, timed from start to exit, several times after
one warm-up run (so that ``__pycache__`` holds the bytecode: caching on, as
an installed package has it):

* ``ccgame --help`` — goal: at most :data:`GOAL_S`;
* ``ccgame solve --help``;
* a refused argument, ``ccgame solve examples/scalar.toml --starts 0``;
* ``python -c "import ccgame"``;
* ``python -c pass``, the interpreter's own start-up, for scale.

``ccgame`` is the console script on ``PATH`` (on a pyenv installation a
shim that starts ``pyenv`` first) and, when it differs, also the script
itself beside the interpreter.  The modules are this checkout's (its root is
put first on ``PYTHONPATH``).  The numbers and the machine go to
``docs/data/bench_cli.json``.

Run:  python benchmarks/bench_cli.py [--runs 15] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from stamp import data_table, write_record

ROOT = Path(__file__).resolve().parents[1]
#: Whole-process wall time ``ccgame --help`` should stay under on this machine.
GOAL_S = 0.5
DEFAULT_RUNS = 15
DEFAULT_JSON = ROOT / "docs" / "data" / "bench_cli.json"


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # bytecode caching on
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _scripts() -> list[tuple[str, str]]:
    """(label, path) of the ``ccgame`` scripts to time: the console script, and a pyenv shim in front of it."""
    found = []
    beside = Path(sys.executable).with_name("ccgame")
    if beside.exists():
        found.append(("ccgame", str(beside)))
    elif shutil.which("ccgame"):
        found.append(("ccgame", shutil.which("ccgame")))
    # ``pyenv exec`` (which started this interpreter, if pyenv did) puts the version's bin/ first on PATH,
    # so the shim a shell finds first is looked up where pyenv keeps it.
    shim = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "shims" / "ccgame"
    if shim.exists():
        found.append(("ccgame via the pyenv shim", str(shim)))
    return found


def _cases() -> list[tuple[str, list[str]]]:
    """(name, command) of every case."""
    scripts = _scripts()
    if not scripts:  # not installed: the module stands in for the script
        scripts.append(("python -m ccgame", None))
    cases = []
    for label, script in scripts:
        run = [script] if script is not None else [sys.executable, "-m", "ccgame"]
        cases += [
            (f"{label} --help", [*run, "--help"]),
            (f"{label} solve --help", [*run, "solve", "--help"]),
            (
                f"{label} solve examples/scalar.toml --starts 0 (refused)",
                [*run, "solve", "examples/scalar.toml", "--starts", "0"],
            ),
        ]
    cases += [
        ("python -c 'import ccgame'", [sys.executable, "-c", "import ccgame"]),
        ("python -c pass", [sys.executable, "-c", "pass"]),
    ]
    return cases


def _time(command: list[str], runs: int, env: dict[str, str]) -> list[float]:
    subprocess.run(command, cwd=ROOT, env=env, capture_output=True, check=False)  # warm __pycache__
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(command, cwd=ROOT, env=env, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return times


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=DEFAULT_RUNS, help=f"timed runs per case (default {DEFAULT_RUNS})"
    )
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the numbers")
    args = ap.parse_args(argv)
    env = _environment()
    rows = []
    print(f"{'case':<74} {'min (s)':>8} {'median (s)':>11}")
    for name, command in _cases():
        times = _time(command, args.runs, env)
        rows.append(
            {
                "case": name,
                "command": command,
                "min_s": min(times),
                "median_s": statistics.median(times),
                "times_s": times,
            }
        )
        print(f"{name:<74} {min(times):8.3f} {statistics.median(times):11.3f}")
    help_rows = [r for r in rows if r["case"].endswith(" --help") and " solve " not in r["case"]]
    verdicts = {r["case"]: r["median_s"] <= GOAL_S for r in help_rows}
    for case, met in verdicts.items():
        print(f"goal: {case} <= {GOAL_S} s (median): {'met' if met else 'NOT met'}")
    table = data_table(
        ["case", "min (s)", "median (s)", "goal"],
        [
            [
                r["case"],
                round(r["min_s"], 3),
                round(r["median_s"], 3),
                (
                    f"<= {GOAL_S} s: {'met' if verdicts[r['case']] else 'NOT met'}"
                    if r["case"] in verdicts
                    else ""
                ),
            ]
            for r in rows
        ],
        caption=f"Whole-process wall time, {args.runs} runs each, bytecode cache warm.",
    )
    write_record(
        args.json,
        command="python benchmarks/bench_cli.py",
        tables={"cli": table},
        results={"goal_s": GOAL_S, "runs": args.runs, "rows": rows, "goal_met": verdicts},
    )
    print(f"written to {args.json}")


if __name__ == "__main__":
    main()
