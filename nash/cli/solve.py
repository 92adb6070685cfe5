"""``ccgame solve GAME``: every equilibrium found, each with its certificate."""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import METHODS, SCREEN_GRID
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    backend_choice,
    choice_arg,
    int_arg,
    method_option,
    nonnegative_int_arg,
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
        default=SCREEN_GRID,
        help=f"points per axis of the start-point screening grid (default {SCREEN_GRID})",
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
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.runs and not args.json:
        raise OptionError(
            "--runs adds every start's run to the JSON output: give --json with it "
            "(the text output counts the runs on its last line)"
        )
    from model import load_game

    from ..equilibrium import solve
    from ..equilibrium.registry import method_class

    game = load_game(args.game)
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
