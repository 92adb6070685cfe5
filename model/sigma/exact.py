"""Σ∞ solved exactly inside the graph.

The vech form of the Stein equation, ``(I − diag(vech M) T) vech Σ =
vech(M ∘ W)`` (:mod:`model.stein`), is solved symbolically by CasADi: the
graph holds the factorisation of the ``N(N+1)/2``-unknown system, so it is
exact for every ``(p, q)`` of the admissible set and grows quickly with ``n``.
"""

from __future__ import annotations

import casadi as ca

from ..discretization import ErrorModel
from ..stein import mask_vech, stein_matrix, unvech_sx, vech
from .base import SigmaBackend

__all__ = ["ExactSigma"]


class ExactSigma(SigmaBackend):
    """Σ∞ from the linear equation ``(I − diag(vech M) T) vech Σ = vech(M ∘ W)``."""

    name = "exact"

    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        T = stein_matrix(model)
        m = mask_vech(p, q, model.n)
        lhs = ca.SX.eye(T.shape[0]) - ca.diag(m) @ ca.DM(T)
        rhs = m * ca.DM(vech(model.W))
        return unvech_sx(ca.solve(lhs, rhs), 2 * model.n)
