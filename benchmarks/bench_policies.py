"""Exact costs of scheduling-policy pairs against the floor, per step of the pair's period.

Not a test: timings on shared machines are noisy, so everything is measured in
one run and reported as ratios.

* **floor** — one Python call of the CasADi Function ``costs`` (``J1, J2,
  ∂J1/∂p, ∂J2/∂q``) at the Bernoulli equilibrium, as in ``bench_solvers.py``.
* **evaluation** — ``CostModel.evaluate_policies(policy1, policy2)`` for pairs
  of period ``L = 1 … 50``: periodic pairs in and out of phase, periodic
  against Bernoulli, and the Bernoulli pair at the equilibrium.  Each is the
  median (and the minimum) of ``--batches`` batches of calls, each batch about
  ``--batch-ms`` long.  Goal: at ``L <= 50`` and ``n <= 2``, at most 10 floors
  per step of the period, i.e. ``time / (L × floor) <= 10``.
* **game** — ``nash.solve(game, policy="periodic")`` (both players periodic,
  the default ranges) and ``policy=("periodic", "bernoulli")``, warm (graphs
  built), median of ``--game-repeat`` runs, in floors; beside it the
  Bernoulli game's own solve that it calls, and the enumeration's time per
  step of the evaluated pairs' periods (a counting run records how many pairs,
  and how many steps, the solve evaluated).

Run:  python benchmarks/bench_policies.py [--batches 7] [--batch-ms 20] [--game-repeat 3] [--json FILE]

The results go to ``docs/data/bench_policies.json`` (``--json`` for another
file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

from model import cost_model, load_game
from model.policies import Bernoulli, Periodic
from nash import solve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.stamp import DATA_DIR, data_table, write_record

EXAMPLES = {
    "scalar": ROOT / "examples" / "scalar.toml",
    "pursuit-evasion": ROOT / "examples" / "pursuit_evasion.toml",
}
#: Floors per step of the period an exact evaluation may take, at L <= GOAL_MAX_L and n <= GOAL_MAX_N.
GOAL_FLOORS_PER_STEP = 10.0
GOAL_MAX_L = 50
GOAL_MAX_N = 2
GOAL_TEXT = (
    f"exact evaluation at L <= {GOAL_MAX_L}, n <= {GOAL_MAX_N}: "
    f"at most {GOAL_FLOORS_PER_STEP:g} floors per step of the period"
)
#: The games of scheduling classes timed, by the ``policy`` argument of ``nash.solve``.
GAMES = ("periodic", ("periodic", "bernoulli"))


def policy_pairs(p: float, q: float) -> list[tuple]:
    """The pairs timed: periodic in and out of phase, mixed classes, the Bernoulli pair at ``(p, q)``."""
    return [  # at the scalar example, periodic(50) in antiphase is outside D (its evaluation stops at rho)
        (Periodic(1), Periodic(1)),
        (Bernoulli(p), Bernoulli(q)),
        (Periodic(2), Periodic(3)),
        (Periodic(5), Periodic(10)),
        (Periodic(5), Periodic(10, 3)),
        (Periodic(7), Periodic(7, 3)),
        (Periodic(5), Periodic(7)),
        (Periodic(2), Periodic(25)),
        (Periodic(10), Periodic(25, 5)),
        (Periodic(50), Periodic(50, 25)),
        (Periodic(5), Bernoulli(q)),
        (Bernoulli(p), Periodic(50)),
    ]


def batch_times(f, batches: int, batch_s: float, number: int | None = None) -> tuple[float, float]:
    """``(min, median)`` over ``batches`` batches of the time of one call of ``f()``.

    A batch is ``number`` calls, by default as many as take about ``batch_s`` seconds.
    """
    if number is None:
        t0 = time.perf_counter()
        f()  # also the warm-up
        number = max(1, round(batch_s / max(time.perf_counter() - t0, 1e-9)))
    samples = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        samples.append((time.perf_counter() - t0) / number)
    return min(samples), statistics.median(samples)


@contextmanager
def counting(cm):
    """Count the exact evaluations made through ``cm`` and the steps of their periods."""
    seen = {"evaluations": 0, "steps": 0}
    plain = cm.evaluate_policies

    def counted(policy1, policy2, strict=False):
        ev = plain(policy1, policy2, strict)
        seen["evaluations"] += 1
        seen["steps"] += ev.L
        return ev

    cm.evaluate_policies = counted
    try:
        yield seen
    finally:
        del cm.evaluate_policies


def bench_pairs(cm, pairs, floor: float, batches: int, batch_s: float) -> list[dict]:
    rows = []
    for pol1, pol2 in pairs:
        ev = cm.evaluate_policies(pol1, pol2)
        t_min, t_med = batch_times(lambda a=pol1, b=pol2: cm.evaluate_policies(a, b), batches, batch_s)
        rows.append(
            {
                "policy1": pol1.to_dict(),
                "policy2": pol2.to_dict(),
                "pair": f"{pol1.label()}, {pol2.label()}",
                "L": ev.L,
                "method": ev.method,
                "rho": ev.rho,
                "admissible": ev.admissible,
                "J1": ev.J1,
                "J2": ev.J2,
                "time_min_s": t_min,
                "time_median_s": t_med,
                "floors": t_med / floor,
                "floors_per_step": t_med / (ev.L * floor),
                "floors_per_step_min": t_min / (ev.L * floor),
            }
        )
    return rows


def bench_games(game, cm, floor: float, repeat: int) -> tuple[list[dict], float]:
    """Each game of :data:`GAMES`, warm; and the Bernoulli game's own solve."""
    _, bernoulli = batch_times(lambda: solve(game), max(repeat, 5), 0.0, number=1)
    out = []
    for policy in GAMES:
        solve(game, policy=policy)  # warm: the Bernoulli graphs and solver are built
        with counting(cm) as seen:
            res = solve(game, policy=policy)
        _, wall = batch_times(lambda policy=policy: solve(game, policy=policy), repeat, 0.0, number=1)
        enumeration = max(wall - bernoulli, 0.0)
        out.append(
            {
                "policy": policy if isinstance(policy, str) else list(policy),
                "classes": list(res.classes),
                "max_periods": list(res.max_periods),
                "message": res.message,
                "evaluations": seen["evaluations"],
                "distinct_pairs": res.evaluations,
                "steps": seen["steps"],
                "wall_time_s": wall,
                "floors": wall / floor,
                "bernoulli_solve_floors": bernoulli / floor,
                "enumeration_floors_per_step": enumeration / (seen["steps"] * floor),
            }
        )
    return out, bernoulli


def bench_example(name: str, path: Path, batches: int, batch_s: float, game_repeat: int) -> dict:
    game = load_game(path)
    t0 = time.perf_counter()
    e = solve(game).equilibria[0]  # builds the graphs the floor and the games use
    build = time.perf_counter() - t0
    cm = cost_model(game)
    theta = ca.DM(cm.theta)
    _, floor = batch_times(lambda: cm.costs(e.p, e.q, theta), batches, 0.0, number=2000)
    pairs = bench_pairs(cm, policy_pairs(e.p, e.q), floor, batches, batch_s)
    games, bernoulli = bench_games(game, cm, floor, game_repeat)
    goal = [r for r in pairs if r["L"] <= GOAL_MAX_L] if game.n <= GOAL_MAX_N else []
    worst = max(goal, key=lambda r: r["floors_per_step"]) if goal else None
    return {
        "example": name,
        "n": game.n,
        "p": e.p,
        "q": e.q,
        "build_time_s": build,
        "floor_s": floor,
        "bernoulli_solve_s": bernoulli,
        "pairs": pairs,
        "games": games,
        "worst_floors_per_step": worst["floors_per_step"] if worst else None,
        "worst_pair": worst["pair"] if worst else None,
        "goal_met": all(r["floors_per_step"] <= GOAL_FLOORS_PER_STEP for r in goal) if goal else None,
    }


def verdict(ok: bool) -> str:
    return "met" if ok else "not met"


def game_label(policy) -> str:
    return f'policy="{policy}"' if isinstance(policy, str) else f"policy={tuple(policy)}"


def report(results: list[dict]) -> str:
    out = []
    for r in results:
        out.append("")
        out.append(
            f"## {r['example']} (n = {r['n']}): (p*, q*) = ({r['p']:.6f}, {r['q']:.6f}); build {r['build_time_s']:.2f} s; "
            f"floor (J, grad J, one Python call) {r['floor_s'] * 1e6:.1f} us"
        )
        out.append("| pair | L | method | rho | median | min | floors | floors per step | goal | verdict |")
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        for row in r["pairs"]:
            ok = row["floors_per_step"] <= GOAL_FLOORS_PER_STEP
            out.append(
                f"| {row['pair']} | {row['L']} | {row['method']} | {row['rho']:.4g}"
                f"{'' if row['admissible'] else ' (outside D)'} | "
                f"{row['time_median_s'] * 1e6:.0f} us | {row['time_min_s'] * 1e6:.0f} us | {row['floors']:.1f} | "
                f"{row['floors_per_step']:.2f} | <= {GOAL_FLOORS_PER_STEP:g} | {verdict(ok)} |"
            )
        for g in r["games"]:
            out.append(
                f"nash.solve(game, {game_label(g['policy'])}): {g['wall_time_s'] * 1e3:.0f} ms = {g['floors']:.0f} floors "
                f"(ranges {g['max_periods']}; {g['evaluations']} evaluations, {g['steps']} steps; the Bernoulli "
                f"solve {g['bernoulli_solve_floors']:.0f} floors; enumeration {g['enumeration_floors_per_step']:.2f} "
                f"floors per step); {g['message']}"
            )
        if r["goal_met"] is not None:
            out.append(
                f"goal <= {GOAL_FLOORS_PER_STEP:g} floors per step at L <= {GOAL_MAX_L}: worst "
                f"{r['worst_floors_per_step']:.2f} ({r['worst_pair']}) -> {'met' if r['goal_met'] else 'NOT met'}"
            )
    return "\n".join(out)


def tables(results: list[dict], batches: int, repeat: int) -> dict[str, dict]:
    """The documentation's tables: the evaluations per step, the games, the goal."""
    pairs = [
        [
            r["example"],
            row["pair"],
            row["L"],
            f"{row['rho']:.3g}" + ("" if row["admissible"] else " (outside D)"),
            f"{row['time_median_s'] * 1e6:.0f} us",
            f"{row['floors']:.1f}",
            f"{row['floors_per_step']:.2f}",
            f"<= {GOAL_FLOORS_PER_STEP:g}",
            verdict(row["floors_per_step"] <= GOAL_FLOORS_PER_STEP),
        ]
        for r in results
        for row in r["pairs"]
    ]
    games = [
        [
            r["example"],
            game_label(g["policy"]),
            " x ".join("p" if k is None else f"1..{k}" for k in g["max_periods"]),
            g["evaluations"],
            g["steps"],
            f"{g['wall_time_s']:.3f}",
            f"{g['floors']:.0f}",
            f"{g['bernoulli_solve_floors']:.0f}",
            f"{g['enumeration_floors_per_step']:.2f}",
        ]
        for r in results
        for g in r["games"]
    ]
    goals = [
        [
            GOAL_TEXT,
            r["example"],
            f"{r['worst_floors_per_step']:.2f} ({r['worst_pair']})",
            verdict(r["goal_met"]),
        ]
        for r in results
        if r["goal_met"] is not None
    ]
    floors = ", ".join(f"{r['example']} {r['floor_s'] * 1e6:.1f} us" for r in results)
    return {
        "evaluations": data_table(
            ["example", "pair", "L", "rho", "time", "floors", "floors per step", "goal", "verdict"],
            pairs,
            f"One exact evaluation of a pair of scheduling policies (median of {batches} batches) against the "
            f"floor, one Python call of the Function computing J1, J2 and their own derivatives ({floors}).",
        ),
        "games": data_table(
            [
                "example",
                "nash.solve(game, ...)",
                "strategies",
                "evaluations",
                "steps",
                "time (s)",
                "floors",
                "of which Bernoulli solve",
                "enumeration, floors per step",
            ],
            games,
            f"The games of scheduling classes, warm (median of {repeat}), with their default ranges: the exact "
            "evaluations the solve made, the steps of their periods, and the time per step of the enumeration "
            "(the whole solve less the Bernoulli game's own).",
        ),
        "goals": data_table(
            ["goal", "example", "worst measured (pair)", "verdict"],
            goals,
            "The speed goal of the exact evaluation.",
        ),
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=7, help="batches per timing (default 7)")
    ap.add_argument(
        "--batch-ms", type=float, default=20.0, help="length of a batch of evaluations (default 20 ms)"
    )
    ap.add_argument("--game-repeat", type=int, default=3, help="runs of each game's solve (default 3)")
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_policies.json",
        help="the stamped data record to write (default docs/data/bench_policies.json)",
    )
    args = ap.parse_args(argv)
    results = [
        bench_example(name, path, args.batches, args.batch_ms / 1e3, args.game_repeat)
        for name, path in EXAMPLES.items()
    ]
    print(report(results))
    command = (
        f"python benchmarks/bench_policies.py --batches {args.batches} --batch-ms {args.batch_ms:g} "
        f"--game-repeat {args.game_repeat}"
    )
    write_record(
        args.json, command=command, tables=tables(results, args.batches, args.game_repeat), results=results
    )
    print(f"results written to {args.json}")
    return results


if __name__ == "__main__":
    main()
