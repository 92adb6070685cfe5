"""Argument parsing and output helpers shared by every ``ccgame`` subcommand."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from model import OptionError, check_probability

__all__ = [
    "Parser",
    "UsageError",
    "fmt_matrix",
    "jsonable",
    "positive_int_arg",
    "print_json",
    "prob_arg",
    "resolve_truncation",
    "sigma_args",
]


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not argparse's usage block
        raise UsageError(f"{self.prog}: {message}")


def jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def print_json(obj: Any) -> None:
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def prob_arg(name: str):
    def parse(text: str) -> float:
        try:
            return check_probability(name, float(text))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number in [0, 1], got {text!r}") from None
    return parse


def positive_int_arg(name: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1, got {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1, got {value}")
        return value
    return parse


def fmt_matrix(M: np.ndarray, indent: str = "    ") -> str:
    return "\n".join(indent + "  ".join(f"{v: .8g}" for v in row) for row in np.atleast_2d(M))


def sigma_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--sigma", default="exact", help="Sigma backend: exact (default) or truncated")
    ap.add_argument("--truncation", type=positive_int_arg("--truncation"), default=None,
                    help="t_p of the truncated backend (default 400)")


def resolve_truncation(args) -> int | None:
    if args.truncation is not None and args.sigma != "truncated":
        raise OptionError(f"--truncation applies only to --sigma truncated, got --sigma {args.sigma}")
    return args.truncation
