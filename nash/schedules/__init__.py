"""The game of scheduling policies beyond the paper's coin flip: periodic players, exactly.

:func:`solve_schedules` (also ``nash.solve(game, policy="periodic")``) finds the
equilibria of the game in which at least one player transmits periodically —
both periodic, or one periodic against a Bernoulli player — by enumeration of
the periods (and relative phases) with the exact periodic costs of
:mod:`model.periodic`, each equilibrium certified over the range it searched;
where there is no pure equilibrium, the finite game's mixed one.  Results are
in :mod:`.results`.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "PlayerTradeoff",
    "ScheduleEquilibrium",
    "ScheduleMixed",
    "ScheduleSolveResult",
    "ThresholdEquilibrium",
    "ThresholdSolveResult",
    "Tradeoff",
    "solve_schedules",
    "solve_thresholds",
    "tradeoff",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".game": ["solve_schedules"],
        ".results": [
            "ScheduleEquilibrium",
            "ScheduleMixed",
            "ScheduleSolveResult",
            "ThresholdEquilibrium",
            "ThresholdSolveResult",
        ],
        ".threshold": ["solve_thresholds"],
        ".tradeoff": ["PlayerTradeoff", "Tradeoff", "tradeoff"],
    },
)

if TYPE_CHECKING:
    from .game import solve_schedules
    from .results import (
        ScheduleEquilibrium,
        ScheduleMixed,
        ScheduleSolveResult,
        ThresholdEquilibrium,
        ThresholdSolveResult,
    )
    from .threshold import solve_thresholds
    from .tradeoff import PlayerTradeoff, Tradeoff, tradeoff
