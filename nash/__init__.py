"""ccgame's solving side: best responses, equilibria, certificates and the CLI.

Best responses (:mod:`nash.best_response`) → equilibria (:mod:`nash.equilibrium`)
→ certificates (:mod:`nash.certificate`); gradient inspection and C export
(:mod:`nash.gradient`); solver comparison (:mod:`nash.compare`).  The model they solve is :mod:`model`.
"""

from .best_response import BR_METHODS, BestResponseResult, best_response
from .certificate import DEFAULT_GAIN_RTOL, Certificate, certify
from .compare import COMPARE_METHODS, CompareResult, CompareRow
from .compare import compare as compare_solvers
from .equilibrium import METHODS, Equilibrium, Run, SolveResult, solve
from .gradient import (
    CodegenError,
    GradientReport,
    export_c_code,
    expression_string,
    graph_stats,
    inspect_gradients,
    sylvester_derivatives,
)

__all__ = [
    "BR_METHODS",
    "COMPARE_METHODS",
    "DEFAULT_GAIN_RTOL",
    "METHODS",
    "BestResponseResult",
    "Certificate",
    "CodegenError",
    "CompareResult",
    "CompareRow",
    "Equilibrium",
    "GradientReport",
    "Run",
    "SolveResult",
    "best_response",
    "certify",
    "compare_solvers",
    "export_c_code",
    "expression_string",
    "graph_stats",
    "inspect_gradients",
    "solve",
    "sylvester_derivatives",
]
