"""The running command's clock: a loop whose measured pace would take the command past its time limit is refused.

The command line refuses a command predicted to take longer than the time limit before it
starts (:mod:`model.budget`, from measured costs).  Some of the work is set by options whose
cost the prediction cannot know in advance on every game: the points of a screening grid, the
number of starts, the grid of the exhaustive method, the points of a cost grid, the steps of a
Monte Carlo run, the iterations of a method or of an outer optimiser.  Such a loop measures its
own pace as it runs (:class:`Pace`).  After each unit of work it predicts when the command would
end (the time so far, plus the units left at the rate measured since the first unit, which paid
the warm-up; for a loop of unknown length, the end of its next unit), and raises
:class:`~model.ProblemSizeError` with that measurement once the prediction passes
:data:`PACE_SHARE` of the limit (what follows the loop, a certificate, takes the rest).

The refusal is raised where the loop is, in Python, between two units: never from inside a
compiled call, whose callbacks would turn it into another error.  A computation with no paced
loop runs to its end; the prediction before the command started is what guards it.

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

__all__ = [
    "FIRST_UNIT_S",
    "MIN_WINDOW_S",
    "MIN_WINDOW_UNITS",
    "PACE_SHARE",
    "Clock",
    "Pace",
    "running_clock",
    "start_clock",
    "stop_clock",
]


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


#: A pace is measured over at least this many seconds after the first tick ...
MIN_WINDOW_S = 0.25
#: ... or over this many units.
MIN_WINDOW_UNITS = 3
#: A paced loop is to end by this share of the limit: what follows it (the certificate, the
#: output) takes the rest.
PACE_SHARE = 0.75
#: A first unit at least this long is a measurement too (its warm-up is a small part of it).
FIRST_UNIT_S = 1.0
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
    done so far.  The rate is measured from the first tick on: the units before it pay the
    warm-up (a mapped function's build, caches, the first LAPACK call), often hundreds of times a
    unit's pace, so the first tick refuses nothing unless they took :data:`FIRST_UNIT_S` or more
    (then the warm-up is a small part of them); nor does a later tick before the pace was
    measured over :data:`MIN_WINDOW_S` seconds or :data:`MIN_WINDOW_UNITS` units.

    Parameters
    ----------
    what : str
        The loop, for the refusal (``"the screening grid of 301 x 301 points"``).
    total : int or None
        Units of work in the loop; ``None`` for a loop whose length is not known in advance (an
        outer optimiser's evaluations): it is refused once the next unit, at the measured pace,
        would end past the limit.
    unit : str
        One unit, for the refusal (``"point"``).
    advice : str, optional
        What would make it cheaper (``"a smaller --screen"``).
    uneven : bool
        The units differ widely in cost (the starts of a method: one converges in two steps,
        the next runs to its iteration limit), so the mean of the first ones does not stand for
        the rest: the loop is refused only when its next unit, at the mean measured, would end
        past the share of the limit, as a loop of unknown length is.
    """

    def __init__(
        self,
        what: str,
        total: int | None,
        unit: str = "point",
        advice: str | None = None,
        uneven: bool = False,
    ) -> None:
        self.what, self.unit, self.advice, self.uneven = what, unit, advice, uneven
        self.total = None if total is None else int(total)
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
        if clock is None or not math.isfinite(clock.limit) or done <= 0:
            return
        if self.total is not None and done >= self.total:
            return
        now = time.monotonic()
        if self._first is None:
            # The first units pay the warm-up (a mapped function's build, the first LAPACK call):
            # hundreds of times a unit's pace, so they set the mark the rate is measured from; a
            # first unit of a second or more is its own measurement (the warm-up is a small part).
            self._first = (done, now)
            if now - self._start < FIRST_UNIT_S:
                return
            rate, after = (now - self._start) / done, 0
        elif done <= self._first[0]:
            return  # no unit since the mark
        else:
            window = now - self._first[1]
            if window < MIN_WINDOW_S and done - self._first[0] < MIN_WINDOW_UNITS:
                return  # too little measured yet for a pace to stand for the loop
            rate, after = window / (done - self._first[0]), self._first[0]
        if self.total is None or self.uneven:
            predicted = (now - clock.started) + rate  # the next unit's end
            if predicted > PACE_SHARE * clock.limit:
                raise ProblemSizeError(
                    f"{self.what} would pass the {PACE_SHARE * clock.limit:.3g} s of the {clock.limit:g} s limit a loop may use: {done} {self.unit}{'s' * (done != 1)}{'' if self.total is None else f' of {self.total}'} took "
                    f"{now - clock.started:.1f} s into the command, {_seconds(rate)} each"
                    f"{f' after the first {after}' if after else ''}, and more were still needed; "
                    f"{self.advice + ', or ' if self.advice else ''}"
                    f"set {ENV_TIME_LIMIT}=SECONDS (0 for no limit) to run it anyway"
                )
            return
        over = (
            f"the {done - after} after the first {after}, {done} of {self.total} done"
            if after
            else f"the first {done} of {self.total}"
        )
        predicted = (now - clock.started) + rate * (self.total - done)
        if predicted > PACE_SHARE * clock.limit:
            raise ProblemSizeError(
                f"{self.what} would take about {predicted:.3g} s in all, more than the {PACE_SHARE * clock.limit:.3g} s "
                f"of the {clock.limit:g} s limit a loop may use "
                f"(measured here: {_seconds(rate)} a {self.unit} over {over}, {now - clock.started:.1f} s "
                f"into the command); {self.advice + ', or ' if self.advice else ''}set {ENV_TIME_LIMIT}=SECONDS "
                "(0 for no limit) to run it anyway"
            )


def _seconds(t: float) -> str:
    """``t`` seconds in words: ``"1.18 ms"``, ``"2.5 s"``."""
    return f"{t * 1e3:.3g} ms" if t < 1.0 else f"{t:.3g} s"
