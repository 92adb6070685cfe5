"""``ccgame solve GAME``: every equilibrium found, each with its certificate."""

from __future__ import annotations

import argparse

from model.errors import OptionError, PolicyError

from ..names import (
    DEFAULT_THRESHOLD_PATHS,
    DEFAULT_THRESHOLD_STEPS,
    METHODS,
    SCREEN_GRID,
    SCREEN_GRID_LARGE,
    SCREEN_LARGE_N,
)
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    add_policy_class_args,
    backend_choice,
    choice_arg,
    int_arg,
    load_game_for,
    matrix_arg,
    method_option,
    nonnegative_int_arg,
    policy_classes,
    positive_int_arg,
    print_json,
)

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    s = sub.add_parser("solve", help="Nash equilibria, each with its certificate")
    s.add_argument("game", help="game TOML file")
    s.add_argument(
        "--method",
        type=choice_arg("--method", METHODS),
        default="mcp",
        help=f"one of {', '.join(METHODS)} (default mcp)",
    )
    add_backend_args(s, default=None, shown="auto; pgd: truncated, the paper's series, where it fits")
    s.add_argument(
        "--starts",
        type=positive_int_arg("--starts"),
        default=None,
        help="at most K starts: the admissible local minima of the KKT residual on a grid, "
        "random points if all fail (default 9); pgd: K random starts (default 10)",
    )
    s.add_argument(
        "--seed", type=nonnegative_int_arg("--seed"), default=0, help="seed of random starts (default 0)"
    )
    s.add_argument(
        "--screen",
        type=int_arg("--screen", 3),
        default=None,
        help=f"points per axis of the start-point screening grid (default {SCREEN_GRID}, "
        f"{SCREEN_GRID_LARGE} above n = {SCREEN_LARGE_N})",
    )
    s.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        type=method_option,
        help="one of the method's own options, repeatable: mcp-newton max_iter, eps0; iterative tol, "
        "max_iter; exhaustive grid; pgd eta, kappa, epsilon, max_iter (see the solvers page)",
    )
    s.add_argument(
        "--runs",
        action="store_true",
        help="with --json: include every start's run (the text output counts them on its last line)",
    )
    add_policy_class_args(s)
    s.add_argument(
        "--max-period",
        type=int_arg("--max-period", 1),
        default=None,
        help="with a periodic player: the longest period it may choose (default: 4 times its expected interval "
        "between transmissions at the Bernoulli equilibrium, cut to what a few seconds enumerate)",
    )
    s.add_argument(
        "--paths",
        type=positive_int_arg("--paths"),
        default=None,
        help=f"with a threshold player: Monte Carlo paths of every batch (default {DEFAULT_THRESHOLD_PATHS})",
    )
    s.add_argument(
        "--steps",
        type=positive_int_arg("--steps"),
        default=None,
        help="with a threshold player: measured steps per path, after a burn-in of a tenth (default "
        f"{DEFAULT_THRESHOLD_STEPS})",
    )
    for i in (1, 2):
        s.add_argument(
            f"--weight{i}",
            type=matrix_arg(f"--weight{i}"),
            default=None,
            help=f"with a threshold player {i}: its weight S{i}, n x n symmetric positive definite, by rows "
            "('2,0;0,1'; default the identity); the search is over its threshold",
        )
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    classes = policy_classes(args)
    if "threshold" in classes:
        return _run_thresholds(args, classes)
    if (
        args.paths is not None
        or args.steps is not None
        or args.weight1 is not None
        or args.weight2 is not None
    ):
        raise OptionError(
            "--paths, --steps and --weight1/--weight2 apply to a threshold player: give --policy threshold "
            "(or --policy1/--policy2)"
        )
    if "periodic" in classes:
        return _run_schedules(args, classes)
    if args.max_period is not None:
        raise OptionError(
            "--max-period applies to a periodic player: give --policy periodic (or --policy1/--policy2)"
        )
    if args.runs and not args.json:
        raise OptionError(
            "--runs adds every start's run to the JSON output: give --json with it "
            "(the text output counts the runs on its last line)"
        )

    from ..equilibrium import solve
    from ..equilibrium.registry import method_class

    game = load_game_for("solve", args.game)
    sigma, truncation = backend_choice(args, method_class(args.method).default_sigma(game) or "auto")
    res = solve(
        game,
        args.method,
        sigma,
        truncation,
        options=dict(args.option),
        starts=args.starts,
        seed=args.seed,
        screen=args.screen,
    )
    status = EXIT_OK if res.success else EXIT_NO_ANSWER
    if args.json:
        d = res.to_dict()
        if not args.runs:
            d.pop("runs")
        print_json(d)
        return status
    print(res.format(args.game))
    return status


def _bernoulli_only(args: argparse.Namespace) -> list[str]:
    """The Bernoulli game's flags that were given."""
    return [
        f"--{name.replace('_', '-')}"
        for name, default in (
            ("method", "mcp"),
            ("sigma", None),
            ("truncation", None),
            ("starts", None),
            ("screen", None),
            ("runs", False),
        )
        if getattr(args, name) != default
    ] + (["--option"] if args.option else [])


def _run_thresholds(args: argparse.Namespace, classes: tuple[str, str]) -> int:
    """A game with a threshold player: best-response iteration on Monte Carlo costs, an epsilon-equilibrium."""

    from ..equilibrium import solve

    given = _bernoulli_only(args)
    if given:
        raise OptionError(
            f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} to the Bernoulli game; with a "
            "threshold player the costs are simulated (give --paths, --steps, --seed)"
        )
    if args.max_period is not None and "periodic" not in classes:
        raise OptionError("--max-period applies to a periodic player: give --policy1 or --policy2 periodic")
    from model.policies import Threshold

    from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS

    # The measured run simulates the defaults; every batch's work is paths x steps.
    paths = args.paths if args.paths is not None else DEFAULT_THRESHOLD_PATHS
    steps = args.steps if args.steps is not None else DEFAULT_THRESHOLD_STEPS
    game = load_game_for(
        "solve threshold",
        args.game,
        advice="--paths and --steps choose less Monte Carlo work",
        share=paths * steps / (DEFAULT_THRESHOLD_PATHS * DEFAULT_THRESHOLD_STEPS),
    )
    weights = []
    for i, w in ((1, args.weight1), (2, args.weight2)):
        if w is not None:
            if classes[i - 1] != "threshold":
                raise OptionError(
                    f"--weight{i} applies to a threshold player; player {i} is {classes[i - 1]}"
                )
            try:
                w = Threshold(0.0, w).weight_matrix(game.n, f"--weight{i}")
            except PolicyError as exc:
                raise PolicyError(exc if f"--weight{i}" in str(exc) else f"--weight{i}: {exc}") from None
        weights.append(w)
    res = solve(
        game,
        policy=classes,
        max_period=args.max_period,
        seed=args.seed,
        paths=args.paths,
        steps=args.steps,
        weights=tuple(weights),
    )
    status = EXIT_OK if res.success else EXIT_NO_ANSWER
    if args.json:
        print_json(res.to_dict())
    else:
        print(res.format(args.game))
    return status


def _run_schedules(args: argparse.Namespace, classes: tuple[str, str]) -> int:
    """A game with a periodic player: every equilibrium by enumeration of the periods."""

    from ..equilibrium import solve

    bernoulli_only = _bernoulli_only(args)
    if bernoulli_only:
        raise OptionError(
            f"{', '.join(bernoulli_only)} {'applies' if len(bernoulli_only) == 1 else 'apply'} to the Bernoulli "
            "game; with a periodic player the periods are enumerated (give --max-period for their range)"
        )
    res = solve(load_game_for("solve", args.game), policy=classes, max_period=args.max_period)
    status = EXIT_OK if res.success else EXIT_NO_ANSWER
    if args.json:
        print_json(res.to_dict())
    else:
        print(res.format(args.game))
    return status
