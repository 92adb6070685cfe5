"""The ``ccgame`` entry point: the list of commands and the exit statuses.

Every command is a module of :mod:`nash.cli` with ``add_parser(sub)`` and
``run(args) -> int``; :data:`COMMANDS` lists them in the order of
``ccgame --help``.  A command module imports only the standard library and
the light name lists (:mod:`model.names`, :mod:`nash.names`) at module level;
its ``run`` imports what the command computes with.  So the complete parser
(:func:`build_parser`) is built, and ``--help`` or a refused argument
answered, without CasADi, NumPy or SciPy.

Exit statuses are those of :mod:`nash.cli.common`: input errors
(:class:`model.CcgameError`, argparse) print one line and exit 2, an
unexpected exception prints one line saying it is a bug and exits 3.  A
reader that stops early (``ccgame check GAME | head -2``) ends the command
quietly with status 0.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Sequence

from model.errors import CcgameError, GameError
from model.version import __version__

from . import analyse, br, check, compare, evaluate, gradient, plot, simulate, solve, sweep
from . import cache as cache_command
from . import design as design_command
from .common import EXIT_BUG, EXIT_INPUT, EXIT_OK, Parser, UsageError, join_negative_numbers

__all__ = ["COMMANDS", "UNCLOCKED", "build_parser", "main"]

#: The command modules, in the order of ``ccgame --help``.
COMMANDS = (
    check,
    evaluate,
    solve,
    br,
    gradient,
    compare,
    simulate,
    sweep,
    plot,
    analyse,
    design_command,
    cache_command,
)

#: Commands that run without the time limit's clock (:mod:`model.pace`): a sweep is a batch job.
UNCLOCKED = ("sweep", "cache")


def build_parser() -> Parser:
    """The complete ``ccgame`` parser: every command with all its arguments.

    Returns
    -------
    Parser
        An :class:`argparse.ArgumentParser` whose errors raise :class:`~nash.cli.common.UsageError`.
    """
    ap = Parser(prog="ccgame", description="Nash equilibria of communication-control co-design games.")
    ap.add_argument("--version", action="version", version=f"ccgame {__version__}")
    ap.add_argument(
        "--no-cache",
        action="store_true",
        help="neither read nor write the cache of built games (also: CCGAME_NO_CACHE=1; see ccgame cache)",
    )
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ccgame`` console script; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 answered, 1 a valid request without an answer, 2 bad input, 3 a bug, 130 interrupted.
    """
    started = time.monotonic()
    argv = join_negative_numbers(list(sys.argv[1:] if argv is None else argv))
    args = None
    try:
        args = build_parser().parse_args(argv)
        status = _run(args, started)
        sys.stdout.flush()  # a reader that has gone shows here, not at the interpreter's exit
        return status
    except BrokenPipeError as exc:
        if not _reader_gone():
            # A broken pipe that is not our stdout (a worker's, a socket's) is a failure, not a reader leaving.
            return _bug(args, exc)
        _discard_stdout()
        return EXIT_OK
    except (UsageError, CcgameError) as exc:
        msg = " ".join(str(exc).split())
        game_file = getattr(args, "game", None)
        if isinstance(exc, GameError) and game_file and game_file not in msg:
            # Raised after the file was read (no saddle point, an overflow at its h): name the file too.
            msg = f"{game_file}: {msg}"
        print(msg if msg.startswith("ccgame") else f"ccgame: error: {msg}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("ccgame: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, its own status
        return _bug(args, exc)


def _bug(args, exc: BaseException) -> int:
    where = f" in {args.command}" if args is not None else ""
    print(
        f"ccgame: internal error{where} (a bug in ccgame; please report it with the command line): "
        f"{type(exc).__name__}: {' '.join(str(exc).split())}",
        file=sys.stderr,
    )
    return EXIT_BUG


def _reader_gone() -> bool:
    """Whether the reader of stdout has gone (a pipe whose other end is closed reports an error)."""
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError, AttributeError):
        return True  # no descriptor left: stdout itself is what failed
    try:
        import select

        poller = select.poll()
    except (ImportError, AttributeError):  # no poll() on this platform: trust the exception
        return True
    poller.register(fd, select.POLLOUT)
    return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))


def _run(args, started: float) -> int:
    from model.pace import start_clock, stop_clock

    # The command's clock (model.pace): a loop whose measured pace would pass the time limit is
    # refused.  A sweep is a batch job, as long as the grid asked for: it runs unclocked.
    if args.command not in UNCLOCKED:
        start_clock(started=started)
    try:
        # Floating-point warnings are not the user's concern: every result is
        # checked for finiteness where it is computed, and said when it is not.
        # (NumPy's floating-point errors are RuntimeWarnings too.)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _one_line_for_the_cache(warnings.showwarning)
            if not getattr(args, "no_cache", False):
                return int(args.run(args))
            from model.cache import CACHE

            with CACHE.disk.disabled():
                return int(args.run(args))
    finally:
        stop_clock()


def _one_line_for_the_cache(show):
    """``warnings.showwarning`` that prints a :class:`~model.persistent.CacheWarning` as its one line."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        from model.persistent import CacheWarning  # imported only when something warns

        if issubclass(category, CacheWarning):
            print(str(message), file=sys.stderr if file is None else file)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def _discard_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's last flush has nowhere to fail.

    The reader of a pipe left (``ccgame ... | head``); what is still buffered is
    not wanted (the Python documentation's note on SIGPIPE).
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (captured in-process)
        pass


if __name__ == "__main__":
    sys.exit(main())
