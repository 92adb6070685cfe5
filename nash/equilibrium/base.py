"""The interface every equilibrium method implements, and what a method runs in.

A method is a subclass of :class:`EquilibriumMethod` in its own module of
:mod:`nash.equilibrium`, listed by name in :mod:`nash.equilibrium.registry`.
It declares its options (:class:`~nash.options.MethodOption`: name, default, check, text),
the number of starts it takes by default, and whether its end points are
exact equilibria or approximate by construction; it builds what its runs use
(:meth:`EquilibriumMethod.prepare`, timed as set-up), chooses its start points
and runs from each (:meth:`EquilibriumMethod.runs`).  The dispatcher
:func:`nash.solve` validates the common options, runs the method, and
certifies and summarises whatever the method returns — it never asks which
method it is running.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from model import Game
from model.pace import Pace

from ..kkt import KKTSystem
from ..options import MethodOption, check_options
from .results import DEDUP_TOL, Run
from .screening import choose_starts, random_admissible

__all__ = ["DEFAULT_STARTS", "EquilibriumMethod", "MethodRuns", "SolveContext"]

#: Starts of a method that screens its start points, unless the method says otherwise.
DEFAULT_STARTS = 9


@dataclass(frozen=True)
class SolveContext:
    """What one :func:`nash.solve` call hands its method: the game, the backend and the common options.

    Attributes
    ----------
    game : Game
    sigma : str
        The concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    system : KKTSystem
        The first-order map of the game on that backend.
    starts : int, list of (p, q), or None
        As passed to :func:`nash.solve` (``None``: the method's default).
    seed : int or None
        Seed of random starts.
    screen : int
        Points per axis of the start-point screening grid.
    """

    game: Game
    sigma: str
    truncation: int | None
    system: KKTSystem
    starts: Any
    seed: int | None
    screen: int


@dataclass
class MethodRuns:
    """What a method's :meth:`~EquilibriumMethod.runs` returns.

    Attributes
    ----------
    runs : list of Run
        Every run, in order.
    options : dict
        The options the runs used, as recorded in :attr:`nash.SolveResult.options`
        (the start points among them).
    screen_time_s : float
        Wall time spent choosing the start points.
    """

    runs: list[Run]
    options: dict[str, Any] = field(default_factory=dict)
    screen_time_s: float = 0.0


class EquilibriumMethod(ABC):
    """A way of finding equilibria: its name, options, default starts and runs.

    Parameters
    ----------
    options : mapping, optional
        Values of the method's :attr:`options` by name; the others take their
        defaults.

    Raises
    ------
    OptionError
        An unknown option (the message lists the method's options) or a bad value.
    """

    #: The name :func:`nash.solve` takes (``method=``).
    name: ClassVar[str]
    #: One line for listings.
    summary: ClassVar[str]
    #: The options ``options=`` may set.
    options: ClassVar[tuple[MethodOption, ...]] = ()
    #: Starts taken when ``starts`` is not given.
    default_starts: ClassVar[int] = DEFAULT_STARTS
    #: Whether the end points are exact equilibria (an uncertified one is set aside) or
    #: approximate by construction (reported with their certificates, as the paper's algorithm is).
    exact: ClassVar[bool] = True
    #: End points closer than this (max-norm) are one equilibrium.
    dedup_tol: ClassVar[float] = DEDUP_TOL
    #: What a reader of a comparison should know about the method's answers (``None``: nothing).
    caveat: ClassVar[str | None] = None

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        self.settings: dict[str, Any] = self.check_options(options)

    @classmethod
    def check_options(cls, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """Every option of the method, from ``options`` or its default, checked (:func:`nash.options.check_options`).

        Parameters
        ----------
        options : mapping or None

        Returns
        -------
        dict
        """
        return check_options(cls.name, cls.options, options)

    @classmethod
    def default_sigma(cls, game: Game) -> str | None:
        """The Σ∞ backend the method takes when none is asked for (``None``: the automatic choice).

        Parameters
        ----------
        game : Game

        Returns
        -------
        str or None
        """
        return None

    def prepare(self, context: SolveContext) -> None:
        """Build what the runs use (solvers, problems), so that set-up is timed apart.

        Parameters
        ----------
        context : SolveContext
        """

    @abstractmethod
    def run(
        self, context: SolveContext, start: tuple[float, float], known: Sequence[tuple[float, float]]
    ) -> Run:
        """One run from ``start``.

        Parameters
        ----------
        context : SolveContext
        start : (float, float)
        known : sequence of (p, q)
            Equilibria found by earlier runs of this solve.

        Returns
        -------
        Run
        """

    def start_points(self, context: SolveContext) -> list[tuple[float, float]]:
        """The starts: screened minima of the KKT residual (else seeded random points), or the given ones.

        Parameters
        ----------
        context : SolveContext

        Returns
        -------
        list of (float, float)
        """
        return choose_starts(
            context.system, context.starts, context.seed, self.default_starts, context.screen
        )

    def runs(self, context: SolveContext) -> MethodRuns:
        """Every run of the method: from each start in turn, and from random starts if all of those fail.

        The random retry applies when the starts were a number (screened), not
        points given by the caller.

        Parameters
        ----------
        context : SolveContext

        Returns
        -------
        MethodRuns
        """
        t0 = time.perf_counter()
        starts = self.start_points(context)
        screen = time.perf_counter() - t0
        options: dict[str, Any] = {"seed": context.seed, **self.settings, "starts": [list(s) for s in starts]}
        runs = self.run_each(context, starts, [])
        if not any(r.success for r in runs) and isinstance(context.starts, (int, np.integer, type(None))):
            seed = None if context.seed is None else context.seed + 1
            extra = random_admissible(
                context.system.cm.error_model, int(context.starts or self.default_starts), seed
            )
            options["retry_starts"] = [list(s) for s in extra]
            runs = self.run_each(context, extra, runs)
        return MethodRuns(runs, options, screen)

    def run_each(
        self, context: SolveContext, starts: Sequence[tuple[float, float]], runs: Sequence[Run]
    ) -> list[Run]:
        """``runs`` followed by one run from each of ``starts``; each run knows the equilibria found before it.

        Parameters
        ----------
        context : SolveContext
        starts : sequence of (float, float)
        runs : sequence of Run
            Runs made before these.

        Returns
        -------
        list of Run

        Raises
        ------
        ProblemSizeError
            While a command's clock runs (:mod:`model.pace`): the loop's measured pace would pass the
            command's time limit.
        """
        out = list(runs)
        pace = Pace(
            f"{self.name}'s {len(starts)} starts", len(starts), "start", "fewer --starts", uneven=True
        )
        for k, start in enumerate(starts, 1):
            out.append(self.run(context, start, [(r.p, r.q) for r in out if r.success]))
            pace.tick(k)
        return out
