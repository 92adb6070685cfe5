"""One BLAS thread for the small dense products of the structured solver.

The structured Σ∞ solver (:mod:`model.structured_stein`) spends its time in
products of N×N matrices with N = 2n ≤ 200: too small for threads to pay, and
on a machine whose cores are busy OpenBLAS's threads spin waiting for each
other, so that a threaded product can take orders of magnitude longer than
the same product on one thread.  The dense eigenvalues of ρ and of the edges
of D up to n = 8 (:mod:`model.admissible`, 91- to 136-square at n = 6-8)
behave the same.  :func:`single_threaded` sets every OpenBLAS the
process has loaded (numpy's and scipy's copies) to one thread for the
duration of a call and restores the previous count; it does nothing where
no OpenBLAS is found (MKL, Accelerate), whose defaults behave.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import Any, TypeVar

from .cache import memoized

__all__ = ["single_threaded"]

F = TypeVar("F", bound=Callable[..., Any])

_SYMBOLS = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


@memoized(1)
def _controls() -> tuple[tuple[Any, Any], ...]:
    """(get, set) of every OpenBLAS mapped into this process."""
    import numpy  # noqa: F401 - load the libraries first
    import scipy.linalg  # noqa: F401

    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line})
    except OSError:
        return ()
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get, put in _SYMBOLS:
            if hasattr(lib, get) and hasattr(lib, put):
                out.append((getattr(lib, get), getattr(lib, put)))
                break
    return tuple(out)


def single_threaded(f: F) -> F:
    """Decorator: run ``f`` with every OpenBLAS at one thread (re-entrant; restores the counts).

    Parameters
    ----------
    f : callable
        The function to wrap.

    Returns
    -------
    callable
        ``f`` with the same signature, running with one BLAS thread; where
        every OpenBLAS already runs one thread (or none is loaded) it calls
        ``f`` directly.
    """

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        controls = _controls()
        before = [get() for get, _ in controls]
        if all(b == 1 for b in before):
            return f(*args, **kwargs)
        for _, put in controls:
            put(1)
        try:
            return f(*args, **kwargs)
        finally:
            for (_, put), b in zip(controls, before):
                put(b)

    return wrapper  # type: ignore[return-value]
