"""``ccgame cache info|clear``: the directory where built games are kept between processes."""

from __future__ import annotations

import argparse

from .common import EXIT_OK, choice_arg, print_json

__all__ = ["ACTIONS", "add_parser", "run"]

#: What ``ccgame cache`` does: show the directory, or delete its entries.
ACTIONS = ("info", "clear")


def add_parser(sub) -> None:
    c = sub.add_parser(
        "cache",
        help="the cache of built games: where it is, what it holds (info), emptying it (clear)",
        description="Built games (saddle points, error models, CasADi graphs and IPOPT solvers) are kept "
        "between processes under $CCGAME_CACHE_DIR or the user's cache directory; CCGAME_NO_CACHE=1 or "
        "ccgame --no-cache switches that off, CCGAME_CACHE_MAX_MB bounds its size.",
    )
    c.add_argument(
        "action",
        type=choice_arg("action", ACTIONS),
        help=f"one of {', '.join(ACTIONS)}",
    )
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from model.cache import CACHE

    disk = CACHE.disk
    if args.action == "clear":
        deleted = disk.clear()
        info = disk.info()
        if args.json:
            print_json({"deleted": deleted, **info.to_dict()})
        else:
            print(f"deleted {deleted} entr{'y' if deleted == 1 else 'ies'} from {info.directory}")
        return EXIT_OK
    info = disk.info()
    if args.json:
        print_json(info.to_dict())
    else:
        print(info.format())
    return EXIT_OK
