"""Every command within the time limit: each command, with the options that drive its work, on several families and sizes.

Not a test.  The command line promises that every command answers, or refuses with its measured
estimate, within the time limit (30 s, :data:`model.budget.TIME_LIMIT_S`) at any n.  This
benchmark tries that promise as a new user would: each case below is run as a whole process
(``python -m ccgame``, the disk cache off) on seeded games of ``benchmarks/bench_families.py``
at each size, and each run is classed by its exit status and its time:

* ``answer``: exit 0 or 1 (1: an honest negative, e.g. no certified equilibrium) within the limit;
* ``refused``: exit 2 with the refusal of :mod:`model.budget` (``would take about``, ``out of
  reach``, ``too large``) within the limit;
* ``error``: exit 2 with another one-line message within the limit (shown, to be read);
* ``over``: past the limit, answered or not (the run is killed at ``--timeout``);
* ``batch``: a sweep past the limit or killed: a batch job as long as the grid asked for, not held
  to the limit (only a sweep whose single point would pass it is refused);
* ``crash``: any other exit status, or a traceback on stderr.

Each case varies the option that sets its work (``--points``, ``--grid``, ``--paths``,
``--steps``, ``--max-period``, ``--horizon``, ``--screen``, ``--starts``, ``--truncation``,
``--sigma``, ``--method``) at its default and at a large value, so that a refusal that follows
the game's size but not the options would show as ``over``.

Run:  python benchmarks/bench_limits.py --families ring                  (about 25 minutes on 2 cores)
      python benchmarks/bench_limits.py --sizes 10 --families ring       (about 5 minutes)
      python benchmarks/bench_limits.py --cases 'plot br*'               (cases by shell pattern)

The record goes to ``docs/data/bench_limits.json`` (``--json`` for another file), a stamped
record (``benchmarks/stamp.py``); ``--resume`` keeps the runs already in it.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.bench_families import FAMILIES, family_game
from benchmarks.bench_large import run_command
from benchmarks.stamp import DATA_DIR, data_table, write_record
from model.budget import TIME_LIMIT_S
from nash.cli.main import UNCLOCKED

#: Each case: its name and its arguments, ``{game}`` the game file and ``{tmp}`` a scratch folder.
CASES: dict[str, list[str]] = {
    "check": ["check", "{game}"],
    "eval": ["eval", "{game}", "--p", "0.5", "--q", "0.5"],
    "eval exact-symbolic": ["eval", "{game}", "--p", "0.5", "--q", "0.5", "--sigma", "exact-symbolic"],
    "eval truncated 5000": [
        "eval",
        "{game}",
        "--p",
        "0.9",
        "--q",
        "0.9",
        "--sigma",
        "truncated",
        "--truncation",
        "5000",
    ],
    "eval periodic": ["eval", "{game}", "--policy", "periodic", "--period1", "3", "--period2", "4"],
    "eval periodic 60": ["eval", "{game}", "--policy", "periodic", "--period1", "60", "--period2", "47"],
    "eval threshold": ["eval", "{game}", "--policy", "threshold", "--delta1", "3", "--delta2", "3"],
    "eval threshold paths 100000": [
        "eval",
        "{game}",
        "--policy",
        "threshold",
        "--delta1",
        "3",
        "--delta2",
        "3",
        "--paths",
        "100000",
    ],
    "solve": ["solve", "{game}"],
    "solve exhaustive": ["solve", "{game}", "--method", "exhaustive"],
    "solve iterative": ["solve", "{game}", "--method", "iterative"],
    "solve pgd": ["solve", "{game}", "--method", "pgd"],
    "solve mcp-newton": ["solve", "{game}", "--method", "mcp-newton"],
    "solve screen 301 starts 50": ["solve", "{game}", "--screen", "301", "--starts", "50"],
    "solve exhaustive grid 2001": ["solve", "{game}", "--method", "exhaustive", "--option", "grid=2001"],
    "solve periodic": ["solve", "{game}", "--policy", "periodic"],
    "solve periodic max-period 200": ["solve", "{game}", "--policy", "periodic", "--max-period", "200"],
    "solve policy2 periodic": ["solve", "{game}", "--policy2", "periodic"],
    "solve threshold": ["solve", "{game}", "--policy", "threshold"],
    "solve threshold paths 100": ["solve", "{game}", "--policy", "threshold", "--paths", "100"],
    "br": ["br", "{game}", "--player", "1", "--against", "0.5"],
    "br newton": ["br", "{game}", "--player", "2", "--against", "0.5", "--method", "newton"],
    "br pgd": ["br", "{game}", "--player", "1", "--against", "0.5", "--method", "pgd"],
    "gradient": ["gradient", "{game}", "--p", "0.5", "--q", "0.5"],
    "gradient expr": ["gradient", "{game}", "--p", "0.5", "--q", "0.5", "--expr"],
    "gradient codegen": ["gradient", "{game}", "--p", "0.5", "--q", "0.5", "--codegen", "{tmp}/c"],
    "compare": ["compare", "{game}"],
    "compare repeat 20": ["compare", "{game}", "--repeat", "20"],
    "simulate": ["simulate", "{game}", "--p", "0.5", "--q", "0.5"],
    "simulate paths 2000 horizon 1000": [
        "simulate",
        "{game}",
        "--p",
        "0.5",
        "--q",
        "0.5",
        "--paths",
        "2000",
        "--horizon",
        "1000",
    ],
    "simulate periodic": ["simulate", "{game}", "--policy1", "periodic", "--period1", "3", "--q", "0.5"],
    "sweep": ["sweep", "{game}", "--param", "lambda11=20:30:3", "--out", "{tmp}/sweep.csv", "--overwrite"],
    "sweep 2-D 400 points": [
        "sweep",
        "{game}",
        "--param",
        "lambda11=10:40:20",
        "--param",
        "lambda22=10:40:20",
        "--out",
        "{tmp}/sweep2.csv",
        "--overwrite",
    ],
    "design": ["design", "{game}", "--target-rates", "0.5,0.5"],
    "design cost": ["design", "{game}", "--cost", "J1=1,J2=1", "--max-iter", "200"],
    "plot br": ["plot", "br", "{game}", "--out", "{tmp}/br.png"],
    "plot br points 5001": ["plot", "br", "{game}", "--out", "{tmp}/br.png", "--points", "5001"],
    "plot landscape": ["plot", "landscape", "{game}", "--out", "{tmp}/landscape.png"],
    "plot landscape points 1001": ["plot", "landscape", "{game}", "--out", "{tmp}/l.png", "--points", "1001"],
    "plot trajectories": ["plot", "trajectories", "{game}", "--out", "{tmp}/trajectories.png"],
    "plot trajectories horizon 100000": [
        "plot",
        "trajectories",
        "{game}",
        "--out",
        "{tmp}/t.png",
        "--horizon",
        "100000",
    ],
    "plot tradeoff": ["plot", "tradeoff", "{game}", "--out", "{tmp}/tradeoff.png"],
    "plot tradeoff points 501 max-period 500": [
        "plot",
        "tradeoff",
        "{game}",
        "--out",
        "{tmp}/t.png",
        "--points",
        "501",
        "--max-period",
        "500",
    ],
    "analyse efficiency": ["analyse", "efficiency", "{game}"],
    "analyse efficiency grid 501 frontier 301 sweep": [
        "analyse",
        "efficiency",
        "{game}",
        "--grid",
        "501",
        "--frontier",
        "301",
        "--sweep",
        "0.25,0.5,1,2,4",
    ],
    "analyse no-equilibrium": ["analyse", "no-equilibrium", "{game}"],
    "analyse no-equilibrium points 1001": [
        "analyse",
        "no-equilibrium",
        "{game}",
        "--points",
        "1001",
        "--mixed-grids",
        "301",
    ],
    "analyse policies": ["analyse", "policies", "{game}"],
    "analyse policies paths 5000 steps 20000": [
        "analyse",
        "policies",
        "{game}",
        "--paths",
        "5000",
        "--steps",
        "20000",
    ],
}

#: Words of a refusal by the time or size guards (:mod:`model.budget`, the periodic ranges).
REFUSAL_WORDS = (
    "would take about",
    "would need about",
    "would pass the",
    "was not found within",
    "out of reach",
    "too large",
)
VERDICTS = ("answer", "refused", "error", "over", "batch", "crash")


def verdict(got: dict, limit: float) -> str:
    """The class of one run (see the module docstring)."""
    code = got["returncode"]
    if got.get("traceback") or code not in (None, 0, 1, 2):
        return "crash"
    if got.get("batch") and code in (None, 0, 1):
        return "batch"  # a sweep: a batch job as long as its grid, not held to the limit
    if code is None or got["wall_s"] > limit:
        return "over"
    if code in (0, 1):
        return "answer"
    return "refused" if any(w in got["first_line"] for w in REFUSAL_WORDS) else "error"


def save(path: Path, results: list[dict], command: str) -> dict[str, int]:
    """Write the record (every run; a table of the cases by family and size, each cell the wall
    time and the verdict; the tally of verdicts); return the tally."""
    columns = sorted({(r["family"], r["n"]) for r in results}, key=lambda c: (c[1], c[0]))
    by = {(r["case"], r["family"], r["n"]): r for r in results}
    cases = [c for c in CASES if any(k[0] == c for k in by)]
    rows = [
        [case]
        + [
            f"{by[case, f, n]['wall_s']:.1f} s {by[case, f, n]['verdict']}" if (case, f, n) in by else ""
            for f, n in columns
        ]
        for case in cases
    ]
    tally = {v: sum(r["verdict"] == v for r in results) for v in VERDICTS}
    worst = max((r for r in results if r["verdict"] != "batch"), key=lambda r: r["wall_s"], default=None)
    caption = (
        f"{len(results)} runs against the {TIME_LIMIT_S:g} s limit: "
        + ", ".join(f"{k} {v}" for k, v in tally.items())
        + (
            f"; the slowest (but a sweep) {worst['wall_s']:.1f} s, {worst['case']} at n = {worst['n']}"
            if worst
            else ""
        )
    )
    titles = ["case"] + [f"{f} n = {n}" for f, n in columns]
    write_record(
        path, command=command.strip(), tables={"runs": data_table(titles, rows, caption)}, results=results
    )
    return tally


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100])
    parser.add_argument(
        "--families", nargs="+", choices=FAMILIES, default=["ring", "chain-unstable", "sparse"]
    )
    parser.add_argument("--cases", nargs="+", default=["*"], help="cases by shell pattern (default all)")
    parser.add_argument(
        "--timeout", type=float, default=2.5 * TIME_LIMIT_S, help="seconds before a run is killed"
    )
    parser.add_argument("--json", type=Path, default=DATA_DIR / "bench_limits.json")
    parser.add_argument(
        "--resume", action="store_true", help="keep the runs already in --json, run the others"
    )
    args = parser.parse_args(argv)
    cases = [c for c in CASES if any(fnmatch.fnmatch(c, pat) for pat in args.cases)]
    if not cases:
        parser.error(f"--cases: no case matches {args.cases}; the cases are {list(CASES)}")
    command = "python benchmarks/bench_limits.py " + " ".join(argv if argv is not None else sys.argv[1:])
    results = json.loads(args.json.read_text())["results"] if args.resume and args.json.exists() else []
    done = {(r["case"], r["family"], r["n"]) for r in results}
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(scratch)
        for n in args.sizes:
            for family in args.families:
                game = tmp / f"{family}_{n}.toml"
                game.write_text(family_game(family, n).to_toml())
                for case in cases:
                    if (case, family, n) in done:
                        continue
                    got = run_command([a.format(game=game, tmp=tmp) for a in CASES[case]], args.timeout)
                    entry = {
                        "case": case,
                        "family": family,
                        "n": n,
                        **got,
                        "batch": CASES[case][0] in UNCLOCKED,
                    }
                    entry["verdict"] = verdict(entry, TIME_LIMIT_S)
                    results.append(entry)
                    code = "-" if got["returncode"] is None else got["returncode"]
                    print(
                        f"{case:45s} {family:15s} n = {n:4d}: {got['wall_s']:6.1f} s, exit {code}, "
                        f"{entry['verdict']:8s} {got['first_line'][:90]}",
                        flush=True,
                    )
                    save(args.json, results, command)
    tally = save(args.json, results, command)
    print(f"{len(results)} runs: " + ", ".join(f"{v} {k}" for k, v in tally.items()))
    worst = max(results, key=lambda r: r["wall_s"], default=None)
    if worst:
        print(f"slowest: {worst['case']} on {worst['family']} n = {worst['n']}, {worst['wall_s']:.1f} s")
    print(f"written {args.json}")


if __name__ == "__main__":
    main()
