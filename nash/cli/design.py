"""``ccgame design GAME --target-rates R1,R2 | --cost TERM=W,...``: prices for target rates, or for a designer's cost."""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import COST_TERMS, DEFAULT_PRICE_BOUNDS, DESIGN_COST_MAX_ITER, DESIGN_MAX_ITER, DESIGN_PARAMETERS
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    backend_choice,
    int_arg,
    load_game_for,
    print_json,
)

__all__ = ["add_parser", "run"]


def _pair(name: str):
    def parse(text: str) -> tuple[float, float]:
        parts = [v for v in text.split(",")]
        try:
            values = tuple(float(v) for v in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be two numbers A,B, got {text!r}") from None
        if len(values) != 2:
            raise argparse.ArgumentTypeError(f"{name} must be two numbers A,B, got {text!r}")
        return values

    return parse


def _cost(text: str) -> dict[str, float]:
    out = {}
    for part in (v.strip() for v in text.split(",") if v.strip()):
        key, eq, value = part.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"--cost must be TERM=WEIGHT,... with terms {', '.join(COST_TERMS)}, got {text!r}"
            ) from None
        if not eq:
            raise argparse.ArgumentTypeError(f"--cost must be TERM=WEIGHT,..., got {text!r}")
    if not out:
        raise argparse.ArgumentTypeError(f"--cost must name at least one term, got {text!r}")
    return out


def _names(text: str) -> list[str]:
    names = [v.strip() for v in text.split(",") if v.strip()]
    if not names:
        raise argparse.ArgumentTypeError(
            f"--free must name {' and/or '.join(DESIGN_PARAMETERS)}, got {text!r}"
        )
    return names


def add_parser(sub) -> None:
    d = sub.add_parser("design", help="the communication prices whose equilibrium transmits at target rates")
    d.add_argument("game", help="game TOML file (its prices are the starting point)")
    d.add_argument(
        "--target-rates",
        type=_pair("--target-rates"),
        default=None,
        metavar="R1,R2",
        help="transmission rates 1 - p*, 1 - q*, each in (0, 1)",
    )
    d.add_argument(
        "--cost",
        type=_cost,
        default=None,
        metavar="TERM=W,...",
        help=f"instead of target rates: minimise a designer's cost, weights of {', '.join(COST_TERMS)} "
        "(E: the estimation part both costs share; rate1 = 1 - p*), e.g. E=1,rate1=20,rate2=20",
    )
    d.add_argument(
        "--free",
        type=_names,
        default=list(DESIGN_PARAMETERS),
        help=f"prices to move (default {','.join(DESIGN_PARAMETERS)})",
    )
    d.add_argument(
        "--bounds",
        type=_pair("--bounds"),
        default=DEFAULT_PRICE_BOUNDS,
        metavar="LO,HI",
        help=f"bounds of every free price (default {DEFAULT_PRICE_BOUNDS[0]:g},{DEFAULT_PRICE_BOUNDS[1]:g})",
    )
    d.add_argument(
        "--max-iter",
        type=int_arg("--max-iter", 1),
        default=None,
        help=f"outer IPOPT iterations (default {DESIGN_MAX_ITER} for target rates, {DESIGN_COST_MAX_ITER} "
        "for a cost)",
    )
    add_backend_args(d)
    d.add_argument(
        "--plot",
        metavar="FILE",
        default=None,
        help="also write the figure (format from the suffix): the target, the iterates and the rates "
        "the prices reach on a log grid of the bounds (with --json, under the key reachable)",
    )
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:

    from ..analysis import NoEquilibriumError
    from ..output import check_output_path

    if (args.target_rates is None) == (args.cost is None):
        raise OptionError("give exactly one of --target-rates R1,R2 and --cost TERM=W,...")
    sigma, truncation = backend_choice(args)
    if args.plot is not None:
        if args.cost is not None:
            raise OptionError(
                "--plot draws the reachable rates of --target-rates; it has no figure for --cost"
            )
        check_output_path(args.plot, "plot file", plot=True)
    game = load_game_for("design", args.game)
    try:
        return _run(args, game, sigma or "auto", truncation)
    except NoEquilibriumError as exc:  # a valid request without an answer: exit 1, the reason on stdout
        if args.json:
            print_json({"equilibrium": None, "message": str(exc)})
        else:
            print(f"game: {args.game}\nNO CERTIFIED EQUILIBRIUM: {exc}")
        return EXIT_NO_ANSWER


def _run(args: argparse.Namespace, game, sigma: str, truncation: int | None) -> int:
    from ..analysis import design, design_for_cost
    from ..plot import plot_design

    if args.cost is not None:
        cres = design_for_cost(
            game,
            args.cost,
            args.free,
            sigma,
            truncation,
            bounds=args.bounds,
            max_iter=args.max_iter or DESIGN_COST_MAX_ITER,
        )
        if args.json:
            print_json(cres.to_dict())
        else:
            print(cres.format(args.game))
        return EXIT_OK if cres.success else EXIT_NO_ANSWER
    res = design(
        game,
        args.target_rates,
        args.free,
        sigma,
        truncation,
        bounds=args.bounds,
        max_iter=args.max_iter or DESIGN_MAX_ITER,
    )
    reach = None
    if args.plot is not None:
        from ..analysis import reachable_rates
        from ..plot import save_figure

        # The rates the prices reach, over the bounds the design itself used.
        reach = reachable_rates(game, res.free, res.bounds, sigma=sigma, truncation=truncation)
        save_figure(plot_design(res, reach), args.plot)
    if args.json:
        print_json(res.to_dict() if reach is None else {**res.to_dict(), "reachable": reach.to_dict()})
    else:
        print(res.format(args.game))
        if reach is not None:
            print(reach.format())
            print(f"figure written to {args.plot}")
    return EXIT_OK if res.reached else EXIT_NO_ANSWER
