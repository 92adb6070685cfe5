"""Σ∞ as the paper's truncated Neumann series (Thm 3).

``Σ^(t_p) = Σ_{j=0..t_p} L^j(M ∘ W)``, unrolled into the graph term by term.
Every result carries a bound on ``‖Σ∞ − Σ^(t_p)‖_F``
(:func:`model.admissible.truncation_bound`).
"""

from __future__ import annotations

import casadi as ca

from ..admissible import truncation_bound
from ..discretization import ErrorModel
from ..names import DEFAULT_TRUNCATION, MAX_TRUNCATION
from ..stein import mask_vech, stein_matrix, unvech_sx, vech
from .base import SigmaBackend, SizeEstimate

__all__ = ["DEFAULT_TRUNCATION", "MAX_TRUNCATION", "TruncatedSigma"]


class TruncatedSigma(SigmaBackend):
    """The paper's truncated Neumann series ``Σ_{j=0..t_p} L^j(M ∘ W)``."""

    name = "truncated"

    def __init__(self, truncation: int = DEFAULT_TRUNCATION) -> None:
        self.truncation = truncation

    def estimate(self, n: int) -> SizeEstimate:
        # Each term multiplies the dense k×k operator T into the last one: 2k² instructions for
        # Σ^(t_p); the six cost Functions (J1, J2, their gradients and Hessians) hold about 47 t_p k²
        # together (scalar example, t_p = 400: 168 860).  Peak memory of building them and one
        # evaluation of each, measured: 342 MiB at n = 3, 952 MiB at n = 4 (t_p = 400), 245 MiB at
        # n = 4 (t_p = 100), 3.3 and 6.5 GB at n = 5 and 6: 1900-2700 bytes per t_p k².
        k = n * (2 * n + 1)
        instructions = 47.0 * self.truncation * k * k
        return SizeEstimate(memory=2800.0 * self.truncation * k * k, flops=instructions,
                            instructions=instructions)

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        T = ca.DM(stein_matrix(model))
        m = mask_vech(p, q, model.n)
        y = m * ca.DM(vech(model.W))
        total = y
        for _ in range(self.truncation):
            y = m * (T @ y)
            total = total + y
        return unvech_sx(total, 2 * model.n)

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        return truncation_bound(model, p, q, self.truncation, rho)
