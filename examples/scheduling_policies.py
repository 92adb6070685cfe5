"""Scheduling policies beyond the paper's coin flip: exact costs of policy pairs, the periodic game, the trade-off.

The paper's players transmit at each step with a fixed probability
(:class:`~model.policies.Bernoulli`); a :class:`~model.policies.Periodic`
player transmits exactly every ``period`` steps, at the steps
``k mod period = offset``.  For each paper example the script

1. evaluates a few policy pairs exactly with
   ``cost_model(game).evaluate_policies(policy1, policy2)``: the Bernoulli pair
   at the paper's equilibrium (the same costs as ``evaluate(p, q)``), a
   periodic pair in phase and out of phase (periods near each player's
   expected interval between transmissions at that equilibrium), and each
   player periodic against the other's Bernoulli policy;
2. solves the game in which both players choose a period and a phase,
   ``nash.solve(game, policy="periodic")``, and compares what its equilibrium
   (pure, or the finite game's mixed one) costs each player with the Bernoulli
   equilibrium;
3. computes the trade-off of the two classes, ``nash.schedules.tradeoff``:
   each player's estimation part against its own transmission rate, the other
   held at its Bernoulli equilibrium policy, and which class it prefers; and
   draws it with ``nash.plot.plot_tradeoff``.

Run:  python examples/scheduling_policies.py [--max-period K] [--points N] [--figure-dir DIR] [--json FILE]

``--max-period`` bounds both players' periods (default: each game's own range,
four expected intervals at the Bernoulli equilibrium); ``--points`` is the
number of probabilities on each Bernoulli curve of the trade-off (default 101).
The figures go to ``DIR/scheduling_policies_<example>.png`` (default ``out/``).
``--json FILE`` also writes every number printed as a stamped data record
(machine and date), ``docs/data/scheduling_policies.json`` for the
documentation.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from model import cost_model, load_game
from model.policies import Bernoulli, Periodic, policy_from_dict
from nash import solve
from nash.plot import plot_tradeoff, save_figure
from nash.schedules import tradeoff

HERE = Path(__file__).resolve().parent
GAMES = (("scalar", "scalar.toml"), ("pursuit-evasion", "pursuit_evasion.toml"))
DEFAULT_FIGURE_DIR = HERE.parent / "out"


def policy_pairs(p: float, q: float) -> list[tuple[str, object, object]]:
    """The pairs evaluated: ``(what, policy1, policy2)``, from the Bernoulli equilibrium ``(p, q)``."""
    k1, k2 = max(1, round(1.0 / (1.0 - p))), max(1, round(1.0 / (1.0 - q)))
    g = math.gcd(k1, k2)
    pairs = [
        ("the paper's coin flips at their equilibrium", Bernoulli(p), Bernoulli(q)),
        (
            "periodic, in phase" if g > 1 else "periodic (coprime periods: one phase)",
            Periodic(k1),
            Periodic(k2),
        ),
    ]
    if g > 1:  # the relative phase (o2 - o1) mod gcd matters; g // 2 is the furthest from in phase
        pairs.append(("periodic, out of phase", Periodic(k1), Periodic(k2, g // 2)))
    pairs += [
        ("player 1 periodic, player 2 Bernoulli", Periodic(k1), Bernoulli(q)),
        ("player 1 Bernoulli, player 2 periodic", Bernoulli(p), Periodic(k2)),
    ]
    return pairs


def evaluate_pairs(game, p: float, q: float) -> list[dict]:
    """Print and return the exact costs of :func:`policy_pairs`."""
    cm = cost_model(game)
    pairs = policy_pairs(p, q)
    w = max(len(what) for what, *_ in pairs)
    rows = []
    print(f"{'pair':<{w}}  {'player 1':<22} {'player 2':<22} {'L':>3} {'rho':>9} {'J1':>12} {'J2':>12}")
    for what, pol1, pol2 in pairs:
        ev = cm.evaluate_policies(pol1, pol2)
        print(
            f"{what:<{w}}  {pol1.label():<22} {pol2.label():<22} {ev.L:>3} {ev.rho:>9.4g} {ev.J1:>12.8g} "
            f"{ev.J2:>12.8g}"
        )
        rows.append({"what": what, **ev.to_dict()})
    phased = [r for r in rows if r["what"].startswith("periodic, ")]
    if len(phased) == 2:
        dE = phased[1]["estimation"] - phased[0]["estimation"]
        print(
            f"out of phase rather than in phase moves both costs by {dE:+.4g} (the rates are the same): "
            f"{'worse' if dE > 0 else 'better'} for player 1, {'better' if dE > 0 else 'worse'} for player 2"
        )
    paper = cm.evaluate(p, q)
    diff = max(abs(paper.J1 - rows[0]["J1"]), abs(paper.J2 - rows[0]["J2"]))
    print(f"the Bernoulli pair against evaluate(p*, q*): largest difference of J1, J2 = {diff:.2g}")
    rows[0]["difference_from_evaluate"] = diff
    return rows


def compare_equilibria(res) -> dict:
    """What the periodic game's equilibrium (pure, else mixed) costs each player against the Bernoulli one."""
    b = res.bernoulli[0]
    if res.equilibria:
        e = res.equilibria[0]
        kind, J1, J2 = f"pure: {e.policy1.label()}, {e.policy2.label()}", e.J1, e.J2
    elif res.mixed is not None:
        kind, J1, J2 = "mixed, of the finite game", res.mixed.J1, res.mixed.J2
    else:
        return {"kind": "none", "J1": None, "J2": None, "bernoulli_J1": b["J1"], "bernoulli_J2": b["J2"]}
    print(
        f"periodic equilibrium ({kind}) against the Bernoulli one: player 1 (minimises) J1 {J1:.8g} vs "
        f"{b['J1']:.8g} ({J1 - b['J1']:+.4g}); player 2 (maximises) J2 {J2:.8g} vs {b['J2']:.8g} "
        f"({J2 - b['J2']:+.4g})"
    )
    return {"kind": kind, "J1": J1, "J2": J2, "bernoulli_J1": b["J1"], "bernoulli_J2": b["J2"]}


def tradeoff_summary(t) -> list[dict]:
    """What :meth:`Tradeoff.format` prints, per player (the curves are in the figure, not here)."""
    out = []
    for pt in t.players:
        d = pt.to_dict()
        out.append({k: d[k] for k in ("player", "opponent", "best_bernoulli", "best_periodic", "prefers")})
        out[-1]["equilibria"] = d["equilibria"]
    return out


def run_example(name: str, file: str, max_period: int | None, points: int, figure_dir: Path) -> dict:
    """Everything the script prints for one example; the figure written."""
    game = load_game(HERE / file)
    print(f"\n==== {name} (examples/{file}) ====")
    eq = next(e for e in solve(game).equilibria if e.certified)
    print(f"Bernoulli equilibrium: p* = {eq.p:.6f}, q* = {eq.q:.6f}\n")
    evaluations = evaluate_pairs(game, eq.p, eq.q)
    print()
    res = solve(game, policy="periodic", max_period=max_period)
    print(res.format(f"examples/{file}"))
    comparison = compare_equilibria(res)
    print()
    t = tradeoff(game, points=points, max_period=max_period)
    print(t.format(f"examples/{file}"))
    figure = figure_dir / f"scheduling_policies_{name.replace('-', '_')}.png"
    save_figure(plot_tradeoff(t), figure)
    print(f"trade-off figure written to {figure}")
    return {
        "example": name,
        "game": f"examples/{file}",
        "bernoulli": {"p": eq.p, "q": eq.q, "J1": eq.J1, "J2": eq.J2},
        "evaluations": evaluations,
        "periodic_game": res.to_dict(),
        "periodic_vs_bernoulli": comparison,
        "tradeoff": {"max_periods": list(t.max_periods), "players": tradeoff_summary(t)},
        "figure": _shown(figure),
    }


def _shown(path: Path) -> str:
    """``path`` relative to the repository when it is inside it (the record does not name the machine's paths)."""
    try:
        return str(path.resolve().relative_to(HERE.parent))
    except ValueError:
        return str(path)


def _g(x) -> str:
    return "-" if x is None else f"{x:.8g}"


def tables(results: list[dict]) -> dict:
    """The documentation's tables: the pairs, the periodic game against the Bernoulli one, the preferences."""
    from benchmarks.stamp import data_table

    pairs, games, prefs = [], [], []
    for r in results:
        for ev in r["evaluations"]:
            labels = [policy_from_dict(ev[k]).label() for k in ("policy1", "policy2")]
            pairs.append(
                [r["example"], ev["what"], *labels, ev["L"], f"{ev['rho']:.4g}", _g(ev["J1"]), _g(ev["J2"])]
            )
        c = r["periodic_vs_bernoulli"]
        games.append(
            [r["example"], c["kind"], _g(c["J1"]), _g(c["bernoulli_J1"]), _g(c["J2"]), _g(c["bernoulli_J2"])]
        )
        for pt in r["tradeoff"]["players"]:
            bb, bp = pt["best_bernoulli"], pt["best_periodic"]
            prefs.append(
                [
                    r["example"],
                    pt["player"],
                    f"p = {bb['policy']['p']:.6g}: {bb['J']:.8g}",
                    f"period {bp['policy']['period']}: {bp['J']:.8g}",
                    pt["prefers"],
                ]
            )
    return {
        "pairs": data_table(
            ["example", "pair", "player 1", "player 2", "L", "rho", "J1", "J2"],
            pairs,
            "Exact costs of policy pairs around the Bernoulli equilibrium (L: the pair's period in steps).",
        ),
        "games": data_table(
            ["example", "periodic equilibrium", "J1", "J1 Bernoulli", "J2", "J2 Bernoulli"],
            games,
            "Both players periodic: the equilibrium's costs beside the Bernoulli equilibrium's "
            "(player 1 minimises J1, player 2 maximises J2).",
        ),
        "preferences": data_table(
            [
                "example",
                "player",
                "best Bernoulli policy: own cost",
                "best periodic policy: own cost",
                "prefers",
            ],
            prefs,
            "Each player's best policy of each class, the other held at its Bernoulli equilibrium policy.",
        ),
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--max-period", type=int, default=None, help="both players' longest period (default: the game's)"
    )
    ap.add_argument("--points", type=int, default=101, help="probabilities per Bernoulli curve (default 101)")
    ap.add_argument(
        "--figure-dir",
        type=Path,
        default=DEFAULT_FIGURE_DIR,
        help=f"where the figures go (default {DEFAULT_FIGURE_DIR})",
    )
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write every number as a stamped data record"
    )
    args = ap.parse_args(argv)
    args.figure_dir.mkdir(parents=True, exist_ok=True)
    results = [run_example(name, file, args.max_period, args.points, args.figure_dir) for name, file in GAMES]
    if args.json:
        sys.path.insert(0, str(HERE.parent))
        from benchmarks.stamp import write_record

        command = "python examples/scheduling_policies.py" + (
            f" --max-period {args.max_period}" if args.max_period else ""
        )
        command += f" --points {args.points}" if args.points != 101 else ""
        write_record(args.json, command=command, tables=tables(results), results=results)
        print(f"\nnumbers written to {args.json}")
    return results


if __name__ == "__main__":
    main()
