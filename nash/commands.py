"""Subcommands of ``ccgame`` that solve, certify and compare (registered by :mod:`nash.cli`)."""

from __future__ import annotations


def register(sub, sigma_args, resolve_truncation, print_json, prob, positive_int) -> None:
    """Add the solving subcommands to the ``ccgame`` parser."""
