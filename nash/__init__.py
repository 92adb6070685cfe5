"""ccgame's solving side: best responses, equilibria, certificates and the CLI.

Best responses (:mod:`nash.best_response`) → equilibria (:mod:`nash.equilibrium`)
→ certificates (:mod:`nash.certificate`).  The model they solve is :mod:`model`.
"""

from .best_response import BR_METHODS, BestResponseResult, best_response
from .certificate import DEFAULT_GAIN_RTOL, Certificate, certify
from .equilibrium import METHODS, Equilibrium, Run, SolveResult, solve

__all__ = [
    "BR_METHODS",
    "DEFAULT_GAIN_RTOL",
    "METHODS",
    "BestResponseResult",
    "Certificate",
    "Equilibrium",
    "Run",
    "SolveResult",
    "best_response",
    "certify",
    "solve",
]
