"""Run the commands the documentation shows and record their output, so that no output is typed by hand.

Each entry of :data:`TRANSCRIPTS` is run in order, as a user would type it at
the repository's root, in a scratch directory that holds a link to
``examples/`` (so files the commands write, such as a sweep's ``s.csv``, land
there and not in the tree).  ``ccgame`` runs this tree's ``nash.cli.main``
with the Python running this script.  Each output (stdout and stderr, in
order, after a ``$ command`` line) goes to ``docs/data/transcripts/<name>.txt``;
``docs/data/transcripts/transcripts.json`` records every command, its exit
status, wall time, machine and date (a record of ``benchmarks/stamp.py``; each
command keeps its own stamp, so ``--only`` re-runs part of the list).  The site shows them with ``.. ccgame-transcript:: NAME``;
README's first solve is copied from ``solve_scalar`` between its
``<!-- transcript: solve_scalar -->`` markers.

Run:  python docs/generate_transcripts.py [--only NAME ...]     (a few minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.stamp import machine_stamp, write_record

OUT = ROOT / "docs" / "data" / "transcripts"
INDEX = OUT / "transcripts.json"
README = ROOT / "README.md"
#: (name, command line), run in this order (the surface plot reads the sweep's file).
TRANSCRIPTS: list[tuple[str, str]] = [
    ("help", "ccgame --help"),
    ("solve_scalar", "ccgame solve examples/scalar.toml"),
    ("check_scalar", "ccgame check examples/scalar.toml"),
    ("eval_scalar", "ccgame eval examples/scalar.toml --p 0.4 --q 0.5"),
    ("eval_outside", "ccgame eval examples/scalar.toml --p 0.95 --q 0.5"),
    ("eval_bad_probability", "ccgame eval examples/scalar.toml --p 1.5 --q 0.5"),
    ("br_scalar", "ccgame br examples/scalar.toml --player 2 --against 0.3921273347"),
    ("br_none", "ccgame br examples/scalar.toml --player 2 --against 1"),
    ("solve_pursuit_evasion", "ccgame solve examples/pursuit_evasion.toml"),
    ("solve_pgd", "ccgame solve examples/scalar.toml --method pgd"),
    ("gradient_scalar", "ccgame gradient examples/scalar.toml --p 0.3 --q 0.6"),
    ("compare_scalar", "ccgame compare examples/scalar.toml"),
    (
        "simulate_scalar",
        "ccgame simulate examples/scalar.toml --horizon 500 --paths 200 --substeps 4 --seed 11",
    ),
    (
        "sweep_scalar",
        ("ccgame sweep examples/scalar.toml --param lambda11=5:45:41 --param lambda22=5:45:41 --out s.csv"),
    ),
    ("plot_surface", "ccgame plot surface s.csv --out s.png"),
    ("efficiency_scalar", "ccgame analyse efficiency examples/scalar.toml"),
    ("no_equilibrium", "ccgame analyse no-equilibrium examples/no_equilibrium.toml"),
    ("design_rates", "ccgame design examples/scalar.toml --target-rates 0.5,0.5"),
    ("design_cost", "ccgame design examples/scalar.toml --cost E=1,rate1=20,rate2=20"),
    ("eval_periodic", "ccgame eval examples/scalar.toml --policy periodic --period1 3 --period2 3"),
    (
        "eval_periodic_apart",
        "ccgame eval examples/scalar.toml --policy periodic --period1 3 --period2 3 --offset2 1",
    ),
    (
        "eval_pe_periodic",
        "ccgame eval examples/pursuit_evasion.toml --policy periodic --period1 9 --period2 9",
    ),
    (
        "eval_pe_periodic_apart",
        "ccgame eval examples/pursuit_evasion.toml --policy periodic --period1 9 --period2 9 --offset2 4",
    ),
    ("eval_mixed_classes", "ccgame eval examples/scalar.toml --policy1 periodic --period1 2 --q 0.5"),
    ("eval_periodic_outside", "ccgame eval examples/scalar.toml --policy2 periodic --period2 2 --p 0.99"),
    (
        "eval_periodic_bad",
        "ccgame eval examples/scalar.toml --policy periodic --period1 2 --period2 3 --offset1 2",
    ),
    ("eval_threshold_exact", "ccgame eval examples/scalar.toml --policy1 threshold --delta1 0.3 --q 0"),
    (
        "eval_threshold_simulated",
        "ccgame eval examples/scalar.toml --policy threshold --delta1 0.3 --delta2 0.4 --seed 1",
    ),
    ("eval_threshold_never", "ccgame eval examples/scalar.toml --policy threshold --delta1 inf --delta2 0"),
    ("eval_threshold_bad", "ccgame eval examples/scalar.toml --policy threshold --delta1 -1 --delta2 0.4"),
    ("solve_scalar_periodic", "ccgame solve examples/scalar.toml --policy periodic"),
    ("solve_pursuit_evasion_periodic", "ccgame solve examples/pursuit_evasion.toml --policy periodic"),
    ("solve_scalar_periodic_bernoulli", "ccgame solve examples/scalar.toml --policy1 periodic"),
    ("solve_scalar_bernoulli_periodic", "ccgame solve examples/scalar.toml --policy2 periodic"),
    (
        "solve_pursuit_evasion_periodic_bernoulli",
        "ccgame solve examples/pursuit_evasion.toml --policy1 periodic",
    ),
    (
        "solve_pursuit_evasion_bernoulli_periodic",
        "ccgame solve examples/pursuit_evasion.toml --policy2 periodic",
    ),
    ("solve_scalar_threshold", "ccgame solve examples/scalar.toml --policy threshold"),
    ("solve_pursuit_evasion_threshold", "ccgame solve examples/pursuit_evasion.toml --policy threshold"),
    ("analyse_policies_scalar", "ccgame analyse policies examples/scalar.toml"),
    ("analyse_policies_pursuit_evasion", "ccgame analyse policies examples/pursuit_evasion.toml"),
    ("solve_periodic_too_long", "ccgame solve examples/scalar.toml --policy periodic --max-period 100000"),
    ("tradeoff_scalar", "ccgame plot tradeoff examples/scalar.toml --out tradeoff.png"),
    ("tradeoff_pursuit_evasion", "ccgame plot tradeoff examples/pursuit_evasion.toml --out tradeoff.png"),
    ("solve_formation", "ccgame solve examples/formation_30.toml"),
    ("make_formation_120", "python examples/make_formation.py 120 --out formation_120.toml"),
    ("solve_too_large", "ccgame solve formation_120.toml"),
    ("solve_screen_paced", "ccgame solve examples/formation_30.toml --screen 301"),
]
CCGAME = [sys.executable, "-c", "import sys; from nash.cli.main import main; sys.exit(main())"]
TIMEOUT_S = 1200


def argv_of(command: str) -> list[str]:
    words = shlex.split(command)
    if words[0] == "ccgame":
        return CCGAME + words[1:]
    if words[0] == "python":
        return [sys.executable, *words[1:]]
    raise ValueError(f"a transcript runs ccgame or python, got {command!r}")


def run(name: str, command: str, cwd: Path) -> dict:
    """Run one command in ``cwd``; write its transcript; return its exit status and wall time."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "COLUMNS": "96"}
    t0 = time.perf_counter()
    proc = subprocess.run(
        argv_of(command),
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    wall = time.perf_counter() - t0
    (OUT / f"{name}.txt").write_text(f"$ {command}\n{proc.stdout}", encoding="utf-8")
    print(f"{name}: {command}: exit {proc.returncode}, {wall:.1f} s", flush=True)
    return {
        "command": command,
        "exit_status": proc.returncode,
        "wall_time_s": round(wall, 3),
        "stamp": machine_stamp(),
    }


def update_readme(name: str = "solve_scalar") -> bool:
    """Copy one transcript into README between its markers; True if README has them."""
    text = README.read_text(encoding="utf-8")
    pattern = re.compile(
        rf"(<!-- transcript: {name} -->\n```console\n).*?(```\n<!-- end transcript -->)", re.DOTALL
    )
    if not pattern.search(text):
        return False
    body = (OUT / f"{name}.txt").read_text(encoding="utf-8")
    README.write_text(pattern.sub(lambda m: m.group(1) + body + m.group(2), text), encoding="utf-8")
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--only", nargs="+", default=None, metavar="NAME", help="run only these (in the list's order)"
    )
    args = ap.parse_args(argv)
    known = {name for name, _ in TRANSCRIPTS}
    unknown = set(args.only or ()) - known
    if unknown:
        raise SystemExit(f"unknown transcripts {sorted(unknown)}; known: {sorted(known)}")
    OUT.mkdir(parents=True, exist_ok=True)
    old = json.loads(INDEX.read_text(encoding="utf-8")).get("results", {}) if INDEX.exists() else {}
    results = {k: v for k, v in old.items() if k in known}
    with tempfile.TemporaryDirectory(prefix="ccgame-transcripts-") as tmp:
        (Path(tmp) / "examples").symlink_to(ROOT / "examples")
        for name, command in TRANSCRIPTS:
            if (
                args.only is None
                or name in args.only
                or name == "sweep_scalar"
                and "plot_surface" in args.only
            ):
                results[name] = run(name, command, Path(tmp))
    for stale in OUT.glob("*.txt"):
        if stale.stem not in known:
            stale.unlink()
    ordered = {name: results[name] for name, _ in TRANSCRIPTS if name in results}
    write_record(INDEX, command="python docs/generate_transcripts.py", tables={}, results=ordered)
    if update_readme():
        print("README.md: first solve updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
