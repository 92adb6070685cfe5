"""ccgame's solving side: best responses, equilibria, certificates, and their uses.

The pipeline continues from :mod:`model`:

    kkt (the first-order map's kernel) → best_response → certificate
    → equilibrium (one module a method, and the dispatcher ``solve``)
    → sensitivities (the equilibrium's derivatives by the implicit function theorem)

then the analyses of an equilibrium and of its absence (:mod:`nash.analysis`:
efficiency, no_equilibrium, design), and the uses: sweeps (equilibria over
parameter grids, on one machine or a Dask cluster), gradient (five derivative
sources), symbolic (expressions,
graph sizes, C code), compare (solvers side by side), plot (figures), and
the ``ccgame`` command line (:mod:`nash.cli`).

``__all__`` lists what a user calls: the functions above and the results and
errors they return; everything else is imported from its subpackage or module
(``from nash.equilibrium import pareto_front``).  Every name is imported from
its module on first use (:mod:`model.lazy`), so ``import nash`` loads neither
CasADi nor NumPy.
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "BR_METHODS",
    "COMPARE_METHODS",
    "METHODS",
    "AnalysisError",
    "BestResponseResult",
    "Certificate",
    "CodegenError",
    "CompareResult",
    "CostDesignResult",
    "DesignError",
    "DesignResult",
    "EfficiencyResult",
    "Equilibrium",
    "GradientReport",
    "NoEquilibriumError",
    "NoEquilibriumResult",
    "OutputError",
    "Run",
    "ScheduleSolveResult",
    "Sensitivity",
    "SensitivityError",
    "SolveResult",
    "SweepError",
    "SweepFileError",
    "SweepResult",
    "best_response",
    "certify",
    "compare_solvers",
    "design",
    "design_for_cost",
    "efficiency",
    "export_c_code",
    "expression_string",
    "graph_stats",
    "inspect_gradients",
    "no_equilibrium",
    "sensitivity",
    "solve",
    "solve_schedules",
    "sweep",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".analysis": [
            "AnalysisError",
            "CostDesignResult",
            "DesignError",
            "DesignResult",
            "EfficiencyResult",
            "NoEquilibriumError",
            "NoEquilibriumResult",
            "design",
            "design_for_cost",
            "efficiency",
            "no_equilibrium",
        ],
        ".best_response": ["BR_METHODS", "BestResponseResult", "best_response"],
        ".certificate": ["Certificate", "certify"],
        ".cli": [],
        ".compare": ["COMPARE_METHODS", "CompareResult", "compare_solvers"],
        ".equilibrium": ["METHODS", "Equilibrium", "Run", "SolveResult", "solve"],
        ".gradient": ["GradientReport", "inspect_gradients"],
        ".output": ["OutputError"],
        ".plot": [],
        ".sensitivities": ["Sensitivity", "SensitivityError", "sensitivity"],
        ".schedules": ["ScheduleSolveResult", "solve_schedules"],
        ".sweeps": ["SweepError", "SweepFileError", "SweepResult", "sweep"],
        ".symbolic": ["CodegenError", "export_c_code", "expression_string", "graph_stats"],
    },
)

if TYPE_CHECKING:
    from .analysis import (
        AnalysisError,
        CostDesignResult,
        DesignError,
        DesignResult,
        EfficiencyResult,
        NoEquilibriumError,
        NoEquilibriumResult,
        design,
        design_for_cost,
        efficiency,
        no_equilibrium,
    )
    from .best_response import BR_METHODS, BestResponseResult, best_response
    from .certificate import Certificate, certify
    from .compare import COMPARE_METHODS, CompareResult, compare_solvers
    from .equilibrium import METHODS, Equilibrium, Run, SolveResult, solve
    from .gradient import GradientReport, inspect_gradients
    from .output import OutputError
    from .schedules import ScheduleSolveResult, solve_schedules
    from .sensitivities import Sensitivity, SensitivityError, sensitivity
    from .sweeps import SweepError, SweepFileError, SweepResult, sweep
    from .symbolic import CodegenError, export_c_code, expression_string, graph_stats
