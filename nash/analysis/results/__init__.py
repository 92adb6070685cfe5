"""What the analyses return: frozen dataclasses with ``format()`` and ``to_dict()``, and their errors.

:mod:`.base` (the errors, :func:`finite_or_none`), :mod:`.efficiency`, :mod:`.no_equilibrium`, :mod:`.design`,
:mod:`.policies`.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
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
    "finite_or_none",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".base": ["AnalysisError", "NoEquilibriumError", "finite_or_none"],
        ".design": ["CostDesignResult", "DesignResult", "ReachableRates"],
        ".efficiency": ["EfficiencyResult", "EfficiencySweep", "FrontierPoint", "TradePoint"],
        ".no_equilibrium": [
            "BestResponseCurve",
            "BestResponseEvent",
            "EpsilonEquilibrium",
            "MixedEquilibrium",
            "NoEquilibriumResult",
        ],
        ".policies": ["PolicyComparison", "PolicyRow"],
    },
)

if TYPE_CHECKING:
    from .base import AnalysisError, NoEquilibriumError, finite_or_none
    from .design import CostDesignResult, DesignResult, ReachableRates
    from .efficiency import EfficiencyResult, EfficiencySweep, FrontierPoint, TradePoint
    from .no_equilibrium import (
        BestResponseCurve,
        BestResponseEvent,
        EpsilonEquilibrium,
        MixedEquilibrium,
        NoEquilibriumResult,
    )
    from .policies import PolicyComparison, PolicyRow
