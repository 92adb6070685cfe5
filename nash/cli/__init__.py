"""The ``ccgame`` command line: :func:`main` and one module a command.

``check`` and ``eval`` (the model), ``solve`` and ``br`` (equilibria and best
responses), ``gradient`` (derivative inspection), ``compare`` (solvers side by
side).  Exit statuses: 0 answered, 1 valid request without an answer, 2 bad
input, 3 internal error (a bug), 130 interrupted.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "COMMANDS",
    "build_parser",
    "main",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".main": ["COMMANDS", "build_parser", "main"],
    },
)

if TYPE_CHECKING:
    from .main import COMMANDS, build_parser, main
