"""``ccgame plot br|trajectories|landscape GAME --out FILE`` and ``ccgame plot surface SWEEP.csv --out FILE``."""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import SURFACE_STYLES
from .common import EXIT_OK, int_arg, nonnegative_int_arg, prob_arg

__all__ = ["add_parser", "run"]

FIGURES = ("br", "trajectories", "landscape", "surface")


def add_parser(sub) -> None:
    pl = sub.add_parser("plot", help="the paper's figures: best-response curves, trajectories, cost landscapes, "
                                     "equilibrium surfaces of a sweep")
    pl.add_argument("figure", help=f"one of {', '.join(FIGURES)}")
    pl.add_argument("game", help="game TOML file (surface: the CSV of ccgame sweep)")
    pl.add_argument("--out", required=True, metavar="FILE", help="image file to write (format from the suffix)")
    pl.add_argument("--p", type=prob_arg("--p"), default=None, help="trajectories: player 1's probability "
                    "of NOT transmitting (default: the certified equilibrium)")
    pl.add_argument("--q", type=prob_arg("--q"), default=None, help="trajectories: player 2's, likewise")
    pl.add_argument("--horizon", type=int_arg("--horizon", 1), default=500, help="trajectories: seconds (default 500)")
    pl.add_argument("--seed", type=nonnegative_int_arg("--seed"), default=0, help="trajectories: seed (default 0)")
    pl.add_argument("--points", type=int_arg("--points", 5), default=101,
                    help="br, landscape: grid points per axis (default 101)")
    pl.add_argument("--style", default="surface", help=f"surface: one of {', '.join(SURFACE_STYLES)} "
                    "(default surface)")
    pl.add_argument("--quiet", action="store_true", help="no progress bar (it is shown only on a terminal anyway)")
    pl.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from model import load_game

    from ..output import check_output_path
    from ..plot import plot_best_responses, plot_landscape, plot_surface, plot_trajectories

    if args.figure not in FIGURES:
        raise OptionError(f"figure must be one of {list(FIGURES)}, got {args.figure!r}")
    if (args.p is None) != (args.q is None):
        raise OptionError("--p and --q go together: give both, or neither for the certified equilibrium")
    check_output_path(args.out, "plot file", plot=True)
    if args.figure == "surface":
        path = plot_surface(args.game, args.out, args.style)
        print(f"surface of {args.game} written to {path}")
        return EXIT_OK
    game = load_game(args.game)
    if args.figure == "br":
        path = plot_best_responses(game, args.out, args.points)
    elif args.figure == "landscape":
        path = plot_landscape(game, args.out, args.points)
    else:
        path = plot_trajectories(game, args.out, args.p, args.q, horizon=float(args.horizon), seed=args.seed,
                                 progress=False if args.quiet else None)
    print(f"{args.figure} of {args.game} written to {path}")
    return EXIT_OK
