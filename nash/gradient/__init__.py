"""Inspection of the players' derivatives: five independent sources.

For a game and a point ``(p, q)`` of the admissible set, the partial
derivatives of both costs and their 2×2 Hessians are computed five ways
(each where it fits the game's size; the report lists the others as not run):

``"ad"``
    CasADi's automatic differentiation of the exact Σ∞ graph (one LU node);
``"structured"``
    the same on the structured backend, whose Σ∞ derivatives come from the
    implicit function theorem (GMRES, no Kronecker matrix);
``"truncated"``
    the same on the paper's truncated series (``t_p`` terms);
``"sylvester"``
    the fixed-point equations of the derivatives of Σ∞, solved by a dense
    numpy factorisation that never touches a CasADi graph;
``"fd"``
    finite differences of the exact-backend cost values (the structured
    backend's above the exact one's size).

:func:`inspect_gradients` collects them, with the pairwise discrepancies, in
a :class:`GradientReport` (:mod:`.inspect`); the sources are
:mod:`.sylvester` and :mod:`.finite_differences` (and CasADi's AD), the
result types :mod:`.results`.  The expressions, graph sizes and C code of the
same graphs are in :mod:`nash.symbolic`.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "DEFAULT_FD_HESSIAN_STEP",
    "DEFAULT_FD_STEP",
    "DISCREPANCY_DEFINITION",
    "SOURCES",
    "GradientReport",
    "SourceDerivatives",
    "discrepancy",
    "finite_difference_derivatives",
    "inspect_gradients",
    "sylvester_derivatives",
    "value_backend",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".finite_differences": [
            "DEFAULT_FD_HESSIAN_STEP",
            "DEFAULT_FD_STEP",
            "finite_difference_derivatives",
        ],
        ".inspect": ["inspect_gradients", "value_backend"],
        ".results": [
            "DISCREPANCY_DEFINITION",
            "SOURCES",
            "GradientReport",
            "SourceDerivatives",
            "discrepancy",
        ],
        ".sylvester": ["sylvester_derivatives"],
    },
)

if TYPE_CHECKING:
    from .finite_differences import DEFAULT_FD_HESSIAN_STEP, DEFAULT_FD_STEP, finite_difference_derivatives
    from .inspect import inspect_gradients, value_backend
    from .results import DISCREPANCY_DEFINITION, SOURCES, GradientReport, SourceDerivatives, discrepancy
    from .sylvester import sylvester_derivatives
