"""Registry of the solving subcommands of ``ccgame``.

Each module that adds a subcommand exposes ``register(sub)``, which receives
the ``argparse`` sub-parser collection; the list below fixes their order in
``ccgame --help``.
"""

from __future__ import annotations

import importlib

__all__ = ["COMMAND_MODULES", "register"]

#: Modules (relative to :mod:`nash`) whose ``register(sub)`` adds subcommands.
COMMAND_MODULES: tuple[str, ...] = ("solve_cli", "gradient_cli", "compare_cli")


def register(sub) -> None:
    """Add the solving subcommands to the ``ccgame`` parser."""
    for name in COMMAND_MODULES:
        importlib.import_module(f".{name}", __package__).register(sub)
