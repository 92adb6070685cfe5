"""Text forms shared by the results' ``format()`` methods: matrices, and the name of a Σ∞ backend."""

from __future__ import annotations

from typing import Any

__all__ = [
    "EDGE_ITEMS",
    "LIST_EDGE_ITEMS",
    "SUMMARY_THRESHOLD",
    "backend_label",
    "format_list",
    "format_matrix",
]

#: A matrix with more rows or columns than this, or a list with more entries, is summarised.
SUMMARY_THRESHOLD = 12
#: Rows (and columns) shown at each end of a summarised matrix.
EDGE_ITEMS = 3
#: Entries shown at each end of a summarised list (it runs along one line of text).
LIST_EDGE_ITEMS = 2
#: Significant digits of a printed entry.
_DIGITS = 8
_ELLIPSIS = "..."


def backend_label(sigma: str, truncation: int | None) -> str:
    """A Σ∞ backend as results print it: ``"exact"``, or ``"truncated(t_p=400)"`` with its truncation.

    Examples
    --------
    >>> backend_label("truncated", 400)
    'truncated(t_p=400)'
    >>> backend_label("exact", None)
    'exact'
    """
    return sigma if truncation is None else f"{sigma}(t_p={truncation})"


def format_list(items: Any, *, threshold: int = SUMMARY_THRESHOLD, edge_items: int = LIST_EDGE_ITEMS) -> str:
    """``"[a, b, c]"``; a list longer than ``threshold`` as its ends and its length, ``"[a, b, ..., y, z] (40 values)"``.

    Parameters
    ----------
    items : sequence of str
        The entries, already as text.
    threshold, edge_items : int
        When to summarise, and how many entries of each end the summary shows.

    Examples
    --------
    >>> format_list([str(k) for k in range(20)])
    '[0, 1, ..., 18, 19] (20 values)'
    """
    items = list(items)
    if len(items) <= threshold:
        return "[" + ", ".join(items) + "]"
    return (
        "[" + ", ".join([*items[:edge_items], _ELLIPSIS, *items[-edge_items:]]) + f"] ({len(items)} values)"
    )


def _shown(size: int, threshold: int, edge: int) -> list[int | None]:
    """Indices printed along an axis of ``size`` entries; ``None`` where the summary leaves some out."""
    if size <= threshold:
        return list(range(size))
    return [*range(edge), None, *range(size - edge, size)]


def _split(text: str) -> tuple[str, str]:
    """``"-12.5e-3"`` → ``("-12", ".5e-3")``: the part before the decimal point (or exponent) and the rest."""
    for k, ch in enumerate(text):
        if ch in ".e":
            return text[:k], text[k:]
    return text, ""


def format_matrix(
    M: Any, indent: str = "    ", *, threshold: int = SUMMARY_THRESHOLD, edge_items: int = EDGE_ITEMS
) -> str:
    """The rows of ``M`` as text: 8 significant digits, columns aligned on the decimal point.

    A matrix with more than ``threshold`` rows or columns is summarised as
    NumPy prints large arrays: its first and last ``edge_items`` rows and
    columns, ``...`` for the rest, and a last line with its shape.

    Parameters
    ----------
    M : array_like
        A real matrix (a vector or scalar is printed as one row).
    indent : str
        Put before every line.
    threshold, edge_items : int
        When to summarise, and how much of each end the summary shows.

    Returns
    -------
    str
        The lines, joined by newlines, without a final one.

    Examples
    --------
    >>> print(format_matrix([[1.5, -20.0], [-0.25, 3.0]], indent=""))
     1.5   -20
    -0.25    3
    """
    import numpy as np

    A = np.atleast_2d(np.asarray(M, dtype=float))
    rows, cols = A.shape
    row_idx = _shown(rows, threshold, edge_items)
    col_idx = _shown(cols, threshold, edge_items)
    # One (integer part, rest) pair a cell; None marks the elided row or column.
    cells = [
        [None if i is None or j is None else _split(f"{A[i, j]:.{_DIGITS}g}") for j in col_idx]
        for i in row_idx
    ]
    left = [
        max((len(r[c][0]) for r in cells if r[c] is not None), default=len(_ELLIPSIS))
        for c in range(len(col_idx))
    ]
    right = [max((len(r[c][1]) for r in cells if r[c] is not None), default=0) for c in range(len(col_idx))]
    lines = []
    for i, r in zip(row_idx, cells):
        if i is None:
            lines.append(
                indent + "  ".join(_ELLIPSIS.rjust(w1).ljust(w1 + w2) for w1, w2 in zip(left, right))
            )
            continue
        parts = [
            _ELLIPSIS.rjust(w1).ljust(w1 + w2) if cell is None else cell[0].rjust(w1) + cell[1].ljust(w2)
            for cell, w1, w2 in zip(r, left, right)
        ]
        lines.append(indent + "  ".join(parts))
    lines = [line.rstrip() for line in lines]
    elided = [what for what, size in (("rows", rows), ("columns", cols)) if size > threshold]
    if elided:
        lines.append(
            f"{indent}({rows} x {cols}: the first and last {edge_items} {' and '.join(elided)} shown; "
            "every entry is in to_dict() and in ccgame's --json)"
        )
    return "\n".join(lines)
