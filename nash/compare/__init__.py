"""Solver comparison: every equilibrium method on every Σ∞ backend, side by side.

:mod:`.runner` runs the rows and measures them against the certified
reference; :mod:`.peers` holds the two outside references (scipy's bounded
minimiser driving best-response iteration, and NashOpt); :mod:`.results`
the row and result types with their text and CSV forms.  The figure is
:func:`nash.plot.plot_comparison`.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "COMPARE_METHODS",
    "DEFAULT_BACKENDS",
    "DEFAULT_REPEAT",
    "CompareResult",
    "CompareRow",
    "Reference",
    "compare_backends",
    "compare_plan",
    "compare_solvers",
    "parse_backend",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".results": [
            "COMPARE_METHODS",
            "DEFAULT_BACKENDS",
            "DEFAULT_REPEAT",
            "CompareResult",
            "CompareRow",
            "Reference",
        ],
        ".runner": ["compare_backends", "compare_plan", "compare_solvers", "parse_backend"],
    },
)

if TYPE_CHECKING:
    from .results import (
        COMPARE_METHODS,
        DEFAULT_BACKENDS,
        DEFAULT_REPEAT,
        CompareResult,
        CompareRow,
        Reference,
    )
    from .runner import compare_backends, compare_plan, compare_solvers, parse_backend
