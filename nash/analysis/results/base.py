"""The analyses' errors and what their results share."""

from __future__ import annotations

import math

from model import CcgameError

__all__ = ["AnalysisError", "NoEquilibriumError", "finite_or_none"]


class AnalysisError(CcgameError):
    """An analysis cannot run on the input given (an equilibrium that is not certified, a bad target, ...)."""


class NoEquilibriumError(AnalysisError):
    """The analysis needs a certified equilibrium and the game has none (a valid request without an answer)."""


def finite_or_none(x: float | None) -> float | None:
    """``x`` as a float, or ``None`` when it is ``None`` or not finite (for ``to_dict``).

    Parameters
    ----------
    x : float or None
        A number.

    Returns
    -------
    float or None
    """
    return None if x is None or not math.isfinite(x) else float(x)
