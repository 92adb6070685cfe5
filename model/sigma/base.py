"""The interface every Σ∞ backend implements.

A backend builds the symbolic 2n×2n matrix Σ∞(p, q) of one error model from
symbolic ``p`` and ``q``; :class:`model.costs.CostModel` turns it into the
cost graphs.  A backend that approximates Σ∞ reports a bound on its error
through :meth:`SigmaBackend.bound`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import casadi as ca

from ..discretization import ErrorModel

__all__ = ["SigmaBackend"]


class SigmaBackend(ABC):
    """How the graph of Σ∞(p, q) is built from symbolic ``p`` and ``q``.

    Subclasses set :attr:`name`, implement :meth:`build`, and are listed in
    :data:`model.sigma.SIGMA_BACKENDS`; callers select backends by name
    through :func:`model.sigma.make_sigma_backend`.
    """

    name: ClassVar[str]
    truncation: int | None = None

    @abstractmethod
    def build(self, model: ErrorModel, p: ca.SX, q: ca.SX) -> ca.SX:
        """Return the symbolic 2n×2n matrix Σ∞(p, q)."""

    def bound(self, model: ErrorModel, p: float, q: float, rho: float) -> float | None:
        """Bound on ``‖Σ∞ − built graph‖_F`` at ``(p, q)``; ``None`` if exact."""
        return None

    def label(self) -> str:
        """``"exact"`` or ``"truncated(t_p=400)"``."""
        return self.name if self.truncation is None else f"{self.name}(t_p={self.truncation})"
