"""``ccgame check GAME``: the saddle-point controllers and the well-posedness report."""

from __future__ import annotations

import argparse

from model import load_game, well_posedness

from .common import EXIT_OK, print_json

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    c = sub.add_parser("check", help="well-posedness report and saddle-point controllers")
    c.add_argument("game", help="game TOML file")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    game = load_game(args.game)
    report = well_posedness(game)
    if args.json:
        print_json(report.to_dict())
        return EXIT_OK
    print(f"game: {args.game}  (n = {game.n}, m1 = {game.m1}, m2 = {game.m2}, h = {game.h:g})")
    print(report.format())
    return EXIT_OK
