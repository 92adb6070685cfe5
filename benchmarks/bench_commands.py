"""The commands that run many solves, timed whole, so that the command line can predict them.

A comparison, the analyses, ``design`` and the figures each run many solves; the time limit
(:mod:`model.budget`) predicts them from their own measurements, not from one solve.  Each
command runs as a whole process (``python -m ccgame``, the disk cache off, the time limit lifted)
on the seeded formation ring (``examples/make_formation.py``) at ``--sizes`` (default 4, 10 and
20 states); a run past ``--timeout`` (default 120 s, four times the limit) is recorded as such,
and the larger sizes of that command are not run.  For each command
the sizes it finished at, with their times, and the exponent of the power law through them go to
``model/data/measured_costs.json`` as the stage ``command:NAME`` (the other stages of the file
are kept), and the record to ``docs/data/bench_commands.json``.

Run:  python benchmarks/bench_commands.py        (about 10 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.bench_large import fit, run_command
from benchmarks.stamp import DATA_DIR, data_table, write_record
from examples.make_formation import formation_game
from model.budget import COMMAND_STAGES, MEASURED_COSTS, check_command_time
from model.errors import ProblemSizeError

#: Each command measured whole, by its key in model.budget.COMMAND_STAGES.
COMMANDS = {
    "compare": ["compare", "{game}"],
    "analyse efficiency": ["analyse", "efficiency", "{game}"],
    "analyse policies": ["analyse", "policies", "{game}"],
    "analyse no-equilibrium": ["analyse", "no-equilibrium", "{game}"],
    "design": ["design", "{game}", "--target-rates", "0.5,0.5"],
    "plot br": ["plot", "br", "{game}", "--out", "{tmp}/br.png"],
    "plot landscape": ["plot", "landscape", "{game}", "--out", "{tmp}/landscape.png"],
    "plot trajectories": ["plot", "trajectories", "{game}", "--out", "{tmp}/trajectories.png"],
    "plot tradeoff": ["plot", "tradeoff", "{game}", "--out", "{tmp}/tradeoff.png"],
}


#: The growth exponent of a command that finished at one size only (past the timeout above it):
#: the dense stages' order, so that smaller games are not refused on that one measurement.
SINGLE_EXPONENT = 3.0


def fitted_stages(results: list[dict], sizes: list[int]) -> dict[str, dict]:
    """The stage ``command:NAME`` of each command that finished at one size at least: its measured
    points (the prediction follows them, :class:`model.budget.StageCost`), and the exponent of the
    power law through them, at least :data:`SINGLE_EXPONENT` where only one size finished."""
    stages = {}
    for name in COMMANDS:
        got = sorted(
            (float(r["n"]), r["wall_s"])
            for r in results
            if r["command"] == name and r["n"] in sizes and r["returncode"] == 0
        )
        if not got:
            # Past the timeout at the smallest size: that time is a lower bound, used as a measurement.
            got = sorted(
                (float(r["n"]), r["wall_s"])
                for r in results
                if r["command"] == name and r["n"] in sizes and r["returncode"] is None
            )[:1]
        if not got:
            continue
        what = f"ccgame {name} as a whole process"
        ns, ts = [n for n, _ in got], [t for _, t in got]
        exponent = fit(ns, ts) if len(got) >= 2 else SINGLE_EXPONENT
        stages[f"command:{name}"] = {
            "what": what,
            "n_ref": ns[-1],
            "seconds": ts[-1],
            "exponent": exponent,
            "units": 1.0,
            "measured": {"sizes": ns, "seconds": ts},
        }
    return stages


def first_refused(name: str, largest: int = 5000) -> str:
    """The smallest n the command line refuses for this command, by the file just written."""
    for n in range(1, largest + 1):
        try:
            check_command_time(name, n)
        except ProblemSizeError:
            return str(n)
    return f"> {largest}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 10, 20])
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--json", type=Path, default=DATA_DIR / "bench_commands.json")
    parser.add_argument("--costs", type=Path, default=MEASURED_COSTS)
    parser.add_argument(
        "--from-record",
        action="store_true",
        help="fit the stages and write the table again from the runs in --json, run nothing",
    )
    args = parser.parse_args(argv)
    assert set(COMMANDS) <= set(COMMAND_STAGES), set(COMMANDS) - set(COMMAND_STAGES)
    if args.from_record:
        results = json.loads(args.json.read_text())["results"]
    else:
        results = []
        os.environ["CCGAME_TIME_LIMIT"] = "0"  # the runs are what the limit is predicted from
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            for n in args.sizes:
                (tmp / f"formation_{n}.toml").write_text(formation_game(n).to_toml())
            for name, template in COMMANDS.items():
                for n in args.sizes:
                    argv_n = [a.format(game=tmp / f"formation_{n}.toml", tmp=tmp) for a in template]
                    got = run_command(argv_n, args.timeout)
                    wall, code = got["wall_s"], got["returncode"]
                    results.append({"command": name, "n": n, "wall_s": wall, "returncode": code})
                    print(f"{name}, n = {n}: {wall:.1f} s, exit {code}", flush=True)
                    if code is None:
                        break  # past the timeout here: larger games are not run
        os.environ.pop("CCGAME_TIME_LIMIT", None)  # first_refused below asks the default limit
    stages = fitted_stages(results, args.sizes)
    costs = json.loads(args.costs.read_text()) if args.costs.exists() else {"stages": {}}
    costs["stages"] = {k: v for k, v in costs["stages"].items() if not k.startswith("command:")} | stages
    args.costs.write_text(json.dumps(costs, indent=1) + "\n")
    print(f"wrote {args.costs}")
    rows = []
    for name in COMMANDS:
        got = {r["n"]: r for r in results if r["command"] == name}
        s = stages.get(f"command:{name}")
        cells = [
            "not run"
            if n not in got
            else f"{got[n]['wall_s']:.1f}"
            if got[n]["returncode"] == 0
            else f"past {got[n]['wall_s']:.0f} s"
            if got[n]["returncode"] is None
            else f"exit {got[n]['returncode']}"
            for n in args.sizes
        ]
        rows.append([name, *cells, "" if s is None else f"{s['exponent']:.2f}", first_refused(name)])
    columns = ["command", *[f"n = {n} (s)" for n in args.sizes], "growth exponent", "refused from n ="]
    write_record(
        args.json,
        command="python benchmarks/bench_commands.py",
        tables={
            "commands": data_table(
                columns, rows, caption="Commands that run many solves, each a whole process, cache off"
            )
        },
        results=results,
    )
    print(f"wrote {args.json}")
    for row in rows:
        print("  ".join(row))


if __name__ == "__main__":
    main()
