"""``ccgame solve`` and ``ccgame br``."""

from __future__ import annotations

import argparse

from model import OptionError, load_game

from ._cliutil import positive_int_arg, print_json, prob_arg, sigma_args
from .best_response import BR_METHODS, best_response
from .equilibrium import METHODS, solve

__all__ = ["register"]


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"--seed must be a non-negative integer, got {value}")
    return value


def _player(text: str) -> int:
    if text not in ("1", "2"):
        raise argparse.ArgumentTypeError(f"--player must be 1 or 2, got {text!r}")
    return int(text)


def _sigma_default(args, method: str) -> str | None:
    # --sigma defaults to None here so that solve() can pick truncated for pgd.
    if args.truncation is not None and (args.sigma or ("truncated" if method == "pgd" else "exact")) != "truncated":
        raise OptionError(f"--truncation applies only to --sigma truncated, got --sigma {args.sigma or 'exact'}")
    return args.sigma


def cmd_solve(args) -> int:
    if args.method not in METHODS:
        raise OptionError(f"--method must be one of {list(METHODS)}, got {args.method!r}")
    game = load_game(args.game)
    res = solve(game, args.method, _sigma_default(args, args.method), args.truncation,
                starts=args.starts, seed=args.seed)
    if args.json:
        d = res.to_dict()
        if not args.runs:
            d.pop("runs")
        print_json(d)
        return 0 if res.success else 1
    label = res.sigma if res.truncation is None else f"{res.sigma}(t_p={res.truncation})"
    print(f"game: {args.game}   method: {res.method}   Sigma backend: {label}")
    print(res.message)
    for k, e in enumerate(res.equilibria):
        c = e.certificate
        tag = "CERTIFIED" if c.certified else "not certified"
        if c.certified and res.truncation is not None:
            tag += f" (for the t_p = {res.truncation} costs)"
        mark = ("  <- best (Pareto-dominates the others)"
                if res.best == k and len(res.equilibria) > 1 and c.certified else "")
        print(f"  [{k}] p* = {e.p:.10f}  q* = {e.q:.10f}   J1 = {e.J1:.10g}  J2 = {e.J2:.10g}   {tag}{mark}")
        # Gains of -1e-14 are rounding; the JSON keeps the raw values.
        print(f"      deviation gains: player 1 {max(c.deviation_gain[0], 0.0):.3g}, "
              f"player 2 {max(c.deviation_gain[1], 0.0):.3g}"
              f"   KKT residual: {max(c.kkt_residual):.2g}   rho = {c.rho:.6g}")
        if c.truncation_bound is not None:
            print(f"      truncation bound ||Sigma_inf - Sigma^(t_p)||_F <= {c.truncation_bound:.3e}")
        if not c.certified:
            print(f"      why not certified: {c.reason}")
    if len(res.equilibria) > 1 and res.best is None:
        print(f"  no equilibrium dominates all others; Pareto front: {list(res.pareto)}")
    print(f"runs: {sum(r.success for r in res.runs)}/{len(res.runs)} succeeded; iterations {res.nit}, "
          f"evaluations {res.nfev} (cost) + {res.ngev} (derivative); wall time {res.wall_time_s:.3f} s "
          f"(build {res.setup_time_s:.3f} s, solve {res.solve_time_s:.3f} s, certify {res.certify_time_s:.3f} s)")
    return 0 if res.success else 1


def cmd_br(args) -> int:
    if args.method not in BR_METHODS:
        raise OptionError(f"--method must be one of {list(BR_METHODS)}, got {args.method!r}")
    game = load_game(args.game)
    sigma = args.sigma or "exact"
    if args.truncation is not None and sigma != "truncated":
        raise OptionError(f"--truncation applies only to --sigma truncated, got --sigma {sigma}")
    r = best_response(game, args.player, args.against, args.method, sigma, args.truncation)
    if args.json:
        print_json(r.to_dict())
        return 0 if r.success else 1
    own, other = ("p", "q") if r.player == 1 else ("q", "p")
    goal = "minimises J1" if r.player == 1 else "maximises J2"
    print(f"game: {args.game}   player {r.player} ({goal}) against {other} = {r.against:g}   method: {r.method}")
    if r.success:
        print(f"best response {own} = {r.x:.12g}   J{r.player} = {r.J:.12g}   rho = {r.rho:.6g}")
        if r.active_bound:
            print(f"on the {r.active_bound} bound of [0, 1] (multiplier {r.multiplier:.4g})")
        print(r.message)
    else:
        print(f"FAILED ({r.status}): {r.message}")
    print(f"iterations {r.nit}, evaluations {r.nfev} + {r.ngev}; wall time {r.wall_time_s * 1e3:.2f} ms")
    return 0 if r.success else 1


def register(sub) -> None:
    s = sub.add_parser("solve", help="Nash equilibria, each with its certificate")
    s.add_argument("game", help="game TOML file")
    s.add_argument("--method", default="mcp", help=f"one of {', '.join(METHODS)} (default mcp)")
    sigma_args(s)
    s.set_defaults(sigma=None)
    s.add_argument("--starts", type=positive_int_arg("--starts"), default=None,
                   help="at most K starts: the admissible local minima of the KKT residual on a grid, "
                        "random points if all fail (default 9); pgd: K random starts (default 10)")
    s.add_argument("--seed", type=_seed, default=0, help="seed of random starts (default 0)")
    s.add_argument("--runs", action="store_true", help="include every start's run in the JSON")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_solve)

    b = sub.add_parser("br", help="one player's best response to a fixed opponent")
    b.add_argument("game", help="game TOML file")
    b.add_argument("--player", type=_player, required=True, help="1 (chooses p) or 2 (chooses q)")
    b.add_argument("--against", type=prob_arg("--against"), required=True,
                   help="the opponent's probability of not transmitting")
    b.add_argument("--method", default="ipopt", help=f"one of {', '.join(BR_METHODS)} (default ipopt)")
    sigma_args(b)
    b.set_defaults(sigma=None)
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_br)
