"""Analyses of an equilibrium and of its absence (issue #10).

* :mod:`.efficiency` — what the equilibrium costs: the Pareto frontier of
  ``(J1, −J2)``, whether a point leaves both players better off, the Nash
  bargaining point, the overpayment ratio;
* :mod:`.grid` — both costs on a grid of the box, the check every analysis
  starts from;
* :mod:`.results` — the result types and :class:`AnalysisError`;
* :mod:`.figures` — their figures.
"""

from .efficiency import certified_equilibrium, efficiency, efficiency_sweep
from .grid import MAX_GRID, CostGrid, cost_grid
from .results import AnalysisError, EfficiencyResult, EfficiencySweep, FrontierPoint, TradePoint

__all__ = [
    "MAX_GRID",
    "AnalysisError",
    "CostGrid",
    "EfficiencyResult",
    "EfficiencySweep",
    "FrontierPoint",
    "TradePoint",
    "certified_equilibrium",
    "cost_grid",
    "efficiency",
    "efficiency_sweep",
]
