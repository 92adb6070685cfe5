"""Small docutils helpers shared by the site's extensions: tables, literal blocks, data records."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from docutils import nodes

#: The layout tag every data record carries (see ``benchmarks/stamp.py``).
RECORD_FORMAT = "ccgame-data/1"


class RecordError(ValueError):
    """A data file that is missing or not a record of the expected layout."""


def load_record(path: Path) -> dict[str, Any]:
    """Read a data record written by ``benchmarks.stamp.write_record``.

    Parameters
    ----------
    path : pathlib.Path
        The JSON file.

    Returns
    -------
    dict
        The record, with at least ``stamp``, ``command`` and ``tables``.

    Raises
    ------
    RecordError
        If the file is missing, is not JSON, or lacks the record's keys.
    """
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise RecordError(f"data file {path} does not exist: run the script that writes it") from exc
    except json.JSONDecodeError as exc:
        raise RecordError(f"data file {path} is not JSON: {exc}") from exc
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        raise RecordError(
            f"data file {path} must be a {RECORD_FORMAT} record, got format "
            f"{record.get('format') if isinstance(record, dict) else type(record).__name__!r}"
        )
    for key in ("stamp", "command", "tables"):
        if key not in record:
            raise RecordError(f"data file {path} has no {key!r}")
    return record


def cell_text(value: Any) -> str:
    """How one cell is shown: strings as they are, numbers with up to 6 significant digits."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def table_node(
    columns: Sequence[str],
    rows: Sequence[Sequence[Any]],
    title: str | None = None,
    literal_columns: Sequence[int] = (),
    classes: Sequence[str] = (),
) -> nodes.table:
    """A docutils table of plain-text cells (no markup is interpreted in them).

    Parameters
    ----------
    columns : sequence of str
        Column titles.
    rows : sequence of sequences
        Cells, one sequence per row.
    title : str, optional
        The table's caption.
    literal_columns : sequence of int, optional
        Columns whose cells are shown as code.
    classes : sequence of str, optional
        CSS classes of the table.

    Returns
    -------
    docutils.nodes.table
    """
    table = nodes.table(classes=list(classes))
    if title:
        table += nodes.title(text=title)
    group = nodes.tgroup(cols=len(columns))
    table += group
    for _ in columns:
        group += nodes.colspec(colwidth=1)

    def row_node(cells: Sequence[Any], header: bool = False) -> nodes.row:
        row = nodes.row()
        for k, value in enumerate(cells):
            entry = nodes.entry()
            text = cell_text(value)
            para = nodes.paragraph()
            para += (
                nodes.literal(text=text)
                if (k in literal_columns and not header and text)
                else nodes.Text(text)
            )
            entry += para
            row += entry
        return row

    head = nodes.thead()
    head += row_node(columns, header=True)
    group += head
    body = nodes.tbody()
    for cells in rows:
        body += row_node(cells)
    group += body
    return table


def literal_block(text: str, language: str = "text") -> nodes.literal_block:
    """A literal block of ``text`` highlighted as ``language``."""
    block = nodes.literal_block(text, text)
    block["language"] = language
    return block


def sentence(line: str) -> str:
    """``line`` with its first letter capitalised and nothing else changed ("Measured on AMD EPYC ...")."""
    return line[:1].upper() + line[1:]


def stamp_paragraph(line: str, command: str | None = None) -> nodes.paragraph:
    """The small grey line under a measured table or transcript."""
    para = nodes.paragraph(classes=["ccgame-stamp"])
    para += nodes.Text(sentence(line))
    if command:
        para += nodes.Text("; written by ")
        para += nodes.literal(text=command)
    para += nodes.Text(".")
    return para
