"""``ccgame check GAME``: the saddle-point controllers and the well-posedness report."""

from __future__ import annotations

import argparse

from model.blas import single_threaded

from .common import EXIT_OK, load_game_for, print_json

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    c = sub.add_parser("check", help="well-posedness report and saddle-point controllers")
    c.add_argument("game", help="game TOML file")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(run=run)


# The checks are O(n³)–O(n⁴) dense linear algebra on matrices of a few hundred rows, where
# OpenBLAS's threads only wait for each other on a busy machine.
@single_threaded
def run(args: argparse.Namespace) -> int:
    from model import discretize, well_posedness

    game = load_game_for("check", args.game)
    report = well_posedness(game)
    # The error model at the file's h is what every other command needs; a step
    # it cannot represent (NumericalRangeError, naming h and the range that
    # works) is reported here too rather than only by the next command.
    em = discretize(game)
    if args.json:
        print_json(
            {
                **report.to_dict(),
                "h": game.h,
                "discretization": game.discretization,
                "J_tilde_star": em.J_tilde_star,
            }
        )
        return EXIT_OK
    print(f"game: {args.game}  (n = {game.n}, m1 = {game.m1}, m2 = {game.m2}, h = {game.h:g})")
    print(report.format())
    print(
        f"error model at h = {game.h:g} ({game.discretization}): J~* = J* + phi(h)/h = {em.J_tilde_star:.10g}"
    )
    return EXIT_OK
