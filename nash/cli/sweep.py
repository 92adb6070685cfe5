"""``ccgame sweep GAME --param NAME=SPEC ... --out FILE.csv``: certified equilibria over a parameter grid."""

from __future__ import annotations

import argparse
import sys

from model.names import SCALAR_PARAMETERS

from ..names import CONNECT_TIMEOUT_S, SCREEN_GRID, SCREEN_GRID_LARGE, SCREEN_LARGE_N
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


def add_parser(sub) -> None:
    s = sub.add_parser(
        "sweep",
        help="certified equilibria over a grid of parameters (resumable CSV; "
        "local processes or a Dask cluster)",
    )
    s.add_argument("game", help="game TOML file")
    s.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=SPEC",
        help="a swept parameter: NAME=start:stop:count or NAME=a,b,c; NAME is "
        f"{', '.join(SCALAR_PARAMETERS)}, or a matrix entry such as A[0,0]; repeat for a grid",
    )
    s.add_argument("--out", required=True, metavar="FILE", help="CSV file of the rows (one per equilibrium)")
    where = s.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int_arg("--workers", 0),
        default=None,
        help="local worker processes (default: every core; 0: in this process)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        default=None,
        help=f"address of a Dask scheduler, e.g. tcp://host:8786 (given up after "
        f"{CONNECT_TIMEOUT_S:g} s if unreachable)",
    )
    existing = s.add_mutually_exclusive_group()
    existing.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out, skipping finished points"
    )
    existing.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    s.add_argument(
        "--chunk-size",
        type=int_arg("--chunk-size", 1),
        default=None,
        help="neighbouring points per task (default 64); each starts with a cold solve",
    )
    s.add_argument("--no-continuation", action="store_true", help="solve every point from scratch")
    add_backend_args(s, default=None)
    s.add_argument(
        "--screen",
        type=int_arg("--screen", 3),
        default=None,
        help=f"points per axis of each cold solve's screening grid (default {SCREEN_GRID}, "
        f"{SCREEN_GRID_LARGE} above n = {SCREEN_LARGE_N})",
    )
    s.add_argument(
        "--quiet", action="store_true", help="no progress bar (it is shown only on a terminal anyway)"
    )
    s.add_argument("--json", action="store_true", help="machine-readable summary")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:

    from ..sweeps import SweepInterrupted, sweep

    sigma, truncation = backend_choice(args)
    game = load_game_for("sweep", args.game)
    try:
        res = sweep(
            game,
            args.param,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            overwrite=args.overwrite,
            chunk_size=args.chunk_size,
            sigma=sigma or "auto",
            truncation=truncation,
            screen=args.screen,
            continuation=not args.no_continuation,
            progress=False if args.quiet else None,
        )
    except SweepInterrupted as exc:
        print(exc.result.format(), file=sys.stderr)
        return 130
    if args.json:
        print_json(res.to_dict())
    else:
        print(res.format())
    return EXIT_OK if res.all_certified else EXIT_NO_ANSWER
