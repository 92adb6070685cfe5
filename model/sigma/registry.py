"""Σ∞ backends by name."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import OptionError
from .base import SigmaBackend
from .exact import ExactSigma
from .truncated import DEFAULT_TRUNCATION, MAX_TRUNCATION, TruncatedSigma

__all__ = ["SIGMA_BACKENDS", "make_sigma_backend", "resolve_truncation"]

SIGMA_BACKENDS: dict[str, type[SigmaBackend]] = {"exact": ExactSigma, "truncated": TruncatedSigma}


def make_sigma_backend(name: Any, truncation: Any = None) -> SigmaBackend:
    """Backend by name.

    Parameters
    ----------
    name : {"exact", "truncated"}
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400); not accepted for ``"exact"``.

    Raises
    ------
    OptionError
        Unknown name (the message lists the valid ones) or invalid truncation.
    """
    if not isinstance(name, str) or name not in SIGMA_BACKENDS:
        raise OptionError(f"sigma must be one of {sorted(SIGMA_BACKENDS)}, got {name!r}")
    cls = SIGMA_BACKENDS[name]
    if name == "truncated":
        t = DEFAULT_TRUNCATION if truncation is None else truncation
        if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)) or t < 1:
            raise OptionError(f"truncation must be an integer >= 1, got {truncation!r}")
        if t > MAX_TRUNCATION:
            raise OptionError(
                f"truncation must be at most {MAX_TRUNCATION} (the graph grows linearly with t_p; "
                f"use sigma='exact' for the limit), got {t}"
            )
        return cls(int(t))
    if truncation is not None:
        raise OptionError(
            f"truncation applies only to sigma='truncated', got truncation={truncation!r} with sigma={name!r}"
        )
    return cls()


def resolve_truncation(sigma: Any, truncation: Any) -> int | None:
    """Validate a backend choice and return its canonical ``t_p`` (``None`` when exact)."""
    return make_sigma_backend(sigma, truncation).truncation
