"""``ccgame simulate GAME``: the closed loop simulated, its costs beside the analytic ones."""

from __future__ import annotations

import argparse

from model.errors import OptionError

from .common import (
    EXIT_OK,
    int_arg,
    no_answer,
    nonnegative_int_arg,
    positive_float_arg,
    positive_int_arg,
    print_json,
    prob_arg,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    s = sub.add_parser("simulate", help="Monte Carlo closed loop: simulated costs, rates and covariance")
    s.add_argument("game", help="game TOML file")
    s.add_argument(
        "--p",
        type=prob_arg("--p"),
        default=None,
        help="player 1's probability of NOT transmitting (default: the certified equilibrium)",
    )
    s.add_argument("--q", type=prob_arg("--q"), default=None, help="player 2's, likewise")
    s.add_argument(
        "--horizon", type=positive_float_arg("--horizon"), default=100.0, help="seconds (default 100)"
    )
    s.add_argument("--paths", type=positive_int_arg("--paths"), default=100, help="paths (default 100)")
    s.add_argument(
        "--substeps",
        type=int_arg("--substeps", 1),
        default=4,
        help="fine steps per scheduling step h (default 4)",
    )
    s.add_argument("--seed", type=nonnegative_int_arg("--seed"), default=0, help="seed (default 0)")
    s.add_argument(
        "--plot",
        default=None,
        metavar="FILE",
        help="also draw the first path of the same run over the whole horizon, burn-in included "
        "(state, estimates, errors, transmissions, controls)",
    )
    s.add_argument(
        "--quiet", action="store_true", help="no progress bar (it is shown only on a terminal anyway)"
    )
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from model import load_game, simulate

    from ..equilibrium import solve
    from ..output import check_output_path
    from ..plot import plot_trajectories

    if (args.p is None) != (args.q is None):
        raise OptionError("--p and --q go together: give both, or neither for the certified equilibrium")
    if args.plot is not None:
        check_output_path(args.plot, "plot file", plot=True)
    game = load_game(args.game)
    p, q = args.p, args.q
    if p is None:
        res = solve(game)
        certified = [e for e in res.equilibria if e.certified]
        if not certified:
            return no_answer(args, f"nothing to simulate at: {res.message}; give --p and --q")
        p, q = certified[0].p, certified[0].q
    progress = False if args.quiet else None
    # One run: with --plot it also keeps the first path's trajectory (thinned to what the figure shows),
    # which changes no statistic; the figure draws that path of the run whose numbers are printed.
    keep = args.plot is not None
    thin = 1
    if keep:
        from ..plot import trajectory_thin

        thin = trajectory_thin(args.horizon, game.h, args.substeps)
    r = simulate(
        game,
        p,
        q,
        horizon=args.horizon,
        paths=args.paths,
        substeps=args.substeps,
        seed=args.seed,
        progress=progress,
        keep_trajectories=keep,
        thin=thin,
        trajectory_paths=1 if keep else None,
    )
    if keep:
        from ..plot import save_figure

        save_figure(plot_trajectories(r), args.plot)
    if args.json:
        print_json(r.to_dict())
        return EXIT_OK
    print(f"game: {args.game}")
    print(r.format())
    if keep:
        print(f"one path drawn to {args.plot}")
    return EXIT_OK
