"""``ccgame plot br|trajectories|landscape GAME --out FILE`` and ``ccgame plot surface SWEEP.csv --out FILE``.

Each figure is computed once (the best-response curves, the cost landscape, one simulated path, the
sweep read back), printed (its ``format()``, or with ``--json`` its ``to_dict()`` and ``out``, the file
written), and that same result drawn and saved.
"""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import SURFACE_STYLES
from .common import EXIT_OK, int_arg, nonnegative_int_arg, print_json, prob_arg

__all__ = ["add_parser", "run"]

FIGURES = ("br", "trajectories", "landscape", "surface")
#: Fine steps per scheduling step of the trajectory figure's path.
TRAJECTORY_SUBSTEPS = 4


def add_parser(sub) -> None:
    pl = sub.add_parser(
        "plot",
        help="the paper's figures: best-response curves, trajectories, cost landscapes, "
        "equilibrium surfaces of a sweep",
    )
    pl.add_argument("figure", help=f"one of {', '.join(FIGURES)}")
    pl.add_argument("game", help="game TOML file (surface: the CSV of ccgame sweep)")
    pl.add_argument(
        "--out", required=True, metavar="FILE", help="image file to write (format from the suffix)"
    )
    pl.add_argument(
        "--p",
        type=prob_arg("--p"),
        default=None,
        help="trajectories: player 1's probability of NOT transmitting (default: the certified equilibrium)",
    )
    pl.add_argument("--q", type=prob_arg("--q"), default=None, help="trajectories: player 2's, likewise")
    pl.add_argument(
        "--horizon", type=int_arg("--horizon", 1), default=500, help="trajectories: seconds (default 500)"
    )
    pl.add_argument(
        "--seed", type=nonnegative_int_arg("--seed"), default=0, help="trajectories: seed (default 0)"
    )
    pl.add_argument(
        "--points",
        type=int_arg("--points", 5),
        default=101,
        help="br, landscape: grid points per axis (default 101)",
    )
    pl.add_argument(
        "--style", default="surface", help=f"surface: one of {', '.join(SURFACE_STYLES)} (default surface)"
    )
    pl.add_argument(
        "--quiet", action="store_true", help="no progress bar (it is shown only on a terminal anyway)"
    )
    pl.add_argument(
        "--json",
        action="store_true",
        help="machine-readable output: the computed result (br: "
        "player1, player2, equilibria, edge; landscape: p, q, J1, J2, rho, admissible, equilibria; "
        "trajectories: the keys of ccgame simulate --json; surface: names, axes, p, q, n_equilibria) "
        "and out, the file written",
    )
    pl.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from model import load_game

    from ..output import check_output_path
    from ..plot import plot_surface, save_figure

    if args.figure not in FIGURES:
        raise OptionError(f"figure must be one of {list(FIGURES)}, got {args.figure!r}")
    if (args.p is None) != (args.q is None):
        raise OptionError("--p and --q go together: give both, or neither for the certified equilibrium")
    if args.style not in SURFACE_STYLES:
        raise OptionError(f"--style must be one of {list(SURFACE_STYLES)}, got {args.style!r}")
    check_output_path(args.out, "plot file", plot=True)
    if args.figure == "surface":
        from ..sweeps import read_surface

        result = read_surface(args.game)
        fig, text = plot_surface(result, style=args.style), result.format()
    else:
        game = load_game(args.game)
        result, fig, text = _FIGURES[args.figure](game, args)
    path = save_figure(fig, args.out)
    if args.json:
        print_json({**result.to_dict(), "out": str(path)})
    else:
        print(text)
        print(f"{args.figure} of {args.game} written to {path}")
    return EXIT_OK


def _br(game, args: argparse.Namespace):
    from ..best_response import best_response_curves
    from ..plot import plot_best_responses

    curves = best_response_curves(game, args.points)
    return curves, plot_best_responses(curves), curves.format(args.game)


def _landscape(game, args: argparse.Namespace):
    from ..analysis import cost_landscape
    from ..plot import plot_landscape

    land = cost_landscape(game, args.points)
    return land, plot_landscape(land), land.format(args.game)


def _trajectories(game, args: argparse.Namespace):
    """One path over the horizon from t = 0 (no burn-in), thinned to what the figure can show."""
    from model import InadmissibleError, simulate

    from ..equilibrium import solve
    from ..plot import plot_trajectories, trajectory_thin

    p, q = args.p, args.q
    if p is None:
        eqs = [e for e in solve(game).equilibria if e.certified]
        if not eqs:
            raise InadmissibleError("no certified equilibrium to simulate at: give --p and --q")
        p, q = eqs[0].p, eqs[0].q
    horizon = float(args.horizon)
    substeps = TRAJECTORY_SUBSTEPS
    r = simulate(
        game,
        p,
        q,
        horizon=horizon,
        paths=1,
        substeps=substeps,
        seed=args.seed,
        keep_trajectories=True,
        thin=trajectory_thin(horizon, game.h, substeps),
        burn_in=0.0,
        progress=False if args.quiet else None,
    )
    return r, plot_trajectories(r), f"game: {args.game}\n{r.format()}"


_FIGURES = {"br": _br, "landscape": _landscape, "trajectories": _trajectories}
