"""The ``ccgame`` command line.

Every input error (a bad game file, an option out of range) is printed as one
line on stderr and the exit status is 2.  A valid request with no answer — a
point outside the admissible set for ``eval``, no certified equilibrium for
``solve``, no best response for ``br`` — is reported on stdout with exit status 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from model import CcgameError, cost_model, load_game, well_posedness

from ._cliutil import Parser, UsageError, fmt_matrix, print_json, prob_arg, resolve_truncation, sigma_args

__all__ = ["main"]


def cmd_check(args) -> int:
    game = load_game(args.game)
    report = well_posedness(game)
    if args.json:
        print_json(report.to_dict())
        return 0
    s = report.saddle
    print(f"game: {args.game}  (n = {game.n}, m1 = {game.m1}, m2 = {game.m2}, h = {game.h:g})")
    print("P (GARE solution):")
    print(fmt_matrix(s.P))
    print(f"J* = tr(P G G') = {s.J_star:.10g}")
    print("K1 = R1^-1 B1' P:")
    print(fmt_matrix(s.K1))
    print("K2 = R2^-1 B2' P:")
    print(fmt_matrix(s.K2))
    print("well-posedness checks:")
    print(report.format())
    verdict = "well posed" if report.ok else "NOT well posed"
    if report.warnings:
        verdict += f" (warnings: {', '.join(c.name for c in report.warnings)})"
    print(f"verdict: {verdict}")
    return 0


def cmd_eval(args) -> int:
    game = load_game(args.game)
    cm = cost_model(game, args.sigma, resolve_truncation(args))
    ev = cm.evaluate(args.p, args.q)
    if args.json:
        d = ev.to_dict()
        out = {k: d[k] for k in ("p", "q", "J1", "J2", "rho", "admissible", "Sigma", "truncation_bound",
                                 "sigma", "truncation")}
        out["J_tilde_star"] = cm.error_model.J_tilde_star
        print_json(out)
        return 0 if ev.admissible else 1
    label = cm.backend.label()
    print(f"game: {args.game}   Sigma backend: {label}")
    print(f"p = {ev.p:g}, q = {ev.q:g}   rho(p, q) = {ev.rho:.10g}")
    if not ev.admissible:
        print("NOT ADMISSIBLE: rho >= 1, the error covariance has no steady state; no cost is defined here.")
        return 1
    print(f"J1 = {ev.J1:.12g}   (player 1 minimises)")
    print(f"J2 = {ev.J2:.12g}   (player 2 maximises)")
    print(f"J~* = J* + phi(h)/h = {cm.error_model.J_tilde_star:.12g}")
    if ev.truncation_bound is not None:
        print(f"truncation bound ||Sigma_inf - Sigma^(t_p)||_F <= {ev.truncation_bound:.3e}")
    print("Sigma_inf:")
    print(fmt_matrix(ev.Sigma))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = Parser(prog="ccgame", description="Nash equilibria of communication-control co-design games.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)

    c = sub.add_parser("check", help="well-posedness report and saddle-point controllers")
    c.add_argument("game", help="game TOML file")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(func=cmd_check)

    e = sub.add_parser("eval", help="evaluate J1, J2 and Sigma_inf at (p, q)")
    e.add_argument("game", help="game TOML file")
    e.add_argument("--p", type=prob_arg("--p"), required=True, help="player 1's probability of NOT transmitting")
    e.add_argument("--q", type=prob_arg("--q"), required=True, help="player 2's probability of NOT transmitting")
    sigma_args(e)
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=cmd_eval)

    _register_extra(sub)
    return ap


def _register_extra(sub) -> None:
    """Subcommands of the solving side (added by :mod:`nash`)."""
    from . import commands

    commands.register(sub)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ccgame`` console script; returns the exit status."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except (UsageError, CcgameError) as exc:
        msg = str(exc).replace("\n", " ")
        print(msg if msg.startswith("ccgame") else f"ccgame: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ccgame: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
