"""Simulate the closed loop at both paper examples' certified equilibria, seeded.

For the scalar game and pursuit–evasion (``G = 4·I₂`` assumed) the script
solves for the certified equilibrium and runs :func:`model.simulate` there —
200 paths over 500 s, 4 fine steps per scheduling step ``h``, seed 11, as
``ccgame simulate GAME --horizon 500 --paths 200 --substeps 4 --seed 11``
does — and prints each player's analytic cost beside the simulated one with
its 99 % confidence interval, and the transmission rates beside ``1 − p``
and ``1 − q``.  The simulation is seeded, so every run prints the same
numbers on the same machine and library versions.

Run:  python examples/simulate_paper.py [--horizon 500] [--paths 200] [--substeps 4] [--seed 11] [--json FILE]

``--json FILE`` also writes the table as a stamped data record (machine and
date), the one the documentation's "Simulation" page renders
(``docs/data/simulate_paper.json``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from model import load_game, simulate
from nash import solve

HERE = Path(__file__).resolve().parent
GAMES = (("scalar", "scalar.toml"), ("pursuit-evasion", "pursuit_evasion.toml"))
COLUMNS = (
    "example",
    "J1 analytic",
    "J1 simulated [99% CI]",
    "J2 analytic",
    "J2 simulated [99% CI]",
    "rates (expected)",
    "time (s)",
)


def run(horizon: float, paths: int, substeps: int, seed: int) -> list[dict]:
    """Simulate each example at its certified equilibrium; one record per example."""
    rows = []
    for name, file in GAMES:
        game = load_game(HERE / file)
        eq = next(e for e in solve(game).equilibria if e.certified)
        sim = simulate(
            game, eq.p, eq.q, horizon=horizon, paths=paths, substeps=substeps, seed=seed, progress=False
        )
        rows.append({"example": name, "game": f"examples/{file}", **sim.to_dict()})
    return rows


def table_rows(rows: list[dict]) -> list[list[str]]:
    """The cells of the simulation table (see :data:`COLUMNS`)."""
    out = []
    for r in rows:
        out.append(
            [
                r["example"],
                f"{r['J1']:.3f}",
                f"{r['J1_mc']:.3f} [{r['J1_ci'][0]:.3f}, {r['J1_ci'][1]:.3f}]",
                f"{r['J2']:.3f}",
                f"{r['J2_mc']:.3f} [{r['J2_ci'][0]:.3f}, {r['J2_ci'][1]:.3f}]",
                f"{r['rate1']:.4f} ({r['expected_rate1']:.4f}), {r['rate2']:.4f} ({r['expected_rate2']:.4f})",
                f"{r['wall_time_s']:.1f}",
            ]
        )
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=500.0, help="seconds (default 500)")
    ap.add_argument("--paths", type=int, default=200, help="paths (default 200)")
    ap.add_argument("--substeps", type=int, default=4, help="fine steps per scheduling step (default 4)")
    ap.add_argument("--seed", type=int, default=11, help="seed (default 11)")
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write the table as a stamped data record"
    )
    args = ap.parse_args(argv)
    rows = run(args.horizon, args.paths, args.substeps, args.seed)
    for r in rows:
        inside = [r[f"J{k}_ci"][0] <= r[f"J{k}"] <= r[f"J{k}_ci"][1] for k in (1, 2)]
        print(
            f"{r['example']} at (p*, q*) = ({r['p']:.6f}, {r['q']:.6f}): {r['paths']} paths over "
            f"{r['horizon']:g} s (burn-in {r['burn_in']:g} s), seed {r['seed']}"
        )
        for k, ok in zip((1, 2), inside):
            lo, hi = r[f"J{k}_ci"]
            print(
                f"  J{k}: analytic {r[f'J{k}']:.4f}   simulated {r[f'J{k}_mc']:.4f}   99% CI [{lo:.4f}, {hi:.4f}]"
                f"   analytic value {'inside' if ok else 'OUTSIDE'} the interval"
            )
        print(
            f"  transmissions per step: player 1 {r['rate1']:.4f} (expected {r['expected_rate1']:.4f}), "
            f"player 2 {r['rate2']:.4f} (expected {r['expected_rate2']:.4f}); {r['wall_time_s']:.1f} s"
        )
    if args.json:
        sys.path.insert(0, str(HERE.parent))
        from benchmarks.stamp import data_table, write_record

        caption = (
            f"Closed loop at the certified equilibria: {args.paths} paths over {args.horizon:g} s, "
            f"h/{args.substeps} fine steps, seed {args.seed}."
        )
        command = (
            f"python examples/simulate_paper.py --horizon {args.horizon:g} --paths {args.paths} "
            f"--substeps {args.substeps} --seed {args.seed}"
        )
        write_record(
            args.json,
            command=command,
            tables={"simulation": data_table(COLUMNS, table_rows(rows), caption)},
            results=rows,
        )
    return rows


if __name__ == "__main__":
    main()
