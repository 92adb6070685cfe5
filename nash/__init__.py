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
"""

from .analysis import AnalysisError, design, efficiency, no_equilibrium
from .best_response import BR_METHODS, BestResponseResult, best_response
from .certificate import DEFAULT_GAIN_RTOL, Certificate, certify
from .compare import COMPARE_METHODS, CompareResult, CompareRow
from .compare import compare as compare_solvers
from .equilibrium import METHODS, Equilibrium, Run, SolveResult, solve
from .gradient import GradientReport, inspect_gradients, sylvester_derivatives
from .output import OutputError
from .sensitivities import Sensitivity, SensitivityError, sensitivity
from .sweeps import SweepResult, sweep
from .symbolic import CodegenError, export_c_code, expression_string, graph_stats

__all__ = [
    "BR_METHODS",
    "COMPARE_METHODS",
    "DEFAULT_GAIN_RTOL",
    "METHODS",
    "AnalysisError",
    "BestResponseResult",
    "Certificate",
    "CodegenError",
    "CompareResult",
    "CompareRow",
    "Equilibrium",
    "GradientReport",
    "OutputError",
    "Run",
    "Sensitivity",
    "SensitivityError",
    "SolveResult",
    "SweepResult",
    "best_response",
    "certify",
    "compare_solvers",
    "design",
    "efficiency",
    "export_c_code",
    "expression_string",
    "graph_stats",
    "inspect_gradients",
    "no_equilibrium",
    "sensitivity",
    "solve",
    "sweep",
    "sylvester_derivatives",
]
