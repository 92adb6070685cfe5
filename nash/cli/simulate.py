"""``ccgame simulate GAME``: the closed loop simulated under a pair of scheduling policies, its costs beside the
exact ones."""

from __future__ import annotations

import argparse

from model.errors import InadmissibleError, OptionError

from .common import (
    EXIT_OK,
    add_policy_args,
    int_arg,
    load_game_for,
    no_answer,
    nonnegative_int_arg,
    policy_classes,
    policy_pair,
    positive_float_arg,
    positive_int_arg,
    print_json,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    s = sub.add_parser("simulate", help="Monte Carlo closed loop: simulated costs, rates and covariance")
    s.add_argument("game", help="game TOML file")
    add_policy_args(
        s, point="of the pair simulated; a Bernoulli pair given none is its certified equilibrium"
    )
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
    from model import simulate

    from ..equilibrium import solve
    from ..output import check_output_path
    from ..plot import plot_trajectories

    classes = policy_classes(args)
    # A pair given no values simulates its certified equilibrium (for a game with a periodic player: its
    # first pure one); values are all or nothing.
    pol1, pol2 = policy_pair(args, required=False)
    if (pol1 is None) != (pol2 is None):
        raise OptionError(
            "give both players' values (--p/--q or --period1/--period2), or neither for the certified equilibrium"
        )
    if args.plot is not None:
        check_output_path(args.plot, "plot file", plot=True)
    from model.budget import COMMAND_STAGES

    # Without values the certified equilibrium is solved first.
    stages = COMMAND_STAGES["simulate"] + (("certified_solve",) if pol1 is None else ())

    def units(game) -> dict[str, float]:
        from model.simulate import scheduling_steps

        return {"simulate": args.paths * args.substeps * scheduling_steps(args.horizon, game.h)}

    game = load_game_for("simulate", args.game, units, stages)
    if pol1 is None:
        if classes == ("bernoulli", "bernoulli"):
            res = solve(game)
            certified = [e for e in res.equilibria if e.certified]
            if not certified:
                return no_answer(args, f"nothing to simulate at: {res.message}; give --p and --q")
            pol1, pol2 = certified[0].p, certified[0].q
        else:
            res = solve(game, policy=classes)
            certified = [e for e in res.equilibria if e.certified]
            if not certified:
                return no_answer(
                    args,
                    f"nothing to simulate at: the game of these classes has no certified pure equilibrium "
                    f"({res.message}); give the policies' values (--p/--q, --period1/--period2)",
                )
            pol1, pol2 = certified[0].policy1, certified[0].policy2
    progress = False if args.quiet else None
    # One run: with --plot it also keeps the first path's trajectory (thinned to what the figure shows),
    # which changes no statistic; the figure draws that path of the run whose numbers are printed.
    keep = args.plot is not None
    thin = 1
    if keep:
        from ..plot import trajectory_thin

        thin = trajectory_thin(args.horizon, game.h, args.substeps)
    try:
        r = simulate(
            game,
            pol1,
            pol2,
            horizon=args.horizon,
            paths=args.paths,
            substeps=args.substeps,
            seed=args.seed,
            progress=progress,
            keep_trajectories=keep,
            thin=thin,
            trajectory_paths=1 if keep else None,
        )
    except InadmissibleError as exc:
        # A valid question without an answer: the pair has no steady state to estimate.
        return no_answer(args, str(exc))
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
