"""Σ∞(p, q) backends: how the steady-state error covariance enters the graph.

``"exact"`` (:mod:`model.sigma.exact`) solves the Stein equation inside the
graph; ``"truncated"`` (:mod:`model.sigma.truncated`) is the paper's series.
A new backend subclasses :class:`SigmaBackend` and is added to
:data:`SIGMA_BACKENDS` in :mod:`model.sigma.registry`.
"""

from .base import SigmaBackend
from .exact import ExactSigma
from .registry import SIGMA_BACKENDS, make_sigma_backend, resolve_truncation
from .truncated import DEFAULT_TRUNCATION, MAX_TRUNCATION, TruncatedSigma

__all__ = [
    "DEFAULT_TRUNCATION",
    "MAX_TRUNCATION",
    "SIGMA_BACKENDS",
    "ExactSigma",
    "SigmaBackend",
    "TruncatedSigma",
    "make_sigma_backend",
    "resolve_truncation",
]
