"""``ccgame br GAME --player I --against X``: one player's best response to a fixed opponent."""

from __future__ import annotations

import argparse

from model import InadmissibleError, OptionError, load_game

from ..best_response import BR_METHODS, best_response
from .common import EXIT_NO_ANSWER, EXIT_OK, add_backend_args, backend_choice, print_json, prob_arg

__all__ = ["add_parser", "run"]


def _player(text: str) -> int:
    if text not in ("1", "2"):
        raise argparse.ArgumentTypeError(f"--player must be 1 or 2, got {text!r}")
    return int(text)


def add_parser(sub) -> None:
    b = sub.add_parser("br", help="one player's best response to a fixed opponent")
    b.add_argument("game", help="game TOML file")
    b.add_argument("--player", type=_player, required=True, help="1 (chooses p) or 2 (chooses q)")
    b.add_argument("--against", type=prob_arg("--against"), required=True,
                   help="the opponent's probability of not transmitting")
    b.add_argument("--method", default="ipopt", help=f"one of {', '.join(BR_METHODS)} (default ipopt)")
    add_backend_args(b)
    b.add_argument("--json", action="store_true", help="machine-readable output")
    b.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.method not in BR_METHODS:
        raise OptionError(f"--method must be one of {list(BR_METHODS)}, got {args.method!r}")
    sigma, truncation = backend_choice(args)
    game = load_game(args.game)
    try:
        r = best_response(game, args.player, args.against, args.method, sigma, truncation)
    except InadmissibleError as exc:
        # A valid request whose answer is "none exists": against this opponent
        # no probability of the player keeps rho < 1, so no cost and no best
        # response is defined (e.g. the scalar example, player 2 against p = 1).
        return _no_admissible_response(args, sigma, truncation, str(exc))
    status = EXIT_OK if r.success else EXIT_NO_ANSWER
    if args.json:
        print_json(r.to_dict())
        return status
    print(f"game: {args.game}")
    print(r.format())
    return status


def _no_admissible_response(args: argparse.Namespace, sigma: str | None, truncation: int | None,
                            message: str) -> int:
    other = "q" if args.player == 1 else "p"
    if args.json:
        print_json({
            "player": args.player, "against": args.against, "x": None, "J": None, "success": False,
            "status": "no_admissible_point", "message": message, "method": args.method,
            "sigma": sigma or "exact", "truncation": truncation,
        })
        return EXIT_NO_ANSWER
    goal = "minimises J1" if args.player == 1 else "maximises J2"
    print(f"game: {args.game}")
    print(f"player {args.player} ({goal}) against {other} = {args.against:g}   method: {args.method}")
    print(f"NO BEST RESPONSE: {message}")
    return EXIT_NO_ANSWER
