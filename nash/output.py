"""Files the package writes (tables, plots): checked before the work that fills them.

A typo in an output path must not cost a long run, so commands check their
paths first with :func:`check_output_path`; every failure is an
:class:`OutputError` whose message names the path and the reason.
"""

from __future__ import annotations

import os
from pathlib import Path

from model import CcgameError

__all__ = ["OutputError", "check_output_path"]


class OutputError(CcgameError):
    """A results file (CSV table, plot, C code) cannot be written."""


def check_output_path(path: str | os.PathLike, what: str, plot: bool = False) -> Path:
    """Return ``path`` if a file can be written there, else raise :class:`OutputError`.

    Checked before a comparison runs, so that a typo in an output path does
    not cost the whole run.  A plot's suffix must be a format matplotlib's Agg
    canvas writes.

    Parameters
    ----------
    path : str or os.PathLike
        Where the file would go.
    what : str
        What it is, for the message (``"table"``, ``"plot"``).
    plot : bool
        Also check that the suffix is an image format matplotlib writes.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        ``path`` is a directory, its directory does not exist or is not
        writable, the file exists and is not writable, or a plot's format is
        not supported.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"cannot write the {what} {str(p)!r}: it is a directory")
    if not parent.is_dir():
        why = (
            "is not a directory"
            if parent.exists() or any(a.is_file() for a in parent.parents)
            else "does not exist"
        )
        raise OutputError(f"cannot write the {what} {str(p)!r}: {str(parent)!r} {why}")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"cannot write the {what} {str(p)!r}: directory {str(parent)!r} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"cannot write the {what} {str(p)!r}: the file is not writable")
    if plot and p.suffix:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        formats = FigureCanvasAgg(Figure()).get_supported_filetypes()
        if p.suffix[1:].lower() not in formats:
            raise OutputError(
                f"cannot write the {what} {str(p)!r}: unsupported format {p.suffix!r} "
                f"(one of {sorted(formats)})"
            )
    return p
