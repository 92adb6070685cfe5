"""Σ∞ backends by name, the automatic choice by size, and the size guard."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import OptionError, ProblemSizeError
from ..names import AUTO, DEFAULT_TRUNCATION, MAX_TRUNCATION, SIGMA_CHOICES, SIGMA_NAMES
from .base import SigmaBackend
from .exact import ExactSigma, SymbolicExactSigma
from .structured import StructuredSigma
from .truncated import TruncatedSigma

__all__ = [
    "AUTO",
    "AUTO_EXACT_MAX_N",
    "AUTO_SYMBOLIC_MAX_N",
    "SIGMA_BACKENDS",
    "SIGMA_CHOICES",
    "check_size",
    "choose_sigma",
    "make_sigma_backend",
    "resolve_sigma",
    "resolve_truncation",
    "size_refusal",
]

#: The backends by name (:data:`model.names.SIGMA_NAMES`, in that order).
SIGMA_BACKENDS: dict[str, type[SigmaBackend]] = {
    cls.name: cls for cls in (ExactSigma, SymbolicExactSigma, StructuredSigma, TruncatedSigma)
}
if tuple(SIGMA_BACKENDS) != SIGMA_NAMES:
    raise ImportError(
        f"model.names.SIGMA_NAMES {SIGMA_NAMES} does not list the registered backends {tuple(SIGMA_BACKENDS)}"
    )
#: Largest n for which ``"auto"`` takes the exact backend.  Both give the same equilibria; up to
#: here the LU node's O(n⁶) factorisation costs less than the structured solver's fixed cost per
#: solve (its GMRES loop runs in Python), above it the structured solver's O(n³) per iteration wins.
AUTO_EXACT_MAX_N = 6
#: Largest n for which ``"auto"`` takes the refined symbolic solve (``"exact-symbolic"``): its
#: scalar graph is small there and evaluates faster than the LU node's MX graph, as accurately
#: (see :class:`~model.sigma.exact.SymbolicExactSigma`); it grows as about n⁶, so the advantage
#: is soon lost and its build time with it (the LU node takes over above this n).
AUTO_SYMBOLIC_MAX_N = 2


def choose_sigma(n: int) -> str:
    """The backend ``sigma="auto"`` takes for a game of size ``n``: the refined symbolic solve for the
    smallest games, the LU node while small, then structured.

    Parameters
    ----------
    n : int
        Dimension of the plant state.

    Returns
    -------
    str
        A key of :data:`SIGMA_BACKENDS` whose size estimate fits the game.

    Raises
    ------
    ProblemSizeError
        No backend fits the game (see :func:`check_size`).
    """
    if n <= AUTO_SYMBOLIC_MAX_N:
        return "exact-symbolic"
    order = ("exact", "structured") if n <= AUTO_EXACT_MAX_N else ("structured", "exact")
    for name in order:
        if SIGMA_BACKENDS[name]().estimate(n).excess() is None:
            return name
    raise ProblemSizeError(
        f"n = {n} is too large for every Sigma backend (sigma='auto'): no backend serves it; "
        f"structured, the one that reaches furthest, would need "
        f"{StructuredSigma().estimate(n).excess()}"
    )


def resolve_sigma(sigma: Any, n: int, truncation: Any = None) -> str:
    """A concrete backend name: ``sigma`` itself, or :func:`choose_sigma` for ``"auto"``/``None``.

    Parameters
    ----------
    sigma : str or None
        A name of :data:`SIGMA_CHOICES`, or ``None`` for ``"auto"``.
    n : int
        Dimension of the plant state (for ``"auto"``).
    truncation : int, optional
        ``t_p``, accepted only with ``sigma="truncated"``.

    Returns
    -------
    str
        A key of :data:`SIGMA_BACKENDS`.

    Raises
    ------
    OptionError
        Unknown ``sigma``, or a ``truncation`` with a backend other than
        ``"truncated"`` (including ``"auto"``), or an invalid ``truncation``.
    ProblemSizeError
        With ``"auto"``, no backend fits the game.

    Examples
    --------
    >>> from model.sigma import resolve_sigma
    >>> resolve_sigma("auto", 1), resolve_sigma("auto", 4), resolve_sigma("auto", 12)
    ('exact-symbolic', 'exact', 'structured')
    """
    if sigma is None or (isinstance(sigma, str) and sigma == AUTO):
        if truncation is not None:
            raise OptionError(
                f"truncation applies only to sigma='truncated', got truncation={truncation!r} "
                f"with sigma={sigma!r}"
            )
        return choose_sigma(n)
    make_sigma_backend(sigma, truncation)
    return sigma


def check_size(backend: SigmaBackend, n: int) -> None:
    """Refuse, before anything is built, a game too large for ``backend``.

    Parameters
    ----------
    backend : SigmaBackend
        The backend asked for.
    n : int
        Dimension of the plant state.

    Raises
    ------
    ProblemSizeError
        One line: the backend, ``n``, the estimate that exceeds its limit, and
        the backend that would serve the game (or that none would).
    """
    excess = backend.estimate(n).excess()
    if excess is None:
        return
    serving = [
        name
        for name, cls in SIGMA_BACKENDS.items()
        if name not in (backend.name, "exact-symbolic")
        and (cls(DEFAULT_TRUNCATION) if name == "truncated" else cls()).estimate(n).excess() is None
    ]
    hint = f"sigma={serving[0]!r} would serve it" if serving else "no backend serves it"
    raise ProblemSizeError(
        f"n = {n} is too large for sigma={backend.label()!r}: it would need {excess}; {hint}"
    )


def size_refusal(sigma: str, n: int, truncation: Any = None) -> str | None:
    """The size guard's one-line reason if backend ``sigma`` does not fit a game of size ``n``, else
    ``None`` (for callers that skip such a backend instead of failing).

    Parameters
    ----------
    sigma : str
        A key of :data:`SIGMA_BACKENDS`.
    n : int
        Dimension of the plant state.
    truncation : int, optional
        ``t_p`` for ``"truncated"``.

    Returns
    -------
    str or None
        The message :func:`check_size` would raise, or ``None`` if the backend fits.

    Raises
    ------
    OptionError
        Unknown ``sigma`` or invalid ``truncation`` (from :func:`make_sigma_backend`).
    """
    try:
        check_size(make_sigma_backend(sigma, truncation), n)
    except ProblemSizeError as exc:
        return str(exc)
    return None


def make_sigma_backend(name: Any, truncation: Any = None) -> SigmaBackend:
    """Backend by name.

    Parameters
    ----------
    name : {"exact", "exact-symbolic", "structured", "truncated"}
        A key of :data:`SIGMA_BACKENDS` (``"auto"`` is resolved first by
        :func:`resolve_sigma`).
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400); not accepted for the others.

    Returns
    -------
    SigmaBackend
        A new instance of the backend.

    Raises
    ------
    OptionError
        Unknown name (the message lists the valid ones) or invalid truncation.
    """
    if isinstance(name, str) and name == AUTO:
        raise OptionError(
            "sigma='auto' is chosen by the game's size: resolve it with resolve_sigma(sigma, n)"
        )
    if not isinstance(name, str) or name not in SIGMA_BACKENDS:
        raise OptionError(f"sigma must be one of {list(SIGMA_CHOICES)}, got {name!r}")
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
    """Validate a backend choice and return its canonical ``t_p`` (``None`` when exact).

    Parameters
    ----------
    sigma : str
        A key of :data:`SIGMA_BACKENDS`.
    truncation : int or None
        ``t_p`` as given (``None``: the default for ``"truncated"``).

    Returns
    -------
    int or None
        ``t_p`` of the truncated backend, ``None`` for the others.

    Raises
    ------
    OptionError
        As :func:`make_sigma_backend`.
    """
    return make_sigma_backend(sigma, truncation).truncation
