"""Parameter sweeps: certified equilibria over a grid, continued point to point, on one machine or a cluster.

The steps, one module each:

    grid (names, values, visiting order, chunks) → continuation (one chunk:
    predictor–corrector along neighbouring points) → execution (in-process,
    process pool, Dask) → store (the CSV, resumable) → run (:func:`sweep`)

``results`` holds :class:`SweepResult`; ``surface`` reads a CSV back into
grids of ``p*``, ``q*`` (:func:`read_surface`, what the surface figure draws).

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "CONNECT_TIMEOUT_S",
    "PointResult",
    "SweepError",
    "SweepFileError",
    "SweepGrid",
    "SweepInterrupted",
    "SweepOptions",
    "SweepResult",
    "SweepSurface",
    "parse_values",
    "read_rows",
    "read_surface",
    "sweep",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".continuation": ["PointResult", "SweepOptions"],
        ".execution": ["CONNECT_TIMEOUT_S", "SweepError"],
        ".grid": ["SweepGrid", "parse_values"],
        ".results": ["SweepInterrupted", "SweepResult"],
        ".run": ["sweep"],
        ".store": ["SweepFileError", "read_rows"],
        ".surface": ["SweepSurface", "read_surface"],
    },
)

if TYPE_CHECKING:
    from .continuation import PointResult, SweepOptions
    from .execution import CONNECT_TIMEOUT_S, SweepError
    from .grid import SweepGrid, parse_values
    from .results import SweepInterrupted, SweepResult
    from .run import sweep
    from .store import SweepFileError, read_rows
    from .surface import SweepSurface, read_surface
