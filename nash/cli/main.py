"""The ``ccgame`` entry point: the list of commands and the exit statuses.

Every command is a module of :mod:`nash.cli` with ``add_parser(sub)`` and
``run(args) -> int``; :data:`COMMANDS` lists them in the order of
``ccgame --help``.  Exit statuses are those of :mod:`nash.cli.common`: input
errors (:class:`model.CcgameError`, argparse) print one line and exit 2, an
unexpected exception prints one line saying it is a bug and exits 3.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence

import numpy as np

from model import CcgameError, GameError

from . import analyse, br, check, compare, evaluate, gradient, plot, simulate, solve, sweep
from . import design as design_command
from .common import EXIT_BUG, EXIT_INPUT, Parser, UsageError, join_negative_numbers

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in the order of ``ccgame --help``.
COMMANDS = (check, evaluate, solve, br, gradient, compare, simulate, sweep, plot, analyse, design_command)


def build_parser() -> Parser:
    ap = Parser(prog="ccgame", description="Nash equilibria of communication-control co-design games.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ccgame`` console script; returns the exit status."""
    argv = join_negative_numbers(list(sys.argv[1:] if argv is None else argv))
    try:
        args = build_parser().parse_args(argv)
        # Floating-point warnings are not the user's concern: every result is
        # checked for finiteness where it is computed, and said when it is not.
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(args.run(args))
    except (UsageError, CcgameError) as exc:
        msg = " ".join(str(exc).split())
        game_file = getattr(locals().get("args"), "game", None)
        if isinstance(exc, GameError) and game_file and game_file not in msg:
            # Raised after the file was read (no saddle point, an overflow at its h): name the file too.
            msg = f"{game_file}: {msg}"
        print(msg if msg.startswith("ccgame") else f"ccgame: error: {msg}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("ccgame: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, its own status
        where = f" in {args.command}" if "args" in locals() else ""
        print(f"ccgame: internal error{where} (a bug in ccgame; please report it with the command line): "
              f"{type(exc).__name__}: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
