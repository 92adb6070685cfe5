"""What the analyses return: frozen dataclasses with ``format()`` and ``to_dict()``, and their errors.

:mod:`.base` (the errors, :func:`finite_or_none`), :mod:`.efficiency`, :mod:`.no_equilibrium`, :mod:`.design`.
"""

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
    "ReachableRates",
    "TradePoint",
    "finite_or_none",
]
