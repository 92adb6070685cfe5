"""The running command's clock: a loop whose measured pace would take the command past its time limit is refused.

The command line refuses a command predicted to take longer than the time limit before it
starts (:mod:`model.budget`, from measured costs).  Some of the work is set by options whose
cost the prediction cannot know in advance on every game: the points of a screening grid, the
number of starts, the grid of the exhaustive method, the points of a cost grid.  Such a loop
measures its own pace as it runs.  After each unit of work it predicts when the command would
end (the time so far, plus the units left at the rate measured since the first unit, which pays
the warm-up), and raises :class:`~model.ProblemSizeError` with that measurement once the
prediction passes the limit.

The clock runs only where :func:`start_clock` started it (the command line does, for every
command but the sweep, a batch job); from Python nothing is refused on time, and
:class:`Pace` costs one test per unit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from .budget import ENV_TIME_LIMIT, time_limit
from .errors import ProblemSizeError

__all__ = ["Clock", "Pace", "running_clock", "start_clock", "stop_clock"]


@dataclass(frozen=True)
class Clock:
    """The running command's start and its limit.

    Attributes
    ----------
    started : float
        ``time.monotonic()`` when the command started.
    limit : float
        Seconds the command may take (``inf``: none).
    """

    started: float
    limit: float

    def elapsed(self) -> float:
        """Seconds since the command started.

        Returns
        -------
        float
        """
        return time.monotonic() - self.started


#: The one clock of this process (its owner is this module: start_clock, stop_clock).
_RUNNING: list[Clock | None] = [None]


def start_clock(limit: float | None = None, started: float | None = None) -> Clock:
    """Start the running command's clock (the command line calls it before a command runs).

    Parameters
    ----------
    limit : float, optional
        Seconds (default :func:`model.budget.time_limit`: ``$CCGAME_TIME_LIMIT`` or 30).
    started : float, optional
        ``time.monotonic()`` of the start (default now).

    Returns
    -------
    Clock

    Raises
    ------
    OptionError
        ``$CCGAME_TIME_LIMIT`` is not a number of seconds.
    """
    clock = Clock(time.monotonic() if started is None else started, time_limit() if limit is None else limit)
    _RUNNING[0] = clock
    return clock


def stop_clock() -> None:
    """Stop the running command's clock: nothing is refused on time after it.

    Returns
    -------
    None
    """
    _RUNNING[0] = None


def running_clock() -> Clock | None:
    """The running command's clock, ``None`` where none was started (from Python).

    Returns
    -------
    Clock or None
    """
    return _RUNNING[0]


class Pace:
    """One loop's progress against the running command's limit.

    Create it just before the loop and call :meth:`tick` after each unit of work, with the units
    done so far.  The rate is measured from the first unit on (the first pays the warm-up: graph
    compilation, caches), so the first tick only refuses a loop whose first unit alone shows
    it out of reach at twice the limit.

    Parameters
    ----------
    what : str
        The loop, for the refusal (``"the screening grid of 301 x 301 points"``).
    total : int
        Units of work in the loop.
    unit : str
        One unit, for the refusal (``"point"``).
    advice : str, optional
        What would make it cheaper (``"a smaller --screen"``).
    """

    def __init__(self, what: str, total: int, unit: str = "point", advice: str | None = None) -> None:
        self.what, self.total, self.unit, self.advice = what, int(total), unit, advice
        self.clock = running_clock()
        self._start = time.monotonic()
        self._first: tuple[int, float] | None = None

    def tick(self, done: int) -> None:
        """Record that ``done`` units are done; refuse if the pace would pass the limit.

        Parameters
        ----------
        done : int
            Units done so far (cumulative, at least 1).

        Raises
        ------
        ProblemSizeError
            The time so far plus the units left at the measured rate exceeds the limit.
        """
        clock = self.clock
        if clock is None or not math.isfinite(clock.limit) or done <= 0 or done >= self.total:
            return
        now = time.monotonic()
        if self._first is None:
            self._first = (done, now)
            rate, margin = (now - self._start) / done, 2.0
            over = f"the first {done} of {self.total}"
        else:
            rate, margin = (now - self._first[1]) / (done - self._first[0]), 1.0
            over = (
                f"the {done - self._first[0]} after the first {self._first[0]}, {done} of {self.total} done"
            )
        predicted = (now - clock.started) + rate * (self.total - done)
        if predicted > margin * clock.limit:
            raise ProblemSizeError(
                f"{self.what} would take about {predicted:.3g} s in all, more than the {clock.limit:g} s limit "
                f"(measured here: {_seconds(rate)} a {self.unit} over {over}, {now - clock.started:.1f} s "
                f"into the command); {self.advice + ', or ' if self.advice else ''}set {ENV_TIME_LIMIT}=SECONDS "
                "(0 for no limit) to run it anyway"
            )


def _seconds(t: float) -> str:
    """``t`` seconds in words: ``"1.18 ms"``, ``"2.5 s"``."""
    return f"{t * 1e3:.3g} ms" if t < 1.0 else f"{t:.3g} s"
