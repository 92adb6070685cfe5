"""The machine and the date a benchmark ran on, for the files the benchmarks write.

:func:`machine_stamp` returns a JSON-ready dict; every benchmark that writes
numbers for the documentation's tables puts it beside them, so that a table
says where and when it was measured.
"""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path
from typing import Any

__all__ = ["machine_stamp"]


def _cpu_model() -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_stamp() -> dict[str, Any]:
    """Where and when: CPU model, cores, Python, OS and the date (UTC, ISO 8601).

    Returns
    -------
    dict
        ``cpu``, ``cores``, ``python``, ``implementation``, ``os``, ``machine``, ``date``.

    Examples
    --------
    >>> sorted(machine_stamp())                            # doctest: +NORMALIZE_WHITESPACE
    ['cores', 'cpu', 'date', 'implementation', 'machine', 'os', 'python']
    """
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "os": platform.platform(),
        "machine": platform.machine(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
