"""``ccgame gradient GAME --p P --q Q``: the derivatives of both costs at a point, from up to five sources.

    ccgame gradient GAME.toml --p P --q Q [--truncation N] [--json] [--expr] [--codegen DIR]

Everything is computed before anything is printed, so a bad input (an
unwritable ``--codegen`` directory, a finite-difference step too large for the
point) produces one error line and no partial output.  A point outside the
admissible set is a valid request without an answer (no cost, so no
derivative, exists there): exit status 1, said on stdout.  Sources too large
for the game are listed as not run, with why; ``--expr`` and ``--codegen``
need the symbolic exact solve's SX graph (n ≤ 4) and say so, before any work,
when it does not fit.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from model.errors import OptionError, ProblemSizeError
from model.names import DEFAULT_TRUNCATION

from ..names import DEFAULT_FD_HESSIAN_STEP, DEFAULT_FD_STEP, MAX_PRINT_TRUNCATION
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    load_game_for,
    positive_float_arg,
    positive_int_arg,
    print_json,
    prob_arg,
)

__all__ = ["add_parser", "run"]

#: ``t_p`` used to print the truncated expressions when ``--truncation`` is
#: not given or too large to print.
PRINT_TRUNCATION = 3


def add_parser(sub) -> None:
    g = sub.add_parser(
        "gradient",
        help="derivatives of J1, J2 at (p, q): CasADi AD (exact and structured backends), truncated "
        "series, Sylvester formula, finite differences; symbolic expressions; C code",
    )
    g.add_argument("game", help="game TOML file")
    g.add_argument(
        "--p", type=prob_arg("--p"), required=True, help="player 1's probability of NOT transmitting"
    )
    g.add_argument(
        "--q", type=prob_arg("--q"), required=True, help="player 2's probability of NOT transmitting"
    )
    g.add_argument(
        "--truncation",
        type=positive_int_arg("--truncation"),
        default=None,
        help=f"t_p of the truncated source (default {DEFAULT_TRUNCATION})",
    )
    g.add_argument(
        "--fd-step",
        type=positive_float_arg("--fd-step", 0.01),
        default=DEFAULT_FD_STEP,
        help=f"finite-difference step for gradients (default {DEFAULT_FD_STEP:g})",
    )
    g.add_argument(
        "--fd-hessian-step",
        type=positive_float_arg("--fd-hessian-step", 0.01),
        default=DEFAULT_FD_HESSIAN_STEP,
        help=f"finite-difference step for Hessians (default {DEFAULT_FD_HESSIAN_STEP:g})",
    )
    g.add_argument("--json", action="store_true", help="machine-readable output")
    g.add_argument(
        "--expr",
        action="store_true",
        help="print the symbolic expressions of J1 and dJ1/dp (exact backend, and truncated "
        f"backend at the given --truncation if <= {MAX_PRINT_TRUNCATION}, "
        f"else t_p = {PRINT_TRUNCATION})",
    )
    g.add_argument(
        "--codegen",
        metavar="DIR",
        help="write C code of the exact backend's J1, J2, gradients and Hessians into DIR",
    )
    g.set_defaults(run=run)


def _expressions(game, truncation: int | None) -> dict[str, Any]:
    from ..symbolic import expression_string, graph_stats

    t_print = (
        truncation if truncation is not None and truncation <= MAX_PRINT_TRUNCATION else PRINT_TRUNCATION
    )
    out: dict[str, Any] = {
        "exact": {w: expression_string(game, w, "exact") for w in ("J1", "dJ1_dp")},
        "truncated": {w: expression_string(game, w, "truncated", t_print) for w in ("J1", "dJ1_dp")},
        "truncated_t_p": t_print,
    }
    if t_print != truncation:
        t_used = DEFAULT_TRUNCATION if truncation is None else truncation
        out["note"] = (
            f"truncated expressions printed at t_p = {t_print}; the t_p = {t_used} graph of "
            f"J1 has {_nodes(graph_stats(game, 'truncated', t_used)['J1'])}"
        )
    return out


def _nodes(stats) -> str:
    """``"1234 SX nodes"``: a graph's size with its symbol type (the truncated series is MX from n = 3)."""
    return f"{stats.n_nodes} {stats.symbol} nodes"


def _not_admissible(args: argparse.Namespace, rho: float) -> int:
    """Outside the admissible set no cost, hence no derivative, exists: exit 1, said on stdout."""
    message = (
        f"(p, q) = ({args.p:g}, {args.q:g}) is outside the admissible set: rho(p, q) = {rho:.6g} >= 1, "
        "the error covariance has no steady state, so no cost and no derivative is defined here"
    )
    if args.json:
        print_json(
            {"game": args.game, "p": args.p, "q": args.q, "rho": rho, "admissible": False, "message": message}
        )
    else:
        print(f"game: {args.game}   (p, q) = ({args.p:g}, {args.q:g})   rho(p, q) = {rho:.10g}")
        print(f"NOT ADMISSIBLE: {message}")
    return EXIT_NO_ANSWER


def _check_symbolic_fits(game, args: argparse.Namespace) -> None:
    """``--expr`` and ``--codegen`` print or compile the symbolic solve's SX graph: refuse, before any
    work, a game too large for it."""
    if not (args.expr or args.codegen is not None):
        return
    from model.sigma import make_sigma_backend

    from ..symbolic import scalar_backend

    flag = "--expr" if args.expr else "--codegen"
    backend = make_sigma_backend(scalar_backend("exact"))
    excess = backend.estimate(game.n).excess()
    if excess is not None:
        raise OptionError(
            f"{flag} needs the symbolic (SX) graph of the exact solve ({backend.label()}), which "
            f"n = {game.n} is too large for: it would need {excess}"
        )


def _rho_within_limit(model, p: float, q: float) -> float:
    """``ρ(p, q)`` within the share of the time limit ``ccgame eval`` gives it; past it, refused with the
    bound proved on the way.  Kept by the structured solver, so the report's own calls are free."""
    import time

    from model import spectral_radius
    from model.admissible import DENSE_MAX_N
    from model.budget import ENV_TIME_LIMIT, time_limit
    from model.perron import RhoDeadline
    from model.structured_stein import structured_stein

    from .evaluate import RHO_SHARE

    limit = time_limit()
    if model.n <= DENSE_MAX_N or not math.isfinite(limit):
        return spectral_radius(model, p, q)
    seconds = RHO_SHARE * limit
    try:
        return structured_stein(model).rho(p, q, deadline=time.monotonic() + seconds)
    except RhoDeadline as stop:
        raise ProblemSizeError(
            f"rho at (p, q) = ({p:g}, {q:g}) was not found within {seconds:g} s ({RHO_SHARE:g} of the "
            f"{limit:g} s limit; proved so far: rho <= {stop.upper:.6g}), and the report of the derivatives "
            f"needs it: ccgame eval gives the costs with the bound; set {ENV_TIME_LIMIT}=SECONDS (0 for no "
            "limit) to let rho take what it needs"
        ) from None


def run(args: argparse.Namespace) -> int:
    from model import discretize

    from ..gradient import inspect_gradients, value_backend
    from ..symbolic import export_c_code, graph_stats

    game = load_game_for("gradient", args.game)
    value_backend(game)  # a game too large for every source is refused before ρ is computed
    _check_symbolic_fits(game, args)
    rho = _rho_within_limit(discretize(game), args.p, args.q)
    if not rho < 1.0:
        return _not_admissible(args, rho)
    t_p = DEFAULT_TRUNCATION if args.truncation is None else args.truncation
    report = inspect_gradients(
        game, args.p, args.q, truncation=t_p, fd_step=args.fd_step, fd_hessian_step=args.fd_hessian_step
    )
    # Sizes of the symbolic graphs that were built (the structured one is a numeric Callback node).
    stats = {
        sigma: graph_stats(game, sigma, t)
        for sigma, source, t in (("exact", "ad", None), ("truncated", "truncated", t_p))
        if source not in report.not_run
    }
    expressions = _expressions(game, args.truncation) if args.expr else None
    files = export_c_code(game, args.codegen) if args.codegen is not None else None

    if args.json:
        out = {"game": args.game, **report.to_dict()}
        out["graph"] = {k: v.to_dict() for k, v in stats.items()}
        if expressions is not None:
            out["expressions"] = expressions
        if files is not None:
            out["codegen"] = {"directory": args.codegen, "files": [str(f) for f in files], "backend": "exact"}
        print_json(out)
        return EXIT_OK

    print(f"game: {args.game}   " + report.format_header())
    print()
    print(report.format())
    print()
    if stats:
        from model.sigma.truncated import SX_MAX_N

        print(
            "graph sizes (nodes / instructions; exact: MX around one LU node, "
            f"truncated: SX up to n = {SX_MAX_N}, MX above):"
        )
        for s in stats.values():
            print(s.format())
    if expressions is not None:
        print()
        print("J1, exact backend:")
        print("  " + expressions["exact"]["J1"])
        print("dJ1/dp, exact backend:")
        print("  " + expressions["exact"]["dJ1_dp"])
        t_print = expressions["truncated_t_p"]
        print(f"J1, truncated backend at t_p = {t_print}:")
        print("  " + expressions["truncated"]["J1"])
        print(f"dJ1/dp, truncated backend at t_p = {t_print}:")
        print("  " + expressions["truncated"]["dJ1_dp"])
        if "note" in expressions:
            print(f"note: {expressions['note']}")
    if files is not None:
        print()
        print(f"C code of the exact backend written to {args.codegen}:")
        for f in files:
            print(f"  {f}")
    return EXIT_OK
