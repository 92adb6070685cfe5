"""Exceptions raised by ccgame.

Every error a user can cause derives from :class:`CcgameError`, itself a
``ValueError``, so that the command-line interface can turn any of them into a
single line on stderr and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "CcgameError",
    "GameError",
    "InadmissibleError",
    "NumericalRangeError",
    "OptionError",
    "ParameterError",
    "PolicyError",
    "ProbabilityError",
    "ProblemSizeError",
]


class CcgameError(ValueError):
    """Base class of every input error ccgame raises."""


class GameError(CcgameError):
    """The game description breaks a rule of the model (shape, symmetry, sign, no saddle point)."""


class OptionError(CcgameError):
    """An option (backend, method, truncation, ...) has an invalid value."""


class PolicyError(OptionError):
    """A scheduling policy is invalid: a period or offset that is not a whole number in range, an unknown
    kind, or a pair of policies the requested computation cannot take."""


class ParameterError(OptionError):
    """A game parameter is named that does not exist, or given a value it cannot take."""


class ProbabilityError(CcgameError):
    """A scheduling probability is not a finite number in ``[0, 1]``."""


class InadmissibleError(CcgameError):
    """A point lies outside the admissible set ``D = {rho(p, q) < 1}``."""


class NumericalRangeError(GameError):
    """The game is valid, but a quantity of its model does not fit in double precision.

    Raised where the quantity is computed (saddle point, error model, costs,
    derivatives) instead of letting ``inf`` or ``NaN`` travel on.  The message
    names the quantity, the input responsible (usually ``h``, or entries of
    very different sizes) and the range that works.
    """


class ProblemSizeError(OptionError):
    """The game is too large for the Σ∞ backend asked for (estimated before anything is built), or
    a command would take longer than its time limit (:mod:`model.budget`, :mod:`model.pace`).

    The message names the estimate (memory, work per evaluation, graph size, seconds) and what it
    comes from, the limit, and what would serve instead (a backend, a smaller option), if any.
    """
