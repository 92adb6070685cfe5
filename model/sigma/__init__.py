"""Σ∞(p, q) backends: how the steady-state error covariance enters the graph.

``"exact"`` (:mod:`model.sigma.exact`) solves the vech system by one LU node;
``"structured"`` (:mod:`model.sigma.structured`) by the O(n³) structured solver
behind a Callback; ``"truncated"`` (:mod:`model.sigma.truncated`) is the paper's
series.  ``"auto"`` (:func:`choose_sigma`) takes exact for small games and
structured above, never a backend whose size estimate exceeds its limits.
A new backend subclasses :class:`SigmaBackend` and is added to
:data:`SIGMA_BACKENDS` in :mod:`model.sigma.registry`.
"""

from .base import SigmaBackend, SizeEstimate
from .exact import ExactSigma, SymbolicExactSigma
from .registry import (
    AUTO,
    AUTO_EXACT_MAX_N,
    AUTO_SYMBOLIC_MAX_N,
    SIGMA_BACKENDS,
    SIGMA_CHOICES,
    check_size,
    choose_sigma,
    make_sigma_backend,
    resolve_sigma,
    resolve_truncation,
    size_refusal,
)
from .structured import StructuredSigma
from .truncated import DEFAULT_TRUNCATION, MAX_TRUNCATION, TruncatedSigma

__all__ = [
    "AUTO",
    "AUTO_EXACT_MAX_N",
    "AUTO_SYMBOLIC_MAX_N",
    "DEFAULT_TRUNCATION",
    "MAX_TRUNCATION",
    "SIGMA_BACKENDS",
    "SIGMA_CHOICES",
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
