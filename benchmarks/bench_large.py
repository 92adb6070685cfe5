"""Large games: what each stage of the pipeline costs, and what every command does at n = 700.

Two parts:

1. **Stage costs**, written to ``model/data/measured_costs.json``, from which the command line
   predicts a command's time and refuses one over the limit (:mod:`model.budget`).  On the
   seeded formation ring (``examples/make_formation.py``) at ``--sizes`` (default 200, 400,
   700), in this process with the disk cache off: reading the TOML file (per megabyte), the
   saddle point, the error model, the rest of the well-posedness report; a structured
   evaluation of the costs at n = 50 and 100; the Monte Carlo at n = 50, 100 and 200 (per
   path and fine step).  The certified solve's cost comes from ``docs/data/bench_families.json``
   and ``docs/data/bench_families_large.json`` (``benchmarks/bench_families.py``): the
   whole-process time of the slowest family at the largest size where every family was measured,
   and the largest exponent of a family fitted from there up.  Each stage's exponent is the least-squares slope of
   log time against log n, and at least 3 for the stages of dense linear algebra (saddle point,
   error model, report), whose fit over these sizes comes out lower while the BLAS warms up.
2. **Every command at n = 700** (``--commands``), each as a whole process (``python -m ccgame``,
   cache off), with its wall time, exit status and first line: an answer, or a refusal with
   the measured prediction, within the 30 s limit.

Run:  python benchmarks/bench_large.py --commands        (about 3 minutes on 2 cores)

The stage costs go to ``model/data/measured_costs.json``, the record (both parts) to
``docs/data/bench_large.json`` (``--json`` for another file).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["CCGAME_NO_CACHE"] = "1"
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, machine_stamp, stamp_line, write_record
from examples.make_formation import formation_game
from model import cost_model, discretize, load_game, saddle_point, simulate, well_posedness
from model.budget import MEASURED_COSTS, TIME_LIMIT_S
from model.cache import CACHE

#: The commands run at n = 700, with their arguments after the game file.
COMMANDS: dict[str, list[str]] = {
    "check": ["check", "{game}"],
    "eval": ["eval", "{game}", "--p", "0.5", "--q", "0.5"],
    "solve": ["solve", "{game}"],
    "br": ["br", "{game}", "--player", "1", "--against", "0.5"],
    "gradient": ["gradient", "{game}", "--p", "0.5", "--q", "0.5"],
    "compare": ["compare", "{game}"],
    "simulate": ["simulate", "{game}", "--p", "0.5", "--q", "0.5"],
    "sweep": ["sweep", "{game}", "--param", "lambda11=20:30:3", "--out", "{tmp}/sweep.csv"],
    "plot": ["plot", "br", "{game}", "--out", "{tmp}/br.png"],
    "analyse": ["analyse", "efficiency", "{game}"],
    "design": ["design", "{game}", "--target-rates", "0.5,0.5"],
}


#: Stages of dense linear algebra, predicted with an exponent of at least 3.
DENSE_STAGES = ("saddle_point", "error_model", "well_posedness")


def timed(f, *args, **kwargs) -> float:
    t0 = time.perf_counter()
    f(*args, **kwargs)
    return time.perf_counter() - t0


def fit(sizes: list[float], seconds: list[float]) -> float:
    """The least-squares slope of log seconds against log size."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def stage(what: str, sizes: list[float], seconds: list[float], units: float = 1.0) -> dict:
    return {
        "what": what,
        "n_ref": sizes[-1],
        "seconds": seconds[-1],
        "exponent": fit(sizes, seconds),
        "units": units,
        "measured": {"sizes": sizes, "seconds": seconds},
    }


def pipeline_stages(sizes: list[int], tmp: Path) -> dict[str, dict]:
    load_mb, load_s, saddle_s, error_s, report_s = [], [], [], [], []
    for n in sizes:
        path = tmp / f"formation_{n}.toml"
        path.write_text(formation_game(n).to_toml())
        CACHE.clear()
        t0 = time.perf_counter()
        game = load_game(path)
        load_s.append(time.perf_counter() - t0)
        load_mb.append(path.stat().st_size / 1e6)
        saddle_s.append(timed(saddle_point, game))
        error_s.append(timed(discretize, game))
        report_s.append(timed(well_posedness, game))  # the saddle point is cached: the rest of the report
        print(
            f"n = {n}: load {load_s[-1]:.2f} s ({load_mb[-1]:.3g} MB), saddle point {saddle_s[-1]:.2f} s, "
            f"error model {error_s[-1]:.2f} s, rest of the report {report_s[-1]:.2f} s",
            flush=True,
        )
    out = {
        "load": stage("reading a formation game's TOML file", load_mb, load_s),
        "saddle_point": stage("the saddle point", list(map(float, sizes)), saddle_s),
        "error_model": stage("the error model", list(map(float, sizes)), error_s),
        "well_posedness": stage("the rest of the well-posedness report", list(map(float, sizes)), report_s),
    }
    out["load"]["exponent"] = 1.0  # reading is linear in the bytes; the fit is kept in "measured"
    out["load"]["measured"]["fitted_exponent"] = fit(load_mb, load_s)
    for name in DENSE_STAGES:
        # Dense factorisations and products: O(n^3).  Below n ~ 1000 the fit comes out lower (the
        # BLAS is not yet at full speed), which would under-predict the sizes the limit refuses.
        out[name]["measured"]["fitted_exponent"] = out[name]["exponent"]
        out[name]["exponent"] = max(out[name]["exponent"], 3.0)
    return out


def evaluation_stage(sizes: list[int]) -> dict:
    seconds = []
    for n in sizes:
        game = formation_game(n)
        CACHE.clear()
        saddle_point(game)
        discretize(game)
        t0 = time.perf_counter()
        cm = cost_model(game)
        cm.evaluate(0.5, 0.5)
        seconds.append(time.perf_counter() - t0)
        print(f"n = {n}: cost graphs and one evaluation {seconds[-1]:.2f} s", flush=True)
    return stage("building the cost graphs and one evaluation", list(map(float, sizes)), seconds)


def simulate_stage(sizes: list[int], paths: int = 20, horizon: float = 20.0, substeps: int = 4) -> dict:
    simulate(formation_game(4), 0.5, 0.5, horizon=1.0, paths=2, progress=False)  # compile the kernel
    seconds = []
    for n in sizes:
        game = formation_game(n)
        CACHE.clear()
        saddle_point(game)
        discretize(game)
        seconds.append(
            timed(simulate, game, 0.5, 0.5, horizon=horizon, paths=paths, substeps=substeps, progress=False)
        )
        print(f"n = {n}: Monte Carlo {seconds[-1]:.2f} s", flush=True)
    units = paths * substeps * round(horizon / 0.01)
    return stage(
        f"a Monte Carlo run of {paths} paths x {units // paths} fine steps",
        list(map(float, sizes)),
        seconds,
        units=float(units),
    )


def solve_stage(records: list[Path]) -> dict:
    """The certified solve, by the slowest family: the reference is the largest size at which every
    family (at least three) was measured and its time the slowest of them; the exponent is the
    largest of the families measured at two sizes from there up (each fitted on its own), so that
    the prediction does not under-state a slow family."""
    by_family: dict[str, dict[int, float]] = {}
    for record in records:
        if not record.exists():
            continue
        for r in json.loads(record.read_text())["results"]:
            if r.get("outcome") == "solved" and r.get("certified"):
                by_family.setdefault(r["family"], {})[int(r["n"])] = float(r["wall_s"])
    by_n: dict[int, list[float]] = {}
    for times in by_family.values():
        for n, t in times.items():
            by_n.setdefault(n, []).append(t)
    full = [n for n, ts in by_n.items() if len(ts) == len(by_family) >= 3]
    if not full:
        raise SystemExit(
            f"{records}: certified solves of all (at least three) families at one size are needed"
        )
    n_ref = max(full)
    fits = {}
    for family, times in by_family.items():
        sizes = sorted(n for n in times if n >= n_ref)
        if len(sizes) >= 2:
            fits[family] = stage(family, list(map(float, sizes)), [times[n] for n in sizes])
    if not fits:  # nothing measured above the reference: each family over its two largest sizes
        for family, times in by_family.items():
            sizes = sorted(times)[-2:]
            if len(sizes) == 2:
                fits[family] = stage(family, list(map(float, sizes)), [times[n] for n in sizes])
    if not fits:
        raise SystemExit(f"{records}: certified solves at two sizes are needed")
    steepest = max(fits, key=lambda f: fits[f]["exponent"])
    slowest = max(by_family, key=lambda f: by_family[f].get(n_ref, -math.inf))
    out = dict(fits[steepest])
    out.update(
        what=f"a certified solve of the slowest benchmarked family ({slowest}; growth of {steepest})",
        n_ref=float(n_ref),
        seconds=by_family[slowest][n_ref],
    )
    return out


def run_command(argv: list[str], timeout: float, keep_stdout: bool = False) -> dict:
    env = dict(os.environ, CCGAME_NO_CACHE="1", PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    t0 = time.perf_counter()
    # A session of its own, so that a run past its timeout is killed with every process it started
    # (a sweep's pool, forked copies), not only the command itself.
    proc = subprocess.Popen(
        [sys.executable, "-m", "ccgame", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return {"wall_s": time.perf_counter() - t0, "returncode": None, "first_line": f"past {timeout:g} s"}
    wall = time.perf_counter() - t0
    text = (stdout if proc.returncode == 0 else stderr).strip().splitlines()
    got = {
        "wall_s": wall,
        "returncode": proc.returncode,
        "first_line": (text or [""])[0][:300],
        "traceback": "Traceback (most recent call last)" in stderr,
    }
    return got | {"stdout": stdout} if keep_stdout else got


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 400, 700])
    parser.add_argument(
        "--families",
        type=Path,
        nargs="+",
        default=[DATA_DIR / "bench_families.json", DATA_DIR / "bench_families_large.json"],
        help="records of benchmarks/bench_families.py the certified solve's cost comes from",
    )
    parser.add_argument("--commands", action="store_true", help="also run every command at n = 700")
    parser.add_argument("--json", type=Path, default=DATA_DIR / "bench_large.json")
    parser.add_argument("--costs", type=Path, default=MEASURED_COSTS)
    args = parser.parse_args(argv)
    command = "python benchmarks/bench_large.py" + (" --commands" if args.commands else "")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        stages = pipeline_stages(args.sizes, tmp)
        stages["evaluation"] = evaluation_stage([50, 100])
        stages["simulate"] = simulate_stage([50, 100, 200])
        stages["certified_solve"] = solve_stage(args.families)
        stamp = machine_stamp()
        # The commands measured whole (benchmarks/bench_commands.py) are kept as they are.
        if args.costs.exists():
            kept = json.loads(args.costs.read_text()).get("stages", {})
            stages |= {k: v for k, v in kept.items() if k.startswith("command:")}
        args.costs.parent.mkdir(parents=True, exist_ok=True)
        args.costs.write_text(
            json.dumps({"machine": stamp_line(stamp), "command": command, "stages": stages}, indent=1) + "\n"
        )
        print(f"wrote {args.costs}")
        rows = [
            [name, s["what"], f"{s['n_ref']:g}", f"{s['seconds']:.3g}", f"{s['exponent']:.2f}"]
            for name, s in stages.items()
        ]
        tables = {
            "stages": data_table(
                ["stage", "what was timed", "largest size (n, or MB)", "seconds there", "growth exponent"],
                rows,
                caption="Measured stage costs, from which the command line predicts a command's time",
            )
        }
        results: dict = {"stages": stages}
        if args.commands:
            n = args.sizes[-1]
            path = tmp / f"formation_{n}.toml"
            runs = {}
            for name, template in COMMANDS.items():
                cmd = [a.format(game=path, tmp=tmp) for a in template]
                runs[name] = run_command(cmd, timeout=10 * TIME_LIMIT_S)
                r = runs[name]
                print(f"ccgame {name}: {r['wall_s']:.1f} s, exit {r['returncode']}: {r['first_line'][:120]}")
            results["commands"] = {"n": n, "runs": runs}
            tables["commands"] = data_table(
                [
                    "command",
                    "wall (s)",
                    "exit",
                    "answer or refusal (first line)",
                    f"within {TIME_LIMIT_S:g} s",
                ],
                [
                    [
                        f"ccgame {name}",
                        f"{r['wall_s']:.1f}",
                        str(r["returncode"]),
                        r["first_line"].replace(str(tmp) + "/", ""),
                        "yes" if r["wall_s"] <= TIME_LIMIT_S else "no",
                    ]
                    for name, r in runs.items()
                ],
                caption=f"Every command on the formation ring with n = {n}, each a whole process with the cache off",
            )
    write_record(args.json, command=command, tables=tables, results=results)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
