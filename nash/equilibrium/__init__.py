"""Nash equilibria of the scheduling game, by five methods.

An equilibrium ``(p*, q*)`` makes ``p*`` a best response of player 1 (who
minimises ``J1``) to ``q*`` and ``q*`` a best response of player 2 (who
maximises ``J2``) to ``p*``.  Its first-order conditions form one mixed
complementarity problem (MCP) on the box:

    p ∈ [0, 1] ⊥ F1 = ∂J1/∂p,      q ∈ [0, 1] ⊥ F2 = −∂J2/∂q,

i.e. ``F_i ≥ 0`` at a lower bound, ``F_i ≤ 0`` at an upper bound, ``F_i = 0``
inside.  The methods:

``"mcp"`` (default)
    The MCP with bound multipliers as variables, ``F1 − a1 + b1 = 0``,
    ``F2 − a2 + b2 = 0``, ``a, b ≥ 0``, and the complementarity products
    ``a1 p + b1 (1 − p) + a2 q + b2 (1 − q)`` minimised to zero by IPOPT (an
    exact penalty for the complementarity constraints), from several starts.
``"mcp-newton"``
    The same MCP written as a square system with the smoothed
    Fischer–Burmeister function for boxes (Billups' form) and solved by a
    damped, projected Newton method with a decreasing smoothing parameter.
``"iterative"``
    The paper's Algorithm 3: alternate global best responses (scan + IPOPT).
``"exhaustive"``
    The paper's Algorithm 2: both best-response curves on a grid, their
    crossings located and each polished to an exact equilibrium by
    ``mcp-newton``.
``"pgd"``
    The paper-faithful baseline: Algorithm 3 with Algorithm 1 (projected
    gradient) best responses on the truncated series, ``t_p = 400``,
    ``η = ε = κ = 1e-4``, random starts.  Its answers are approximate by
    construction.

Each method is a subclass of :class:`~.base.EquilibriumMethod` in its own
module (:mod:`.mcp`, :mod:`.newton`, :mod:`.iterative`, :mod:`.exhaustive`,
:mod:`.pgd`), listed by name in :mod:`.registry`; its own options are passed
as ``solve(..., options={...})``.  Start points are chosen in
:mod:`.screening`; result types are in :mod:`.results`; :func:`solve`
(:mod:`.dispatch`) validates, runs the method, certifies every candidate and
summarises.

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "DEDUP_TOL",
    "DEFAULT_METHOD",
    "EQUILIBRIUM_METHODS",
    "METHODS",
    "Equilibrium",
    "EquilibriumMethod",
    "MethodRuns",
    "Run",
    "SolveContext",
    "SolveResult",
    "dedupe",
    "make_method",
    "method_class",
    "pareto_front",
    "solve",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".base": ["EquilibriumMethod", "MethodRuns", "SolveContext"],
        ".dispatch": ["solve"],
        ".registry": ["DEFAULT_METHOD", "EQUILIBRIUM_METHODS", "METHODS", "make_method", "method_class"],
        ".results": ["DEDUP_TOL", "Equilibrium", "Run", "SolveResult", "dedupe", "pareto_front"],
    },
)

if TYPE_CHECKING:
    from .base import EquilibriumMethod, MethodRuns, SolveContext
    from .dispatch import solve
    from .registry import DEFAULT_METHOD, EQUILIBRIUM_METHODS, METHODS, make_method, method_class
    from .results import DEDUP_TOL, Equilibrium, Run, SolveResult, dedupe, pareto_front
