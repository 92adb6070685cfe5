"""Certified solves of games we did not ship: rings, chains and random sparse couplings, stable and mildly unstable.

Not a test.  The n = 50 and n = 100 goals hold for a size, not for one game, so this benchmark
solves several seeded families of each size as a new user would: each game is written to a TOML
file and solved by ``ccgame solve FILE --json`` in a fresh process with the disk cache off
(``CCGAME_NO_CACHE=1``), so that every run pays the build.  Families (``A`` the drift, ``B1`` the
controller's input, ``B2 = 0.5 I[:, ::3]`` the disturbance's, ``G`` a seeded random noise input,
``h = 0.01``, the scalar example's prices):

* ``ring``: the shipped formation family (``examples/make_formation.py``), stable;
* ``chain`` / ``chain-unstable``: neighbour coupling ``c_i`` above and ``−c_i / 2`` below the
  diagonal, local modes ``−U(0.1, 0.5)`` (stable) or ``U(0.02, 0.15)`` (mildly unstable),
  ``B1 = I``;
* ``sparse`` / ``sparse-unstable``: about three random couplings ``N(0, 0.3²)`` per row on the
  same local modes, ``B1 = I``.

Per game: the whole process's wall time, its peak resident memory, and whether the equilibrium
was certified, beside the goal for its size (10 s at n = 50, 30 s at n = 100); and per family the
growth exponent of the wall time over the sizes run from n = 16 up.  A run past ``--timeout`` is
shown as such.

Run:  python benchmarks/bench_families.py                        (n = 50, about 1 minute on 2 cores)
      python benchmarks/bench_families.py --n 16 32 50 100       (about 8 minutes)

The results go to ``docs/data/bench_families.json`` (``--json`` for another file), a stamped
record (``benchmarks/stamp.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record
from examples.make_formation import formation_game
from model import Game

FAMILIES = ("ring", "chain", "chain-unstable", "sparse", "sparse-unstable")
GOALS = {50: 10.0, 100: 30.0}
#: The growth exponents are fitted over the sizes from this one up.
GROWTH_MIN_N = 16
COLUMNS = ["n", "family", "wall (s)", "peak mem (MiB)", "certified", "goal (s)", "verdict"]


def family_game(family: str, n: int, seed: int = 0) -> Game:
    """The seeded game of ``family`` with ``n`` states (see the module docstring)."""
    if family == "ring":
        return formation_game(n, seed)
    rng = np.random.default_rng(seed)
    unstable = family.endswith("unstable")
    A = np.diag(rng.uniform(0.02, 0.15, n) if unstable else -rng.uniform(0.1, 0.5, n))
    if family.startswith("chain"):
        c = rng.uniform(0.1, 0.4, n - 1)
        A += np.diag(c, 1) - 0.5 * np.diag(c, -1)
    else:
        mask = rng.random((n, n)) < 3.0 / n
        np.fill_diagonal(mask, False)
        A += mask * rng.normal(scale=0.3, size=(n, n))
    B2 = 0.5 * np.eye(n)[:, ::3]
    return Game(
        A=A,
        B1=np.eye(n),
        B2=B2,
        G=4.0 * rng.normal(size=(n, n)) / np.sqrt(n),
        Q=np.eye(n),
        R1=np.eye(n),
        R2=4.0 * np.eye(B2.shape[1]),
        lambda11=25.0,
        lambda12=17.0,
        lambda21=25.0,
        lambda22=15.0,
        h=0.01,
    )


def solve_in_a_process(path: Path, timeout: float) -> dict:
    """``ccgame solve PATH --json`` in a fresh process: wall time, its own peak memory, the outcome."""
    # The time limit is lifted: this measures the solves that the limit is predicted from.
    env = dict(os.environ, CCGAME_NO_CACHE="1", CCGAME_TIME_LIMIT="0", PYTHONPATH=str(ROOT))
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "ccgame", "solve", str(path), "--json"], stdout=out, stderr=err, env=env
        )
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            wall = time.perf_counter() - t0
            if pid:
                break
            if wall > timeout:
                proc.kill()
                os.wait4(proc.pid, 0)
                return {"wall_s": wall, "outcome": f"past {timeout:g} s", "certified": None}
            time.sleep(0.02)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    record = {
        "wall_s": wall,
        "peak_mib": usage.ru_maxrss / 1024.0,
        "returncode": os.waitstatus_to_exitcode(status),
    }
    if record["returncode"] != 0:
        record.update(outcome=(stderr.strip().splitlines() or ["?"])[-1][:200], certified=None)
        return record
    data = json.loads(stdout)
    eqs = data.get("equilibria", [])
    record.update(outcome="solved", certified=bool(eqs) and all(e.get("certified") for e in eqs))
    return record


def growth_exponents(results: list[dict]) -> dict[str, tuple[list[int], float]]:
    """Per family, the least-squares slope of log(wall time) against log(n) over the certified solves
    with ``n >= GROWTH_MIN_N`` (where there are at least two sizes)."""
    out = {}
    for family in FAMILIES:
        pts = [
            (r["n"], r["wall_s"])
            for r in results
            if r["family"] == family
            and r["n"] >= GROWTH_MIN_N
            and r["outcome"] == "solved"
            and r["certified"]
        ]
        if len({n for n, _ in pts}) >= 2:
            x, y = np.log([n for n, _ in pts]), np.log([t for _, t in pts])
            out[family] = (sorted(n for n, _ in pts), float(np.polyfit(x, y, 1)[0]))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[50], help="sizes (default 50)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per solve (default 300)")
    parser.add_argument(
        "--families", nargs="+", choices=FAMILIES, default=list(FAMILIES), help="families (default all)"
    )
    parser.add_argument("--json", type=Path, default=DATA_DIR / "bench_families.json")
    args = parser.parse_args(argv)
    rows, results = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.n:
            for family in args.families:
                path = Path(tmp) / f"{family}_{n}.toml"
                path.write_text(family_game(family, n).to_toml())
                r = solve_in_a_process(path, args.timeout)
                goal = GOALS.get(n)
                met = r["outcome"] == "solved" and r["certified"] and goal is not None and r["wall_s"] <= goal
                verdict = "met" if met else ("not met" if goal is not None else "")
                if r["outcome"] != "solved":
                    verdict = r["outcome"]
                results.append({"n": n, "family": family, "goal_s": goal, **r})
                rows.append(
                    [
                        n,
                        family,
                        f"{r['wall_s']:.1f}",
                        f"{r.get('peak_mib', float('nan')):.0f}",
                        "yes" if r["certified"] else "no",
                        "" if goal is None else f"{goal:g}",
                        verdict,
                    ]
                )
                print("  ".join(str(c) for c in rows[-1]), flush=True)
    table = data_table(COLUMNS, rows, caption="whole-process certified solves, cache off, one process each")
    tables = {"families": table}
    slopes = growth_exponents(results)
    if slopes:
        tables["growth"] = data_table(
            ["family", "sizes", "exponent"],
            [[f, ", ".join(str(n) for n in ns), f"{k:.2f}"] for f, (ns, k) in slopes.items()],
            caption=f"least-squares slope of log(wall time) against log(n), n >= {GROWTH_MIN_N}",
        )
        for f, (ns, k) in slopes.items():
            print(f"growth {f}: n^{k:.2f} over n = {ns}")
    command = "python benchmarks/bench_families.py --n " + " ".join(str(n) for n in args.n)
    if args.families != list(FAMILIES):
        command += " --families " + " ".join(args.families)
    write_record(args.json, command=command, tables=tables, results=results)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
