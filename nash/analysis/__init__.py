"""Analyses of an equilibrium and of its absence: efficiency, no pure equilibrium, inverse design.

* :mod:`.efficiency` — what the equilibrium costs: the Pareto frontier of
  ``(J1, −J2)``, whether a point leaves both players better off, the Nash
  bargaining point, the overpayment ratio (its IPOPT problems in
  :mod:`.efficiency_problems`);
* :mod:`.no_equilibrium` — when there is no pure equilibrium: where each best
  response jumps or fails to exist and why, the smallest pure ε, the mixed
  equilibrium of the game restricted to a grid;
* :mod:`.design` — inverse design: the prices ``λ11``, ``λ22`` whose certified
  equilibrium transmits at target rates (a bilevel problem, IPOPT outside,
  the equilibrium and its implicit derivatives inside, :mod:`.price_map`);
  :mod:`.design_cost` — the prices that minimise a designer's cost of it;
* :mod:`.grid` — both costs on a grid of the box, the check every analysis
  starts from; :mod:`.landscape` — that grid with the certified equilibria,
  what the landscape figure draws;
* :mod:`.results` — the result types and :class:`AnalysisError`.

Their figures are in :mod:`nash.plot.analysis` (this package draws nothing).

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "CLASS_PAIRS",
    "COST_TERMS",
    "DEFAULT_PRICE_BOUNDS",
    "DESIGN_PARAMETERS",
    "MAX_GRID",
    "MAX_MIXED_GRID",
    "RATE_TOL",
    "AnalysisError",
    "BestResponseCurve",
    "BestResponseEvent",
    "CostDesignResult",
    "CostGrid",
    "CostLandscape",
    "DesignError",
    "DesignResult",
    "EfficiencyResult",
    "EfficiencySweep",
    "EpsilonEquilibrium",
    "FrontierPoint",
    "MixedEquilibrium",
    "NoEquilibriumError",
    "NoEquilibriumResult",
    "PolicyComparison",
    "PolicyRow",
    "ReachableRates",
    "TradePoint",
    "certified_equilibrium",
    "compare_policies",
    "cost_grid",
    "cost_landscape",
    "design",
    "design_for_cost",
    "efficiency",
    "efficiency_sweep",
    "frontier_gap",
    "grid_mixed_equilibrium",
    "no_equilibrium",
    "objective_unbounded",
    "reachable_rates",
    "versus_bernoulli",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".design": ["RATE_TOL", "design", "reachable_rates"],
        ".design_cost": ["COST_TERMS", "design_for_cost"],
        ".efficiency": ["certified_equilibrium", "efficiency", "efficiency_sweep"],
        ".grid": ["MAX_GRID", "CostGrid", "cost_grid"],
        ".landscape": ["CostLandscape", "cost_landscape"],
        ".no_equilibrium": [
            "MAX_MIXED_GRID",
            "grid_mixed_equilibrium",
            "no_equilibrium",
            "objective_unbounded",
        ],
        ".policies": ["CLASS_PAIRS", "compare_policies", "frontier_gap", "versus_bernoulli"],
        ".price_map": ["DEFAULT_PRICE_BOUNDS", "DESIGN_PARAMETERS", "DesignError"],
        ".results": [
            "AnalysisError",
            "BestResponseCurve",
            "BestResponseEvent",
            "CostDesignResult",
            "DesignResult",
            "EfficiencyResult",
            "EfficiencySweep",
            "EpsilonEquilibrium",
            "FrontierPoint",
            "MixedEquilibrium",
            "NoEquilibriumError",
            "NoEquilibriumResult",
            "PolicyComparison",
            "PolicyRow",
            "ReachableRates",
            "TradePoint",
        ],
    },
)

if TYPE_CHECKING:
    from .design import RATE_TOL, design, reachable_rates
    from .design_cost import COST_TERMS, design_for_cost
    from .efficiency import certified_equilibrium, efficiency, efficiency_sweep
    from .grid import MAX_GRID, CostGrid, cost_grid
    from .landscape import CostLandscape, cost_landscape
    from .no_equilibrium import MAX_MIXED_GRID, grid_mixed_equilibrium, no_equilibrium, objective_unbounded
    from .policies import CLASS_PAIRS, compare_policies, frontier_gap, versus_bernoulli
    from .price_map import DEFAULT_PRICE_BOUNDS, DESIGN_PARAMETERS, DesignError
    from .results import (
        AnalysisError,
        BestResponseCurve,
        BestResponseEvent,
        CostDesignResult,
        DesignResult,
        EfficiencyResult,
        EfficiencySweep,
        EpsilonEquilibrium,
        FrontierPoint,
        MixedEquilibrium,
        NoEquilibriumError,
        NoEquilibriumResult,
        PolicyComparison,
        PolicyRow,
        ReachableRates,
        TradePoint,
    )
