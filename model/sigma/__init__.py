"""Σ∞(p, q) backends: how the steady-state error covariance enters the graph.

``"exact"`` (:mod:`model.sigma.exact`) solves the vech system by one LU node;
``"structured"`` (:mod:`model.sigma.structured`) by the O(n³) structured solver
behind a Callback; ``"truncated"`` (:mod:`model.sigma.truncated`) is the paper's
series.  ``"auto"`` (:func:`choose_sigma`) takes exact for small games and
structured above, never a backend whose size estimate exceeds its limits.
A new backend subclasses :class:`SigmaBackend`, is added to
:data:`SIGMA_BACKENDS` in :mod:`model.sigma.registry` and its name to
:data:`model.names.SIGMA_NAMES` (the light list the command line shows).

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "AUTO",
    "AUTO_EXACT_MAX_N",
    "AUTO_SYMBOLIC_MAX_N",
    "DEFAULT_TRUNCATION",
    "MAX_TRUNCATION",
    "SIGMA_BACKENDS",
    "SIGMA_CHOICES",
    "SIGMA_NAMES",
    "ExactSigma",
    "SigmaBackend",
    "SizeEstimate",
    "StructuredSigma",
    "SymbolicExactSigma",
    "TruncatedSigma",
    "check_size",
    "choose_sigma",
    "make_sigma_backend",
    "resolve_sigma",
    "resolve_truncation",
    "size_refusal",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".base": ["SigmaBackend", "SizeEstimate"],
        ".exact": ["ExactSigma", "SymbolicExactSigma"],
        "model.names": ["AUTO", "DEFAULT_TRUNCATION", "MAX_TRUNCATION", "SIGMA_CHOICES", "SIGMA_NAMES"],
        ".registry": [
            "AUTO_EXACT_MAX_N",
            "AUTO_SYMBOLIC_MAX_N",
            "SIGMA_BACKENDS",
            "check_size",
            "choose_sigma",
            "make_sigma_backend",
            "resolve_sigma",
            "resolve_truncation",
            "size_refusal",
        ],
        ".structured": ["StructuredSigma"],
        ".truncated": ["TruncatedSigma"],
    },
)

if TYPE_CHECKING:
    from model.names import AUTO, DEFAULT_TRUNCATION, MAX_TRUNCATION, SIGMA_CHOICES, SIGMA_NAMES

    from .base import SigmaBackend, SizeEstimate
    from .exact import ExactSigma, SymbolicExactSigma
    from .registry import (
        AUTO_EXACT_MAX_N,
        AUTO_SYMBOLIC_MAX_N,
        SIGMA_BACKENDS,
        check_size,
        choose_sigma,
        make_sigma_backend,
        resolve_sigma,
        resolve_truncation,
        size_refusal,
    )
    from .structured import StructuredSigma
    from .truncated import TruncatedSigma
