"""``ccgame eval GAME --p P --q Q``: both costs, ρ and Σ∞ at one point."""

from __future__ import annotations

import argparse

from model import cost_model, load_game

from .common import EXIT_NO_ANSWER, EXIT_OK, add_backend_args, backend_choice, print_json, prob_arg

__all__ = ["add_parser", "run"]

_JSON_KEYS = ("p", "q", "J1", "J2", "rho", "admissible", "Sigma", "truncation_bound", "sigma", "truncation")


def add_parser(sub) -> None:
    e = sub.add_parser("eval", help="evaluate J1, J2 and Sigma_inf at (p, q)")
    e.add_argument("game", help="game TOML file")
    e.add_argument("--p", type=prob_arg("--p"), required=True, help="player 1's probability of NOT transmitting")
    e.add_argument("--q", type=prob_arg("--q"), required=True, help="player 2's probability of NOT transmitting")
    add_backend_args(e)
    e.add_argument("--json", action="store_true", help="machine-readable output")
    e.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    sigma, truncation = backend_choice(args)
    game = load_game(args.game)
    cm = cost_model(game, sigma, truncation)
    ev = cm.evaluate(args.p, args.q)
    status = EXIT_OK if ev.admissible else EXIT_NO_ANSWER
    if args.json:
        d = ev.to_dict()
        print_json({**{k: d[k] for k in _JSON_KEYS}, "J_tilde_star": cm.error_model.J_tilde_star})
        return status
    print(f"game: {args.game}   Sigma backend: {cm.backend.label()}")
    print(ev.format(cm.error_model.J_tilde_star))
    return status
