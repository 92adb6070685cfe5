"""``ccgame analyse efficiency|no-equilibrium|policies GAME``: what the equilibrium costs, when there is none,
and which scheduling class wins."""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import (
    DEFAULT_CHECK_GRID,
    DEFAULT_CURVE_POINTS,
    DEFAULT_FRONTIER_POINTS,
    DEFAULT_MIXED_GRIDS,
    DEFAULT_SWEEP_FACTORS,
    DEFAULT_THRESHOLD_PATHS,
    DEFAULT_THRESHOLD_STEPS,
    MAX_GRID,
    MAX_MIXED_GRID,
    MIN_GRID,
)
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    backend_choice,
    choice_arg,
    int_arg,
    load_game_for,
    nonnegative_int_arg,
    positive_int_arg,
    print_json,
    prob_arg,
)

__all__ = ["ANALYSES", "add_parser", "run"]

ANALYSES = ("efficiency", "no-equilibrium", "policies")
#: The options of one analysis (by destination), and their defaults: the other analysis refuses them.
_OPTIONS = {
    "efficiency": {
        "p": None,
        "q": None,
        "grid": DEFAULT_CHECK_GRID,
        "frontier": DEFAULT_FRONTIER_POINTS,
        "sweep": None,
    },
    "no-equilibrium": {"points": DEFAULT_CURVE_POINTS, "mixed_grids": list(DEFAULT_MIXED_GRIDS)},
    "policies": {"paths": DEFAULT_THRESHOLD_PATHS, "steps": DEFAULT_THRESHOLD_STEPS, "seed": 0},
}


def _numbers(name: str, kind: type):
    """argparse type: a comma-separated list of numbers (``kind`` int or float)."""

    def parse(text: str) -> list:
        try:
            values = [kind(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be comma-separated {kind.__name__}s, got {text!r}"
            ) from None
        if not values:
            raise argparse.ArgumentTypeError(f"{name} must list at least one number, got {text!r}")
        return values

    return parse


def add_parser(sub) -> None:
    a = sub.add_parser(
        "analyse",
        help="analyses: the equilibrium's efficiency, why there is no equilibrium, which scheduling class wins",
    )
    a.add_argument("analysis", type=choice_arg("analysis", ANALYSES), help=f"one of {', '.join(ANALYSES)}")
    a.add_argument("game", help="game TOML file")
    a.add_argument(
        "--p",
        type=prob_arg("--p"),
        default=None,
        help="efficiency: the equilibrium's p (with --q; it must be certified); default: solve",
    )
    a.add_argument(
        "--q", type=prob_arg("--q"), default=None, help="efficiency: the equilibrium's q (with --p)"
    )
    a.add_argument(
        "--grid",
        type=int_arg("--grid", MIN_GRID),
        default=None,
        help=f"efficiency: points per axis of the check grid (default {DEFAULT_CHECK_GRID}, "
        f"at most {MAX_GRID})",
    )
    a.add_argument(
        "--frontier",
        type=int_arg("--frontier", 0),
        default=None,
        help=f"efficiency: points of the Pareto frontier (default {DEFAULT_FRONTIER_POINTS}; 0: none)",
    )
    a.add_argument(
        "--sweep",
        type=_numbers("--sweep", float),
        default=None,
        help="efficiency: factors on all four prices, e.g. 0.5,1,2 (default with --plot: "
        f"{','.join(f'{f:g}' for f in DEFAULT_SWEEP_FACTORS)})",
    )
    a.add_argument(
        "--points",
        type=int_arg("--points", 5),
        default=None,
        help=f"no-equilibrium: opponent values of the best-response curves (default {DEFAULT_CURVE_POINTS})",
    )
    a.add_argument(
        "--mixed-grids",
        type=_numbers("--mixed-grids", int),
        default=None,
        help="no-equilibrium: points per axis of the grids of the mixed equilibrium (default "
        f"{','.join(str(k) for k in DEFAULT_MIXED_GRIDS)}; at most {MAX_MIXED_GRID})",
    )
    a.add_argument(
        "--paths",
        type=positive_int_arg("--paths"),
        default=None,
        help=f"policies: Monte Carlo paths of every batch of the threshold rows (default {DEFAULT_THRESHOLD_PATHS})",
    )
    a.add_argument(
        "--steps",
        type=positive_int_arg("--steps"),
        default=None,
        help=f"policies: measured steps per path (default {DEFAULT_THRESHOLD_STEPS})",
    )
    a.add_argument(
        "--seed",
        type=nonnegative_int_arg("--seed"),
        default=None,
        help="policies: seed of the threshold rows' search (their evidence uses seed + 1; default 0)",
    )
    add_backend_args(a)
    a.add_argument(
        "--plot", metavar="FILE", default=None, help="also write the figure (format from the suffix)"
    )
    a.add_argument("--json", action="store_true", help="machine-readable output")
    a.set_defaults(run=run)


def _options_of_the_analysis(args: argparse.Namespace) -> argparse.Namespace:
    """Refuse an option of the other analysis (it would do nothing); fill in this one's defaults."""
    for analysis, options in _OPTIONS.items():
        given = [f"--{dest.replace('_', '-')}" for dest in options if getattr(args, dest) is not None]
        if analysis != args.analysis and given:
            raise OptionError(
                f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} only to "
                f"analyse {analysis}, not to analyse {args.analysis}"
            )
    return argparse.Namespace(
        **{
            **vars(args),
            **{
                dest: default
                for dest, default in _OPTIONS[args.analysis].items()
                if getattr(args, dest) is None
            },
        }
    )


def run(args: argparse.Namespace) -> int:
    args = _options_of_the_analysis(args)

    from ..analysis import NoEquilibriumError, efficiency, efficiency_sweep, no_equilibrium
    from ..output import check_output_path
    from ..plot import plot_efficiency, plot_no_equilibrium

    if (args.p is None) != (args.q is None):
        raise OptionError("--p and --q go together: give both, or neither to solve for the equilibrium")
    sigma, truncation = backend_choice(args)
    sigma = sigma or "auto"
    if args.plot is not None:
        check_output_path(args.plot, "plot file", plot=True)
    game = load_game_for(f"analyse {args.analysis}", args.game)
    if args.analysis == "policies":
        return _run_policies(args, game, sigma, truncation)
    if args.analysis == "efficiency":
        eq = None if args.p is None else (args.p, args.q)
        try:
            res = efficiency(game, eq, sigma, truncation, grid=args.grid, frontier_points=args.frontier)
        except NoEquilibriumError as exc:
            if args.json:
                print_json({"equilibrium": None, "message": str(exc)})
            else:
                print(f"game: {args.game}\nNO CERTIFIED EQUILIBRIUM: {exc}")
            return EXIT_NO_ANSWER
        factors = args.sweep if args.sweep is not None else (DEFAULT_SWEEP_FACTORS if args.plot else None)
        sweep = (
            None if factors is None else efficiency_sweep(game, factors, sigma, truncation, grid=args.grid)
        )
        if args.plot is not None:
            from ..plot import save_figure

            save_figure(plot_efficiency(res, sweep, title=f"{args.game}: cost plane"), args.plot)
        if args.json:
            d = res.to_dict()
            if sweep is not None:
                d.update(sweep.to_dict())
            print_json(d)
        else:
            print(res.format(args.game))
            if sweep is not None:
                print(sweep.format())
    else:
        res = no_equilibrium(game, sigma, truncation, points=args.points, mixed_grids=args.mixed_grids)
        if args.plot is not None:
            from ..plot import save_figure

            save_figure(plot_no_equilibrium(res), args.plot)
        if args.json:
            print_json(res.to_dict())
        else:
            print(res.format(args.game))
    if args.plot is not None and not args.json:
        print(f"figure written to {args.plot}")
    return EXIT_OK


def _run_policies(args: argparse.Namespace, game, sigma: str, truncation) -> int:
    """Every class pair's equilibrium against the Bernoulli game's; with --plot the single-player trade-offs."""
    from model.errors import PolicyError

    from ..analysis import compare_policies
    from ..schedules import tradeoff

    if sigma != "auto" or truncation is not None:
        raise OptionError(
            "--sigma and --truncation apply to analyse efficiency and no-equilibrium, not policies"
        )
    try:
        res = compare_policies(game, paths=args.paths, steps=args.steps, seed=args.seed)
    except PolicyError as exc:
        if "no certified equilibrium" not in str(exc):
            raise
        if args.json:
            print_json({"rows": [], "message": str(exc)})
        else:
            print(f"game: {args.game}\nNO CERTIFIED EQUILIBRIUM: {exc}")
        return EXIT_NO_ANSWER
    trade = None
    if args.plot is not None:
        from ..plot import save_figure
        from ..plot.schedules import plot_tradeoff

        trade = tradeoff(game, threshold=True, paths=args.paths, steps=args.steps, seed=args.seed)
        save_figure(plot_tradeoff(trade), args.plot)
    if args.json:
        d = res.to_dict()
        if trade is not None:
            d["tradeoff"] = trade.to_dict()
        print_json(d)
    else:
        print(res.format(args.game))
        if trade is not None:
            print(trade.format())
            print(f"figure written to {args.plot} (trade-off wall time {trade.wall_time_s:.1f} s)")
    return EXIT_OK
