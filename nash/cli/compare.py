"""``ccgame compare GAME``: every equilibrium method on every Σ∞ backend, as one table."""

from __future__ import annotations

import argparse

from ..names import COMPARE_METHODS, DEFAULT_BACKENDS, DEFAULT_REPEAT
from .common import EXIT_NO_ANSWER, EXIT_OK, load_game_for, positive_int_arg, print_json

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:

    from ..compare import compare_solvers
    from ..output import check_output_path
    from ..plot import plot_comparison

    # Output paths and options are checked before the (long) run, not after it.
    if args.csv is not None:
        check_output_path(args.csv, "CSV file")
    if args.plot is not None:
        check_output_path(args.plot, "plot file", plot=True)
    plan: list[tuple[list[str], dict[str, float]]] = []  # the rows' stages and units, made once

    def priced(g) -> tuple[list[str], dict[str, float]]:
        if not plan:
            plan.append(_stages(g, args))
        return plan[0]

    game = load_game_for(
        "compare",
        args.game,
        units=lambda g: priced(g)[1],
        stages=lambda g: priced(g)[0],
        advice="--methods and --backends choose fewer rows, --repeat fewer repeats",
    )
    res = compare_solvers(
        game, repeat=args.repeat, methods=args.methods, backends=args.backends, game_name=args.game
    )
    if args.csv is not None:
        res.write_csv(args.csv)
    if args.plot is not None:
        from ..plot import save_figure

        save_figure(plot_comparison(res), args.plot)
    if args.json:
        print_json(res.to_dict())
    else:
        print(res.format())
        for what, path in (("CSV", args.csv), ("plot", args.plot)):
            if path is not None:
                print(f"{what} written to {path}")
    return EXIT_OK if res.reference.certified else EXIT_NO_ANSWER


def _stages(game, args: argparse.Namespace) -> tuple[list[str], dict[str, float]]:
    """What the time limit predicts this comparison from: its rows (:func:`model.budget.compare_stages`)."""
    from model.budget import compare_stages

    from ..compare import compare_plan

    rows = [
        (m, s, t) for m, s, t, refusal in compare_plan(game.n, args.methods, args.backends) if refusal is None
    ]
    return compare_stages(rows, args.repeat)


def add_parser(sub) -> None:
    default_backends = ",".join(s if t is None else f"{s}:{t}" for s, t in DEFAULT_BACKENDS)
    c = sub.add_parser(
        "compare", help="compare every equilibrium method (and outside solvers) on every backend"
    )
    c.add_argument("game", help="game TOML file")
    c.add_argument(
        "--repeat",
        type=positive_int_arg("--repeat"),
        default=DEFAULT_REPEAT,
        help=f"timed repeats per row after one warm-up run (default {DEFAULT_REPEAT}); "
        "the median is reported",
    )
    c.add_argument(
        "--methods", default=None, help=f"comma-separated subset of {','.join(COMPARE_METHODS)} (default all)"
    )
    c.add_argument(
        "--backends",
        default=None,
        help=f"comma-separated Sigma backends, exact or truncated:T (default {default_backends})",
    )
    c.add_argument("--csv", default=None, metavar="FILE", help="also write the rows as CSV")
    c.add_argument(
        "--plot",
        default=None,
        metavar="FILE",
        help="also plot error against median time (log-log), one labelled marker per row",
    )
    c.add_argument(
        "--json", action="store_true", help="machine-readable output: {reference, machine, rows, ...}"
    )
    c.set_defaults(run=run)
