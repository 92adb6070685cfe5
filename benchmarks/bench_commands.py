"""The commands that run many solves, timed whole, so that the command line can predict them.

A comparison, the analyses, ``design`` and the figures each run many solves; the time limit
(:mod:`model.budget`) predicts them from their own measurements, not from one solve.  Each
command runs as a whole process (``python -m ccgame``, the disk cache off, the time limit lifted)
on the seeded formation ring (``examples/make_formation.py``) at ``--sizes`` (default 1, 2, 4, 10
and 20 states: the smallest games are measured, not extrapolated down to); a run past
``--timeout`` (default 120 s, four times the limit) is recorded as such, and the larger sizes of
that command are not run.  For each command the sizes it finished at, with their times, and the exponent of the power law through them go to
``model/data/measured_costs.json`` as the stage ``command:NAME`` (the other stages of the file
are kept), and the record to ``docs/data/bench_commands.json``.

A comparison is measured row by row instead: each method on each backend alone
(``ccgame compare --methods M --backends B --repeat 1``), past :data:`ROW_TIMEOUT` not on
larger games; the stages ``command:compare warm|repeat METHOD BACKEND`` and
``command:compare base`` let :func:`model.budget.compare_stages` predict any choice of rows.

Run:  python benchmarks/bench_commands.py        (about an hour on 2 cores)
      python benchmarks/bench_commands.py --only-commands --sizes 1 2    (the commands at 1 and 2 states)
      python benchmarks/bench_commands.py --only-commands --commands 'plot tradeoff'   (one command)
      python benchmarks/bench_commands.py --only-compare --compare-methods nashopt     (its rows)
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
from model.budget import (
    COMMAND_STAGES,
    COMPARE_BASE,
    MEASURED_COSTS,
    OWN_SOLVE,
    check_command_time,
    compare_row_stage,
    compare_stages,
)
from model.errors import ProblemSizeError
from nash.compare import compare_plan
from nash.names import COMPARE_METHODS

#: The backends each comparison row is measured on (the truncated series at three t_p; the
#: prediction of another t_p follows them, model.budget.compare_stages).
COMPARE_BACKENDS = ("exact", "structured", "truncated:25", "truncated:100", "truncated:400")
#: A comparison row alone past this many seconds is recorded as such and not run on larger games.
ROW_TIMEOUT = 60.0
#: The shortest time a part of a row is recorded as (the power laws need positive times).
MIN_SECONDS = 1e-3

#: Each command measured whole, by its key in model.budget.COMMAND_STAGES.
COMMANDS = {
    "analyse efficiency": ["analyse", "efficiency", "{game}"],
    "analyse policies": ["analyse", "policies", "{game}"],
    "analyse no-equilibrium": ["analyse", "no-equilibrium", "{game}"],
    "design": ["design", "{game}", "--target-rates", "0.5,0.5"],
    "plot br": ["plot", "br", "{game}", "--out", "{tmp}/br.png"],
    "plot landscape": ["plot", "landscape", "{game}", "--out", "{tmp}/landscape.png"],
    "plot trajectories": ["plot", "trajectories", "{game}", "--out", "{tmp}/trajectories.png"],
    "plot tradeoff": ["plot", "tradeoff", "{game}", "--out", "{tmp}/tradeoff.png"],
    "solve threshold": ["solve", "{game}", "--policy", "threshold"],
    "eval threshold": ["eval", "{game}", "--policy", "threshold", "--delta1", "3", "--delta2", "3"],
}


#: The growth exponent of a command that finished at one size only (past the timeout above it):
#: the dense stages' order, so that smaller games are not refused on that one measurement.
SINGLE_EXPONENT = 3.0


def fitted_stages(results: list[dict], sizes: list[int]) -> dict[str, dict]:
    """The stage ``command:NAME`` of each command that answered (exit 0 or 1) at one size at least:
    its measured points (the prediction follows them, :class:`model.budget.StageCost`) with the first size it
    ran past the timeout at as a lower bound, and the exponent of the power law through them, at
    least :data:`SINGLE_EXPONENT` where only one size counts."""
    stages = {}
    for name, template in COMMANDS.items():
        got = sorted(
            (float(r["n"]), r["wall_s"])
            for r in results
            if r["command"] == name and r["n"] in sizes and r["returncode"] in (0, 1)
        )
        # Exit 1 is an answer too (no certified equilibrium, a target not reached): its time counts.
        # Past the timeout at a size above those it finished at: that time is a lower bound there,
        # used as a measurement (without it the line through the small games alone would admit
        # the size that ran past the timeout).
        past = sorted(
            (float(r["n"]), r["wall_s"])
            for r in results
            if r["command"] == name and r["n"] in sizes and r["returncode"] is None
        )[:1]
        if past and (not got or past[0][0] > got[-1][0]):
            got.append(past[0])
        if not got:
            continue
        shown = [a for a in template if "{" not in a and a != "--out"]  # the options, not the files
        what = f"ccgame {' '.join(shown)} as a whole process"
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
    """The smallest n the command line refuses for this command, by the file just written (a
    comparison with its default rows and repeats)."""
    for n in range(1, largest + 1):
        plan = None
        if name == "compare":
            plan = compare_stages([r[:3] for r in compare_plan(n) if r[3] is None], 3)
        try:
            check_command_time(name, n, *(plan[::-1] if plan else ()))
        except ProblemSizeError:
            return str(n)
    return f"> {largest}"


def measure_compare_rows(
    sizes: list[int], tmp: Path, timeout: float, chosen: list[str] | None = None
) -> list[dict]:
    """Every comparison row alone, as a whole process (``--repeat 1 --json``), at each size; then,
    per backend and size, all its rows in one process, where they share the backend's graphs
    (only the methods ``chosen``, where given: then the rows together are not run).

    Each run records its wall time, each row's own time (its untimed run and its timed repeat,
    :attr:`nash.CompareRow.row_time_s`) and the repeat's time; a row past ``timeout`` is not
    run on the larger games, and a backend's rows together only where each finished alone.
    """
    results = []

    def run(method: str, backend: str, n: int) -> dict:
        argv = ["compare", str(tmp / f"formation_{n}.toml"), "--methods", method, "--repeat", "1", "--json"]
        if backend != OWN_SOLVE:
            argv += ["--backends", backend]
        got = run_command(argv, timeout, keep_stdout=True)
        entry = {
            "method": method,
            "backend": backend,
            "n": n,
            "wall_s": got["wall_s"],
            "returncode": got["returncode"],
        }
        if got["returncode"] in (0, 1):
            rows = json.loads(got["stdout"])["rows"]
            # A skipped row (NashOpt not installed) costs nothing.
            entry["row_s"] = [r["row_time_s"] or 0.0 for r in rows]
            entry["repeat_s"] = [r["times_s"][0] if r["times_s"] else 0.0 for r in rows]
        results.append(entry)
        print(
            f"compare {method} {backend}, n = {n}: {entry['wall_s']:.1f} s, exit {entry['returncode']}",
            flush=True,
        )
        return entry

    methods = [m for m in COMPARE_METHODS if m != "nashopt"]
    for n in sizes if chosen is None or "nashopt" in chosen else []:
        if run("nashopt", OWN_SOLVE, n)["returncode"] is None:
            break
    for backend in COMPARE_BACKENDS:
        for method in methods if chosen is None else [m for m in methods if m in chosen]:
            for n in sizes:
                if run(method, backend, n)["returncode"] is None:
                    break
        for n in sizes if chosen is None else []:
            alone = [r for r in results if r["backend"] == backend and r["n"] == n and r["method"] in methods]
            finished = len(alone) == len(methods) and all(r["returncode"] in (0, 1) for r in alone)
            if finished and sum(r["wall_s"] for r in alone) < 2 * timeout:
                run(",".join(methods), backend, n)
    return results


def compare_row_stages(results: list[dict], sizes: list[int]) -> dict[str, dict]:
    """The stages :func:`model.budget.compare_stages` predicts a comparison from.

    - each row's untimed run (``warm``) and one timed repeat (``repeat``), measured alone; a row
      past the timeout counts that time, a lower bound, half to each part at that size;
    - per backend, what its rows share when they run together (``shared``: the graphs built
      once): the sum of the rows alone less their sum together, per row after the first;
    - the base: the rest of a process (median over the runs alone).
    """
    parts: dict[str, list[tuple[float, float]]] = {}
    base: dict[int, list[float]] = {}

    def add(name: str, n: int, t: float) -> None:
        parts.setdefault(name, []).append((float(n), max(t, MIN_SECONDS)))

    alone = [r for r in results if "," not in r["method"] and r["n"] in sizes]
    for r in alone:
        if r["returncode"] in (0, 1):
            add(
                compare_row_stage("warm", r["method"], r["backend"]), r["n"], r["row_s"][0] - r["repeat_s"][0]
            )
            add(compare_row_stage("repeat", r["method"], r["backend"]), r["n"], r["repeat_s"][0])
            base.setdefault(r["n"], []).append(r["wall_s"] - r["row_s"][0])
        elif r["returncode"] is None:  # a lower bound at the size it ran past the timeout
            add(compare_row_stage("warm", r["method"], r["backend"]), r["n"], r["wall_s"] / 2)
            add(compare_row_stage("repeat", r["method"], r["backend"]), r["n"], r["wall_s"] / 2)
    for r in results:
        if "," in r["method"] and r["n"] in sizes and r["returncode"] in (0, 1):
            single = sum(
                q["row_s"][0]
                for q in alone
                if q["backend"] == r["backend"] and q["n"] == r["n"] and q["returncode"] in (0, 1)
            )
            add(
                compare_row_stage("shared", "rows", r["backend"]),
                r["n"],
                (single - sum(r["row_s"])) / (len(r["row_s"]) - 1),
            )
    parts[COMPARE_BASE] = [
        (float(n), max(sorted(ts)[len(ts) // 2], MIN_SECONDS)) for n, ts in sorted(base.items())
    ]
    stages = {}
    for name, got in parts.items():
        got = sorted(got)
        ns, ts = [n for n, _ in got], [t for _, t in got]
        what = COMPARE_WHAT.get(name) or _row_what(name)
        stages[name] = {
            "what": what,
            "n_ref": ns[-1],
            "seconds": ts[-1],
            "exponent": fit(ns, ts) if len(got) >= 2 else SINGLE_EXPONENT,
            "units": 1.0,
            "measured": {"sizes": ns, "seconds": ts},
        }
    return stages


#: What the base of a comparison is, in the refusal's words.
COMPARE_WHAT = {COMPARE_BASE: "ccgame compare without its rows (the interpreter, the reference solve)"}


def _row_what(name: str) -> str:
    """``"the row pgd on truncated:400 of ccgame compare, one timed repeat"``, from a stage's name."""
    part, method, backend = name.removeprefix("command:compare ").split(" ")
    if part == "shared":
        return f"what the rows of ccgame compare on {backend} share, per row after the first"
    kind = "its untimed run (build, solve, certificate)" if part == "warm" else "one timed repeat"
    return f"the row {method} on {backend} of ccgame compare, {kind}"


def compare_table(results: list[dict], sizes: list[int]) -> list[list[str]]:
    """One line per comparison row: its time alone (untimed run and one repeat) at each size."""
    lines = []
    for method, backend in dict.fromkeys(
        (r["method"], r["backend"]) for r in results if "," not in r["method"]
    ):
        got = {r["n"]: r for r in results if (r["method"], r["backend"]) == (method, backend)}
        cells = [
            "not run"
            if n not in got
            else f"{got[n]['row_s'][0]:.2f}"
            if got[n]["returncode"] in (0, 1)
            else f"past {got[n]['wall_s']:.0f} s"
            if got[n]["returncode"] is None
            else f"exit {got[n]['returncode']}"
            for n in sizes
        ]
        lines.append([method, backend, *cells])
    return lines


def runs(args: argparse.Namespace) -> tuple[list[dict], list[dict]]:
    """The commands' runs and the comparison rows' runs: measured now, or those of the record
    (``--from-record``, and the part ``--only-compare`` or ``--only-commands`` does not measure)."""
    if args.from_record:
        record = json.loads(args.json.read_text())["results"]
        results, row_results = record["commands"], record["compare_rows"]
    else:
        results = []
        os.environ["CCGAME_TIME_LIMIT"] = "0"  # the runs are what the limit is predicted from
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            for n in args.sizes:
                (tmp / f"formation_{n}.toml").write_text(formation_game(n).to_toml())
            if args.only_commands:
                # The comparison rows and the commands' other sizes are those of the record.
                record = json.loads(args.json.read_text())["results"]
                row_results = record["compare_rows"]
                results = [
                    r
                    for r in record["commands"]
                    if r["n"] not in args.sizes or r["command"] not in args.commands
                ]
            else:
                for n in args.compare_sizes:
                    (tmp / f"formation_{n}.toml").write_text(formation_game(n).to_toml())
                row_results = measure_compare_rows(
                    args.compare_sizes, tmp, min(args.timeout, ROW_TIMEOUT), args.compare_methods
                )
            if args.only_compare:
                # The other sizes' rows and the other commands' runs are those of the record.
                record = json.loads(args.json.read_text())["results"]
                results = record["commands"]
                chosen = set(COMPARE_METHODS if args.compare_methods is None else args.compare_methods)
                row_results = [
                    r
                    for r in record["compare_rows"]
                    if r["n"] not in args.compare_sizes or not set(r["method"].split(",")) <= chosen
                ] + row_results
            measured = [] if args.only_compare else [(c, COMMANDS[c]) for c in args.commands]
            for name, template in measured:
                for n in args.sizes:
                    argv_n = [a.format(game=tmp / f"formation_{n}.toml", tmp=tmp) for a in template]
                    got = run_command(argv_n, args.timeout)
                    wall, code = got["wall_s"], got["returncode"]
                    results.append({"command": name, "n": n, "wall_s": wall, "returncode": code})
                    print(f"{name}, n = {n}: {wall:.1f} s, exit {code}", flush=True)
                    if code is None:
                        break  # past the timeout here: larger games are not run
        os.environ.pop("CCGAME_TIME_LIMIT", None)  # first_refused below asks the default limit
    return results, row_results


def parse(argv: list[str] | None) -> argparse.Namespace:
    """The options, checked against each other."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 10, 20])
    parser.add_argument(
        "--compare-sizes",
        type=int,
        nargs="+",
        default=[1, 2, 4, 10, 20],
        help="the sizes each comparison row is measured at (it is predicted from the smallest games up)",
    )
    parser.add_argument(
        "--only-compare",
        action="store_true",
        help="measure the comparison rows at --compare-sizes only, and keep the record's other runs (--json)",
    )
    parser.add_argument(
        "--compare-methods",
        nargs="+",
        choices=list(COMPARE_METHODS),
        default=None,
        metavar="METHOD",
        help="with --only-compare: the methods whose rows are measured (default all; the rows "
        "together are then kept from the record)",
    )
    parser.add_argument(
        "--only-commands",
        action="store_true",
        help="measure the commands at --sizes only, and keep the record's comparison rows and the "
        "commands' runs at other sizes (--json)",
    )
    parser.add_argument(
        "--commands",
        nargs="+",
        choices=list(COMMANDS),
        default=list(COMMANDS),
        metavar="NAME",
        help="with --only-commands: the commands to measure (quoted, as 'plot br'; default all)",
    )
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
    if args.only_compare and args.only_commands:
        parser.error("--only-compare and --only-commands measure complementary parts; give one")
    if args.compare_methods is not None and not args.only_compare:
        parser.error(
            "--compare-methods chooses among the rows with --only-compare (the others keep their record)"
        )
    if args.commands != list(COMMANDS) and not args.only_commands:
        parser.error(
            "--commands chooses among the commands with --only-commands (the others keep their record)"
        )
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse(argv)
    results, row_results = runs(args)
    compare_sizes = sorted({r["n"] for r in row_results})
    sizes = sorted({r["n"] for r in results})
    stages = fitted_stages(results, sizes) | compare_row_stages(row_results, compare_sizes)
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
            else f"{got[n]['wall_s']:.1f} (exit 1)"
            if got[n]["returncode"] == 1
            else f"past {got[n]['wall_s']:.0f} s"
            if got[n]["returncode"] is None
            else f"exit {got[n]['returncode']}"
            for n in sizes
        ]
        rows.append([name, *cells, "" if s is None else f"{s['exponent']:.2f}", first_refused(name)])
    rows.append(
        ["compare (default rows, 3 repeats)", *["by row" for _ in sizes], "", first_refused("compare")]
    )
    columns = ["command", *[f"n = {n} (s)" for n in sizes], "growth exponent", "refused from n ="]
    write_record(
        args.json,
        command="python benchmarks/bench_commands.py",
        tables={
            "commands": data_table(
                columns, rows, caption="Commands that run many solves, each a whole process, cache off"
            ),
            "compare": data_table(
                ["method", "backend", *[f"n = {n} (s)" for n in compare_sizes]],
                compare_table(row_results, compare_sizes),
                caption="Each row of ccgame compare alone: its untimed run (build, solve, certificate) "
                "and one timed repeat",
            ),
        },
        results={"commands": results, "compare_rows": row_results},
    )
    print(f"wrote {args.json}")
    for row in rows:
        print("  ".join(row))


if __name__ == "__main__":
    main()
