"""The command-line reference, generated from the argparse parser itself so that it cannot drift.

``.. ccgame-cli:: nash.cli.main:build_parser`` calls the function (which returns
the complete ``ccgame`` parser) and writes, for the program and for every
subcommand at every depth (``ccgame plot br``, ``ccgame analyse efficiency``):
a section titled with the command, its one-line help, its usage, its
description, and a table of every argument with its help, choices and
default.

argparse has no public API to list a parser's arguments and subcommands or
to format one argument the way ``--help`` does, so this module reads the
parser's private attributes: ``_actions``, ``_choices_actions``,
``_mutually_exclusive_groups`` and the formatter's ``_format_args``,
``_metavar_formatter`` and ``_expand_help`` (from ``_get_formatter()``).
They have been stable across Python 3's releases, and a change would break
this build (an error under ``-W``), not the reference silently.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterator

from ccgame_nodes import literal_block, table_node
from docutils import nodes
from sphinx.util.docutils import SphinxDirective

USAGE_WIDTH = 84


def is_flag(action: argparse.Action) -> bool:
    """Whether an argument takes no value (a flag, ``--help``, ``--version``): its default says nothing."""
    return action.nargs == 0


def is_subcommands(action: argparse.Action) -> bool:
    """Whether an argument is the parser's list of subcommands (its choices are parsers)."""
    choices = getattr(action, "choices", None)
    return isinstance(choices, dict) and all(isinstance(p, argparse.ArgumentParser) for p in choices.values())


def is_help(action: argparse.Action) -> bool:
    """Whether an argument is ``-h/--help``."""
    return "--help" in action.option_strings


def load_parser(spec: str) -> argparse.ArgumentParser:
    """Call ``module:function`` and return the parser it builds."""
    module, _, func = spec.partition(":")
    if not func:
        raise ValueError(f"the parser must be given as module:function, got {spec!r}")
    return getattr(importlib.import_module(module), func)()


def subcommands(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str, argparse.ArgumentParser]]:
    """``(name, one-line help, parser)`` of each subcommand, in the parser's order, aliases once."""
    for action in parser._actions:
        if is_subcommands(action):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            seen: set[int] = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:
                    continue
                seen.add(id(sub))
                yield name, helps.get(name, ""), sub


def default_text(action: argparse.Action) -> str:
    """The default an argument shows in the table ("" when it has none worth saying)."""
    if is_flag(action):
        return ""
    default = action.default
    if default is None or default is argparse.SUPPRESS or default == []:
        return ""
    if isinstance(default, (list, tuple)):
        return " ".join(str(v) for v in default)
    return str(default)


def argument_rows(parser: argparse.ArgumentParser) -> list[list[str]]:
    """One row per argument (positional first, then options): name, help, default."""
    fmt = parser._get_formatter()
    rows = []
    for action in parser._actions:
        if is_subcommands(action) or is_help(action):
            continue
        if action.help is argparse.SUPPRESS:
            continue
        if action.option_strings:
            metavar = "" if action.nargs == 0 else " " + fmt._format_args(action, action.dest.upper())
            name = ", ".join(action.option_strings) + metavar
        else:
            name = fmt._metavar_formatter(action, action.dest)(1)[0]
        help_text = " ".join(fmt._expand_help(action).split()) if action.help else ""
        if action.choices and not isinstance(action.choices, dict):
            listed = ", ".join(str(c) for c in action.choices)
            if listed not in help_text:
                help_text = f"{help_text} (one of {listed})" if help_text else f"one of {listed}"
        rows.append([name, help_text, default_text(action)])
    return rows


def usage(parser: argparse.ArgumentParser) -> str:
    formatter = argparse.HelpFormatter(parser.prog, width=USAGE_WIDTH)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return formatter.format_help().strip()


class CliReference(SphinxDirective):
    """``.. ccgame-cli:: module:function`` — every command of the parser the function builds."""

    required_arguments = 1

    def section(self, title: str, help_line: str, parser: argparse.ArgumentParser) -> nodes.section:
        ident = nodes.make_id("cli " + title)
        sec = nodes.section(ids=[ident], names=[nodes.fully_normalize_name(title)])
        sec += nodes.title(text=title)
        self.state.document.note_implicit_target(sec, sec)
        if help_line:
            sec += nodes.paragraph(
                text=help_line[0].upper() + help_line[1:] + ("" if help_line.endswith(".") else ".")
            )
        sec += literal_block(usage(parser), "text")
        if parser.description:
            for para in parser.description.split("\n\n"):
                sec += nodes.paragraph(text=" ".join(para.split()))
        rows = argument_rows(parser)
        if rows:
            sec += table_node(["argument", "help", "default"], rows, None, (0, 2), ["ccgame-cli"])
        if parser.epilog:
            sec += nodes.paragraph(text=" ".join(parser.epilog.split()))
        for name, sub_help, sub in subcommands(parser):
            sec += self.section(f"{title} {name}", sub_help, sub)
        return sec

    def run(self) -> list[nodes.Node]:
        try:
            parser = load_parser(self.arguments[0])
        except (ImportError, AttributeError, ValueError) as exc:
            raise self.error(f"cannot build the parser {self.arguments[0]!r}: {exc}") from exc
        # The program's usage and options first, then one section per command.
        out: list[nodes.Node] = [literal_block(usage(parser), "text")]
        rows = argument_rows(parser)
        if rows:
            out.append(table_node(["argument", "help", "default"], rows, None, (0, 2), ["ccgame-cli"]))
        out.extend(
            self.section(f"{parser.prog} {name}", sub_help, sub)
            for name, sub_help, sub in subcommands(parser)
        )
        return out


def setup(app):
    app.add_directive("ccgame-cli", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
