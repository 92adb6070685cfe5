"""The machine and date a measurement was made on, and the data files the documentation renders.

Every benchmark and every example script that produces numbers for the
documentation writes one JSON *record* (``docs/data/<name>.json`` by default)
through :func:`write_record`::

    {
      "format": "ccgame-data/1",
      "stamp": {"cpu": ..., "cores": ..., "python": ..., "os": ..., "numpy": ...,
                "casadi": ..., "date": ..., "load": ...},
      "command": "python benchmarks/bench_solvers.py",
      "tables": {"<name>": {"caption": ..., "columns": [...], "rows": [[...], ...]}},
      "results": {...}
    }

``tables`` hold the rows as the documentation shows them (cells already
formatted by the script that measured them); ``results`` hold the raw
numbers.  The site's ``ccgame-table`` directive (``docs/_ext/ccgame_tables.py``)
renders one table with the caption line "measured on <machine> on <date>",
taken from ``stamp`` by :func:`stamp_line`.

Use from a script in ``benchmarks/`` or ``examples/``::

    sys.path.insert(0, str(ROOT))
    from benchmarks.stamp import data_table, write_record
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["DATA_DIR", "FORMAT", "data_table", "machine_stamp", "stamp_line", "to_json", "write_record"]

#: Where the documentation's data files live.
DATA_DIR = Path(__file__).resolve().parents[1] / "docs" / "data"
#: The version tag of the record layout above.
FORMAT = "ccgame-data/1"


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", None) or "unknown")


def machine_stamp() -> dict[str, Any]:
    """Describe the machine, the software and the date of a measurement.

    Returns
    -------
    dict
        ``cpu`` (model name), ``cores`` (logical CPUs), ``python``, ``os``,
        ``numpy`` and ``casadi`` versions (``None`` where not installed),
        ``date`` (UTC, ISO 8601, to the second) and ``load`` (the one-minute
        load average at the time of the call, ``None`` where the system has
        none).

    Examples
    --------
    >>> sorted(machine_stamp())
    ['casadi', 'cores', 'cpu', 'date', 'load', 'numpy', 'os', 'python']
    """
    try:
        load = round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        load = None
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "os": f"{platform.system()} {platform.release()}",
        "numpy": _version("numpy"),
        "casadi": _version("casadi"),
        "date": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        "load": load,
    }


def stamp_line(stamp: Mapping[str, Any]) -> str:
    """The caption line of a measured table: ``"measured on <machine> on <date>"``.

    Parameters
    ----------
    stamp : mapping
        A :func:`machine_stamp` dictionary.

    Returns
    -------
    str
        For instance ``"measured on AMD EPYC (2 cores), Linux 6.1, Python
        3.11.7, numpy 2.4.6, CasADi 3.8.2, load 1.9 on 2026-12-18"``.

    Examples
    --------
    >>> stamp_line({"cpu": "X", "cores": 2, "os": "Linux", "python": "3.11.7", "numpy": "2.0",
    ...             "casadi": "3.6.0", "date": "2026-12-18T10:00:00+00:00", "load": None})
    'measured on X (2 cores), Linux, Python 3.11.7, numpy 2.0, CasADi 3.6.0 on 2026-12-18'
    """
    parts = [
        f"{stamp.get('cpu', 'unknown CPU')} ({stamp.get('cores', '?')} cores)",
        str(stamp.get("os", "?")),
        f"Python {stamp.get('python', '?')}",
    ]
    if stamp.get("numpy"):
        parts.append(f"numpy {stamp['numpy']}")
    if stamp.get("casadi"):
        parts.append(f"CasADi {stamp['casadi']}")
    if stamp.get("load") is not None:
        parts.append(f"load {stamp['load']}")
    date = str(stamp.get("date", "an unknown date"))[:10]
    return f"measured on {', '.join(parts)} on {date}"


def data_table(columns: Sequence[str], rows: Sequence[Sequence[Any]], caption: str = "") -> dict[str, Any]:
    """One table of a record: its column titles and rows, as the documentation shows them.

    Parameters
    ----------
    columns : sequence of str
        Column titles.
    rows : sequence of sequences
        One sequence of cells per row, as many as ``columns``; cells are
        strings (already formatted) or numbers.
    caption : str, optional
        A sentence saying what the table shows (the stamp is added by the
        directive that renders it).

    Returns
    -------
    dict
        ``{"caption": ..., "columns": [...], "rows": [[...], ...]}``.

    Raises
    ------
    ValueError
        If a row does not have one cell per column.
    """
    cols = [str(c) for c in columns]
    out = []
    for k, row in enumerate(rows):
        cells = list(row)
        if len(cells) != len(cols):
            raise ValueError(f"row {k} of table {caption!r} must have {len(cols)} cells, got {len(cells)}")
        out.append(cells)
    return {"caption": caption, "columns": cols, "rows": out}


def to_json(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays as Python values and non-finite floats as ``None``.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars.

    Returns
    -------
    object
        The same structure, serialisable by :func:`json.dumps`; objects with a
        ``to_dict()`` method are converted through it, anything else unknown
        through ``str``.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return to_json(obj.tolist())
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "to_dict"):
        return to_json(obj.to_dict())
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def write_record(
    path: str | os.PathLike, *, command: str, tables: Mapping[str, Mapping[str, Any]], results: Any = None
) -> Path:
    """Write a stamped data record (the layout in this module's docstring).

    Parameters
    ----------
    path : str or path-like
        The JSON file; its directory is created if needed.  The file is
        written to a temporary name first and moved into place, so an
        interrupted run never leaves half a record.
    command : str
        The command that produced the numbers, as a reader would type it.
    tables : mapping of str to dict
        Named tables made by :func:`data_table`.
    results : object, optional
        The raw numbers (converted by :func:`to_json`).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "format": FORMAT,
        "stamp": machine_stamp(),
        "command": command,
        "tables": to_json(tables),
        "results": to_json(results),
    }
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path
