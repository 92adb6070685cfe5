"""Parameter sweeps: certified equilibria over a grid, continued point to point, on one machine or a cluster.

The steps, one module each:

    grid (names, values, visiting order, chunks) → continuation (one chunk:
    predictor–corrector along neighbouring points) → execution (in-process,
    process pool, Dask) → store (the CSV, resumable) → run (:func:`sweep`)

``results`` holds :class:`SweepResult`; ``surface`` reads a CSV back into
grids of ``p*``, ``q*`` (:func:`read_surface`, what the surface figure draws).
"""

from .continuation import PointResult, SweepOptions
from .execution import CONNECT_TIMEOUT_S, SweepError
from .grid import SweepGrid, parse_values
from .results import SweepInterrupted, SweepResult
from .run import sweep
from .store import SweepFileError, read_rows
from .surface import SweepSurface, read_surface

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
