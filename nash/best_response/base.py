"""The interface every best-response method implements.

A method is a subclass of :class:`BestResponseMethod` in a module of
:mod:`nash.best_response`, listed by name in :mod:`nash.best_response.registry`.
It declares its options (:class:`~nash.options.MethodOption`), says which
extra IPOPT options its player problem needs, and computes one player's best
response to a fixed opponent (:meth:`BestResponseMethod.run`); the
dispatcher :func:`nash.best_response` validates the request, hands the
method its :class:`~nash.best_response.problem.PlayerProblem`, and never asks
which method it runs.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

from ..options import MethodOption, check_options
from .problem import PlayerProblem
from .results import BestResponseResult

__all__ = ["BestResponseMethod"]


class BestResponseMethod(ABC):
    """A way of computing one player's best response: its name, options and run.

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their defaults.

    Raises
    ------
    OptionError
        An unknown option (the message lists the method's options) or a bad value.
    """

    #: The name :func:`nash.best_response` takes (``method=``).
    name: ClassVar[str]
    #: One line for listings.
    summary: ClassVar[str]
    #: The options ``options=`` may set.
    options: ClassVar[tuple[MethodOption, ...]] = ()

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        self.settings: dict[str, Any] = check_options(self.name, self.options, options)

    @classmethod
    def default_sigma(cls, game: Any) -> str | None:
        """The Σ∞ backend the method takes when none is asked for (``None``: the automatic choice).

        Parameters
        ----------
        game : Game

        Returns
        -------
        str or None
        """
        return None

    def ipopt_options(self) -> tuple:
        """Extra IPOPT options of the player problem, as sorted ``(name, value)`` pairs (none by default).

        Returns
        -------
        tuple
        """
        return ()

    @abstractmethod
    def run(self, problem: PlayerProblem, y: float, t0: float) -> BestResponseResult:
        """The best response against the opponent's ``y``.

        Parameters
        ----------
        problem : PlayerProblem
            The player's problem in the game, on the requested backend.
        y : float
            The opponent's probability (validated).
        t0 : float
            ``time.perf_counter()`` when the request began (the result's wall time counts from it).

        Returns
        -------
        BestResponseResult
        """
