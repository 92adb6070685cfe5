"""Argument parsing and output helpers shared by every ``ccgame`` command.

Exit statuses, for every command:

``0``  the request was answered;
``1``  a valid request without an answer (``eval`` or ``gradient`` at a point
       outside the admissible set, no certified equilibrium, no best
       response — including none admissible against the opponent —, no
       certified reference, a design that starts from no certified equilibrium
       or does not reach its target) — said on stdout;
``2``  bad input (file, field, option, number out of range, a game whose
       numbers overflow double precision) — one line on stderr naming the
       field, the expected and the found;
``3``  an internal error, i.e. a bug in ccgame — one line on stderr;
``130`` interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Sequence
from typing import Any

from model.errors import OptionError
from model.names import (
    AUTO,
    DEFAULT_TRUNCATION,
    GAME_POLICY_CLASSES,
    OPEN_LOOP_CLASSES,
    POLICY_CLASSES,
    SIGMA_CHOICES,
)

__all__ = [
    "EXIT_BUG",
    "EXIT_INPUT",
    "EXIT_NO_ANSWER",
    "EXIT_OK",
    "Parser",
    "UsageError",
    "add_backend_args",
    "add_policy_args",
    "add_policy_class_args",
    "backend_choice",
    "choice_arg",
    "int_arg",
    "join_negative_numbers",
    "jsonable",
    "matrix_arg",
    "method_option",
    "no_answer",
    "nonnegative_int_arg",
    "policy_classes",
    "policy_pair",
    "positive_float_arg",
    "positive_int_arg",
    "print_json",
    "prob_arg",
    "threshold_arg",
]

EXIT_OK = 0
EXIT_NO_ANSWER = 1
EXIT_INPUT = 2
EXIT_BUG = 3


class UsageError(Exception):
    """A command line argparse rejects (one line, exit status 2)."""


class Parser(argparse.ArgumentParser):
    """The parser of every command: errors as one line, and options only by their full names.

    Abbreviations are off: with them ``--p`` would silently mean ``--points`` where a command has no
    ``--p`` of its own.

    Parameters
    ----------
    *args, **kwargs
        As for :class:`argparse.ArgumentParser`.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, not argparse's usage block
        raise UsageError(f"{self.prog}: {message}")


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy types as Python ones and non-finite floats as ``None``."""
    import numpy as np  # only a command that has computed something prints JSON

    def convert(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {str(k): convert(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [convert(v) for v in obj]
        if isinstance(obj, np.ndarray):
            return convert(obj.tolist())
        if isinstance(obj, (np.floating, float)):
            x = float(obj)
            return x if math.isfinite(x) else None
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.bool_):
            return bool(obj)
        return obj

    return convert(obj)


def no_answer(args: argparse.Namespace, message: str) -> int:
    """Say why a valid request has no answer (its JSON with ``--json``) and return :data:`EXIT_NO_ANSWER`."""
    if getattr(args, "json", False):
        print_json({"game": getattr(args, "game", None), "answered": False, "message": message})
    else:
        if getattr(args, "game", None) is not None:
            print(f"game: {args.game}")
        print(message)
    return EXIT_NO_ANSWER


def print_json(obj: Any) -> None:
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def prob_arg(name: str):
    """argparse type: a probability in ``[0, 1]``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not 0.0 <= value <= 1.0:  # NaN fails too
            raise argparse.ArgumentTypeError(f"{name} must be a number in [0, 1], got {text!r}")
        return value

    return parse


def choice_arg(name: str, choices: Sequence[str]):
    """argparse type: one of ``choices`` (refused while parsing, before anything is imported or read)."""

    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"{name} must be one of {list(choices)}, got {text!r}")
        return text

    return parse


def int_arg(name: str, minimum: int):
    """argparse type: an integer ``>= minimum``."""
    return _int_arg(name, minimum)


def _int_arg(name: str, minimum: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= {minimum}, got {value}")
        return value

    return parse


def positive_float_arg(name: str, maximum: float = math.inf):
    """argparse type: a finite number in ``(0, maximum]``."""
    want = "a positive number" if maximum == math.inf else f"a number in (0, {maximum:g}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {want}, got {text!r}") from None
        if not (math.isfinite(value) and 0.0 < value <= maximum):
            raise argparse.ArgumentTypeError(f"{name} must be {want}, got {text!r}")
        return value

    return parse


def positive_int_arg(name: str):
    """argparse type: an integer ``>= 1``."""
    return _int_arg(name, 1)


def nonnegative_int_arg(name: str):
    """argparse type: an integer ``>= 0``."""
    return _int_arg(name, 0)


def method_option(text: str) -> tuple[str, int | float | str]:
    """argparse type: ``NAME=VALUE``; the value as a number when it reads as one (an integer when written as
    one), else as given, so that the method checks the name before the value."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"--option must be NAME=VALUE, got {text!r}")
    number: int | float | str
    try:
        number = int(value)
    except ValueError:
        try:
            number = float(value)
        except ValueError:
            number = value
    return name.strip(), number


def add_backend_args(
    ap: argparse.ArgumentParser, default: str | None = "auto", shown: str | None = None
) -> None:
    """``--sigma`` and ``--truncation``; ``default=None`` lets the called function choose.

    ``shown`` is the default as the help states it (e.g. a method's own default backend).
    """
    shown = shown or default or AUTO
    ap.add_argument(
        "--sigma",
        type=choice_arg("--sigma", SIGMA_CHOICES),
        default=default,
        help=f"Sigma backend: one of {', '.join(SIGMA_CHOICES)}; {AUTO} chooses by the game's size "
        f"(default {shown})",
    )
    ap.add_argument(
        "--truncation",
        type=positive_int_arg("--truncation"),
        default=None,
        help=f"t_p of the truncated backend (default {DEFAULT_TRUNCATION})",
    )


def threshold_arg(name: str):
    """argparse type: a threshold ``δ >= 0``, or ``inf`` (never transmit)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not value >= 0.0:  # NaN fails too
            raise argparse.ArgumentTypeError(
                f"{name} must be a number >= 0 (or inf: never transmit), got {text!r}"
            )
        return value

    return parse


def matrix_arg(name: str):
    """argparse type: a matrix written by rows, entries separated by commas and rows by semicolons (``"2,0;0,1"``);
    a single number is a 1×1 matrix."""

    def parse(text: str) -> list[list[float]]:
        try:
            rows = [[float(v) for v in row.split(",")] for row in text.split(";")]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be a matrix written by rows, such as '2,0;0,1' (or one number), got {text!r}"
            ) from None
        if len({len(r) for r in rows}) != 1:
            raise argparse.ArgumentTypeError(f"{name} must have rows of equal length, got {text!r}")
        return rows

    return parse


def add_policy_args(
    ap: argparse.ArgumentParser, point: str = "the point", classes: Sequence[str] = OPEN_LOOP_CLASSES
) -> None:
    """The scheduling policies of both players: ``--policy``, ``--policy1/2``, ``--p/--q``, ``--period1/2``, ``--offset1/2``
    and, where ``classes`` has ``threshold``, ``--delta1/2`` and ``--weight1/2``.

    A Bernoulli player is given by its probability of not transmitting (``--p`` for player 1, ``--q`` for
    player 2), a periodic one by its period and offset, a threshold one by its threshold and weight.
    ``point`` says what the values are, in the help.
    """
    names = ", ".join(classes)
    ap.add_argument(
        "--policy",
        type=choice_arg("--policy", classes),
        default=None,
        help=f"both players' scheduling class: one of {names} (default {classes[0]}, the paper's coin flip)",
    )
    for i, prob in ((1, "--p"), (2, "--q")):
        ap.add_argument(
            f"--policy{i}",
            type=choice_arg(f"--policy{i}", classes),
            default=None,
            help=f"player {i}'s class, overriding --policy",
        )
    ap.add_argument(
        "--p",
        type=prob_arg("--p"),
        default=None,
        help=f"a Bernoulli player 1's probability of NOT transmitting ({point})",
    )
    ap.add_argument(
        "--q", type=prob_arg("--q"), default=None, help=f"a Bernoulli player 2's, likewise ({point})"
    )
    for i in (1, 2):
        ap.add_argument(
            f"--period{i}",
            type=int_arg(f"--period{i}", 1),
            default=None,
            help=f"a periodic player {i}'s steps between transmissions ({point})",
        )
        ap.add_argument(
            f"--offset{i}",
            type=int_arg(f"--offset{i}", 0),
            default=None,
            help=f"a periodic player {i}'s first transmitting step, in [0, period{i}) (default 0)",
        )
    if "threshold" in classes:
        for i in (1, 2):
            ap.add_argument(
                f"--delta{i}",
                type=threshold_arg(f"--delta{i}"),
                default=None,
                help=f"a threshold player {i}'s threshold: it transmits when e{i}' S{i} e{i} >= delta{i}^2 "
                "(0: every step, inf: never)",
            )
            ap.add_argument(
                f"--weight{i}",
                type=matrix_arg(f"--weight{i}"),
                default=None,
                help=f"a threshold player {i}'s weight S{i}, n x n symmetric positive definite, by rows "
                "('2,0;0,1'; default the identity)",
            )


def add_policy_class_args(ap: argparse.ArgumentParser) -> None:
    """The players' scheduling classes only: ``--policy``, ``--policy1``, ``--policy2`` (a game's strategy spaces)."""
    classes = ", ".join(GAME_POLICY_CLASSES)
    ap.add_argument(
        "--policy",
        type=choice_arg("--policy", GAME_POLICY_CLASSES),
        default=None,
        help=f"both players' scheduling class: one of {classes} (default {GAME_POLICY_CLASSES[0]}, the paper's coin flip)",
    )
    for i in (1, 2):
        ap.add_argument(
            f"--policy{i}",
            type=choice_arg(f"--policy{i}", GAME_POLICY_CLASSES),
            default=None,
            help=f"player {i}'s class, overriding --policy",
        )


def policy_classes(args: argparse.Namespace) -> tuple[str, str]:
    """Each player's scheduling class from ``--policy``, ``--policy1``, ``--policy2``."""
    both = args.policy or POLICY_CLASSES[0]
    return args.policy1 or both, args.policy2 or both


def policy_pair(args: argparse.Namespace, required: bool = True) -> tuple[Any, Any]:
    """Both players' policies from the arguments (:func:`add_policy_args`), each checked against its class.

    A value of the other class is refused (``--p`` for a periodic player 1, ``--period1`` for a Bernoulli one).
    With ``required`` every player needs its values; otherwise a player given none is ``None``.

    Raises
    ------
    OptionError
        A value that does not fit the player's class, or a missing one.
    PolicyError
        A period or offset out of range.
    """
    from model.errors import PolicyError
    from model.policies import Bernoulli, Periodic, Threshold

    out = []
    for i, (kind, prob, pname) in enumerate(zip(policy_classes(args), ("p", "q"), ("--p", "--q")), start=1):
        value = getattr(args, prob)
        period, offset = getattr(args, f"period{i}"), getattr(args, f"offset{i}")
        delta, weight = getattr(args, f"delta{i}", None), getattr(args, f"weight{i}", None)
        chosen = f"player {i} is {kind} (--policy{i} or --policy)"
        flags = {
            "bernoulli": [(pname, value)],
            "periodic": [(f"--period{i}", period), (f"--offset{i}", offset)],
            "threshold": [(f"--delta{i}", delta), (f"--weight{i}", weight)],
        }
        wants = {"bernoulli": pname, "periodic": f"--period{i}", "threshold": f"--delta{i}"}[kind]
        foreign = [(f, c) for c, pairs in flags.items() if c != kind for f, v in pairs if v is not None]
        if foreign:
            names = " and ".join(f for f, _ in foreign)
            verb = "applies" if len(foreign) == 1 else "apply"
            what = " or ".join(sorted({"a " + c if c != "bernoulli" else "a Bernoulli" for _, c in foreign}))
            raise OptionError(f"{names} {verb} to {what} player {i}; {chosen}: give {wants}")
        if kind == "bernoulli":
            if value is None:
                if required:
                    raise OptionError(f"{chosen}: give {pname}, its probability of NOT transmitting")
                out.append(None)
            else:
                out.append(Bernoulli(value))
        elif kind == "periodic":
            if period is None:
                if offset is not None or required:
                    raise OptionError(f"{chosen}: give --period{i} (and --offset{i} if not 0)")
                out.append(None)
            else:
                try:
                    out.append(Periodic(period, offset or 0))
                except PolicyError as exc:
                    raise PolicyError(f"--offset{i} {offset}: {exc}") from None
        else:
            if delta is None:
                if weight is not None or required:
                    raise OptionError(f"{chosen}: give --delta{i} (and --weight{i} if not the identity)")
                out.append(None)
            else:
                try:
                    out.append(Threshold(delta, weight))
                except PolicyError as exc:
                    raise PolicyError(f"--weight{i}: {exc}") from None
    return out[0], out[1]


def backend_choice(args: argparse.Namespace, default: str = AUTO) -> tuple[str | None, int | None]:
    """``(sigma, truncation)`` from the parsed arguments; ``--truncation`` needs ``--sigma truncated``."""
    sigma = args.sigma if args.sigma is not None else default
    if args.truncation is not None and sigma != "truncated":
        raise OptionError(f"--truncation applies only to --sigma truncated, got --sigma {sigma}")
    return args.sigma, args.truncation


def join_negative_numbers(argv: list[str]) -> list[str]:
    """Rewrite ``--p -1e-3`` as ``--p=-1e-3``.

    argparse takes a token that starts with ``-`` and is not a plain decimal
    for an option, so ``--p -1e-3`` would fail with "expected one argument"
    instead of the range error.
    """
    out: list[str] = []
    for tok in argv:
        if (
            out
            and tok.startswith("-")
            and out[-1].startswith("--")
            and "=" not in out[-1]
            and _is_number(tok)
        ):
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_game_for(
    command: str,
    path: str,
    units: Callable[[Any], dict[str, float]] | None = None,
    stages: Sequence[str] | Callable[[Any], Sequence[str]] | None = None,
    advice: str | None = None,
    share: float | None = None,
) -> Any:
    """The game of ``path`` for ``command``, refused first if reading it or running the command
    would exceed the time limit (:mod:`model.budget`, from measured costs).

    Parameters
    ----------
    command : str
        The command (a key of :data:`model.budget.COMMAND_STAGES`).
    path : str
        The game file.
    units : callable, optional
        Units of work by stage, from the game (the Monte Carlo's paths times steps).
    stages : sequence of str, or callable, optional
        The stages run, instead of the command's; or a function of the game that returns them.
    advice : str, optional
        What would make the command cheaper, for the refusal.
    share : float, optional
        The share of the measured run's option-driven work this run does
        (:func:`model.budget.check_command_time`).

    Returns
    -------
    model.Game

    Raises
    ------
    ProblemSizeError
        The prediction exceeds the limit (one line with the measurement it comes from).
    GameError
        The file is not a valid game.
    OptionError
        ``$CCGAME_WORKERS`` or ``$CCGAME_TIME_LIMIT`` is not a valid value.
    """
    from model import load_game
    from model.budget import check_command_time, check_file_time
    from model.parallel import workers

    workers()  # a bad CCGAME_WORKERS is one line before anything runs, not in the middle of a solve
    check_file_time(path)
    game = load_game(path)
    check_command_time(
        command,
        game.n,
        None if units is None else units(game),
        stages(game) if callable(stages) else stages,
        advice,
        share,
    )
    return game
