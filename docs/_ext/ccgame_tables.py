"""Measured numbers on the site, rendered from the data records under ``docs/data/``.

Directives and a role:

``.. ccgame-table:: data/bench_solvers.json``
    One table of a record (``:table: NAME``; optional when the record has a
    single table), its caption, the table's ``notes`` (a list of lines, when it
    has them: what a note column's ``[k]`` marks refer to), and under it the
    line "Measured on <machine> on <date>; written by <command>."
    ``:literal: 0,1`` shows those columns as code.

``.. ccgame-transcript:: NAME``
    The text ``docs/data/transcripts/NAME.txt`` that ``docs/generate_transcripts.py``
    wrote by running a documented command, as a console block, with the
    stamp of that run (``docs/data/transcripts/transcripts.json``) under it.
    ``:head: N`` shows the first N lines and marks the cut.

``:ccgame-value:`data/bench_sweep.json#results.warm_over_cold|.2f```
    One number of a record, formatted (``|`` and a format spec, optional).

A missing or malformed data file is a build error, so a page cannot show a
number no script wrote.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from ccgame_nodes import RecordError, literal_block, load_record, stamp_paragraph, table_node
from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective, SphinxRole

from benchmarks.stamp import stamp_line

TRANSCRIPTS = Path("data") / "transcripts"
TRANSCRIPT_INDEX = "transcripts.json"


def _int_list(arg: str) -> list[int]:
    return [int(x) for x in arg.replace(",", " ").split()] if arg else []


class DataTable(SphinxDirective):
    """``.. ccgame-table:: FILE`` — one table of a data record, with its stamp."""

    required_arguments = 1
    option_spec: ClassVar[dict] = {
        "table": directives.unchanged,
        "literal": _int_list,
        "caption": directives.unchanged,
    }

    def run(self) -> list[nodes.Node]:
        rel, path = self.env.relfn2path(self.arguments[0], self.env.docname)
        self.env.note_dependency(rel)
        try:
            record = load_record(Path(path))
        except RecordError as exc:
            raise self.error(str(exc)) from exc
        tables = record["tables"]
        name = self.options.get("table")
        if name is None:
            if len(tables) != 1:
                raise self.error(f"{self.arguments[0]} has tables {sorted(tables)}: say which with :table:")
            name = next(iter(tables))
        if name not in tables:
            raise self.error(f"{self.arguments[0]} has no table {name!r}; it has {sorted(tables)}")
        t = tables[name]
        caption = self.options.get("caption", t.get("caption") or None)
        table = table_node(t["columns"], t["rows"], caption, self.options.get("literal", ()), ["ccgame-data"])
        out: list[nodes.Node] = [table]
        if t.get("notes"):
            notes = nodes.bullet_list(classes=["ccgame-notes"])
            for line in t["notes"]:
                notes += nodes.list_item("", nodes.paragraph(text=str(line)))
            out.append(notes)
        return [*out, stamp_paragraph(stamp_line(record["stamp"]), record["command"])]


class Transcript(SphinxDirective):
    """``.. ccgame-transcript:: NAME`` — a command and its output, as a script ran it."""

    required_arguments = 1
    option_spec: ClassVar[dict] = {"head": directives.positive_int}

    def run(self) -> list[nodes.Node]:
        name = self.arguments[0]
        rel_txt, txt = self.env.relfn2path("/" + str(TRANSCRIPTS / f"{name}.txt"), self.env.docname)
        rel_idx, idx = self.env.relfn2path("/" + str(TRANSCRIPTS / TRANSCRIPT_INDEX), self.env.docname)
        self.env.note_dependency(rel_txt)
        self.env.note_dependency(rel_idx)
        try:
            record = load_record(Path(idx))
        except RecordError as exc:
            raise self.error(str(exc)) from exc
        runs = record.get("results") or {}
        if name not in runs:
            raise self.error(
                f"transcript {name!r} is not in {TRANSCRIPTS / TRANSCRIPT_INDEX}: "
                "add it to docs/generate_transcripts.py and run it"
            )
        try:
            text = Path(txt).read_text(encoding="utf-8").rstrip("\n")
        except FileNotFoundError as exc:
            raise self.error(f"{txt} does not exist: run python docs/generate_transcripts.py") from exc
        lines = text.splitlines()
        head = self.options.get("head")
        if head and len(lines) > head:
            text = "\n".join([*lines[:head], f"... ({len(lines) - head} more lines)"])
        status = runs[name].get("exit_status", 0)
        stamp = runs[name].get("stamp", record["stamp"])
        line = stamp_line(stamp) + ("" if status == 0 else f"; exit status {status}")
        return [literal_block(text, "console"), stamp_paragraph(line, record["command"])]


def _lookup(data: Any, dotted: str) -> Any:
    for key in dotted.split("."):
        if isinstance(data, list):
            data = data[int(key)]
        else:
            data = data[key]
    return data


class DataValue(SphinxRole):
    """``:ccgame-value:`FILE#dotted.key|fmt``` — one measured number in running text."""

    def run(self) -> tuple[list[nodes.Node], list[nodes.system_message]]:
        spec, _, fmt = self.text.partition("|")
        file, _, key = spec.partition("#")
        rel, path = self.env.relfn2path(file.strip(), self.env.docname)
        self.env.note_dependency(rel)
        try:
            value = _lookup(load_record(Path(path)), key.strip())
            text = format(value, fmt.strip()) if fmt.strip() else str(value)
        except (RecordError, KeyError, IndexError, ValueError, TypeError) as exc:
            msg = self.inliner.reporter.error(f"ccgame-value {self.text!r}: {exc}", line=self.lineno)
            return [self.inliner.problematic(self.rawtext, self.rawtext, msg)], [msg]
        return [nodes.Text(text)], []


def setup(app):
    app.add_directive("ccgame-table", DataTable)
    app.add_directive("ccgame-transcript", Transcript)
    app.add_role("ccgame-value", DataValue())
    return {"parallel_read_safe": True, "parallel_write_safe": True}
