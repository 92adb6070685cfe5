"""``ccgame br GAME --player I --against X``: one player's best response to a fixed opponent."""

from __future__ import annotations

import argparse

from ..names import BR_METHODS
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    backend_choice,
    choice_arg,
    load_game_for,
    method_option,
    print_json,
    prob_arg,
)

__all__ = ["add_parser", "run"]


def _player(text: str) -> int:
    if text not in ("1", "2"):
        raise argparse.ArgumentTypeError(f"--player must be 1 or 2, got {text!r}")
    return int(text)


def add_parser(sub) -> None:
    b = sub.add_parser("br", help="one player's best response to a fixed opponent")
    b.add_argument("game", help="game TOML file")
    b.add_argument("--player", type=_player, required=True, help="1 (chooses p) or 2 (chooses q)")
    b.add_argument(
        "--against",
        type=prob_arg("--against"),
        required=True,
        help="the opponent's probability of not transmitting",
    )
    b.add_argument(
        "--method",
        type=choice_arg("--method", BR_METHODS),
        default="ipopt",
        help=f"one of {', '.join(BR_METHODS)} (default ipopt)",
    )
    add_backend_args(b, default=None, shown="auto; pgd: truncated, the paper's series, where it fits")
    b.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        type=method_option,
        help="one of the method's own options, repeatable: ipopt and newton scan; pgd x0, eta, kappa, "
        "max_iter",
    )
    b.add_argument("--json", action="store_true", help="machine-readable output")
    b.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:

    from ..best_response import best_response
    from ..best_response.registry import make_best_response_method

    game = load_game_for("br", args.game)
    default = make_best_response_method(args.method).default_sigma(game) or "auto"
    sigma, truncation = backend_choice(args, default)
    r = best_response(
        game, args.player, args.against, args.method, sigma, truncation, options=dict(args.option)
    )
    status = EXIT_OK if r.success else EXIT_NO_ANSWER
    if args.json:
        print_json(r.to_dict())
        return status
    print(f"game: {args.game}")
    print(r.format())
    return status
