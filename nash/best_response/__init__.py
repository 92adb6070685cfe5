"""Best responses: one player's optimal scheduling probability against a fixed opponent.

:mod:`.problem` holds the graphs and solver of one player's problem,
:mod:`.scan` the global method (``"ipopt"``, ``"newton"``), :mod:`.sampling` where its scan
samples and how it evaluates there, :mod:`.polish`
the refinement of its brackets, :mod:`.continued` its search continued from a
nearby full scan (a sweep's certificates), :mod:`.pgd` the paper's
Algorithm 1, :mod:`.results` the result type, :mod:`.dispatch` the validating
:func:`best_response`, :mod:`.curves` both players' best responses on a grid
of the opponent's probability (:func:`best_response_curves`).

Player 1 minimises ``J1(p, q)`` over ``p``; player 2 maximises ``J2(p, q)`` over
``q``.  Internally both are written as minimising ``f(x; y)`` over the player's
own probability ``x`` with the opponent's ``y`` fixed: ``f = J1(x, y)`` for
player 1 and ``f = −J2(y, x)`` for player 2.

The global best response (methods ``"ipopt"`` and ``"newton"``) has three steps:

1. the admissible interval(s) of ``x`` against ``y``, exactly
   (:func:`model.admissible_intervals`; outside ``D`` the cost graph has no
   meaning);
2. a scan of ``f`` on each — uniform points plus a geometric approach to every
   edge of ``D``, where Σ∞ grows like ``1/(1 − ρ)`` and the objective can turn
   sharply — in one vectorised call (on the structured backend, whose iterative solves can fail
   next to an edge of ``D``, the points nearest an edge are tried towards it after that call,
   :func:`~nash.best_response.sampling.scan_intervals`);
3. a polish of the best scanned local minima, by IPOPT as a box-constrained
   NLP in one variable (``"ipopt"``: one parametric ``nlpsol`` per player and
   backend, the opponent's probability and a cost scale as parameters; where
   IPOPT stalls, on steep narrow valleys next to the edge of D, the Newton
   refinement below takes over and the status says so) or by a safeguarded
   Newton iteration on ``f'`` inside the scan's bracket (``"newton"``, much
   cheaper: closed-form steps, no solver call; the certificates use it).

What makes the answer global is the scan, not the polish: the polish only
refines a bracket the scan found, and an answer that any scanned point beats
is rejected (``status = "beaten_by_scan"``).  Both polishes are local
refinements of the same bracket, so they certify the same thing.

A best response need not exist: when the player's objective keeps improving as
``ρ → 1`` at an edge of ``D`` there is no minimiser (``status =
"no_minimiser"``, with the edge); when no ``x`` is admissible at all there is
nothing to choose (``status = "no_admissible_point"``).  Where the scan's best point is the last
it could evaluate before an edge of ``D`` whose nearest points it could not evaluate, the answer
is not known (``status = "edge_unresolved"``).  All three are reported as ``success = False``,
never as a point.

``"pgd"`` is the paper's Algorithm 1, projected gradient steps
``x ← Π(x − η f'(x))`` until ``|x_new − x| ≤ κ`` (defaults ``η = κ = 1e-4``):
the baseline, with the derivative of the cost itself,
``∂J1/∂p = tr(Λ̃Σ_p) − cλ11`` (the paper writes ``+λ11``, which contradicts
its own cost; see :mod:`model.costs`).

Names are imported from their modules on first use (:mod:`model.lazy`).
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "BEST_RESPONSE_METHODS",
    "BR_METHODS",
    "DEFAULT_BR_METHOD",
    "DEFAULT_SCAN",
    "AdmissibleGrid",
    "BestResponseCurve",
    "BestResponseCurves",
    "BestResponseMethod",
    "BestResponseResult",
    "PlayerProblem",
    "Tally",
    "admissible_grid",
    "best_response",
    "best_response_curve",
    "best_response_curves",
    "best_response_kind",
    "check_player",
    "global_best_response",
    "ipopt_options_key",
    "make_best_response_method",
    "objective_unbounded",
    "player_problem",
    "projected_gradient",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".base": ["BestResponseMethod"],
        ".curves": [
            "AdmissibleGrid",
            "BestResponseCurve",
            "BestResponseCurves",
            "admissible_grid",
            "best_response_curve",
            "best_response_curves",
            "best_response_kind",
            "objective_unbounded",
        ],
        ".dispatch": ["best_response", "check_player"],
        ".pgd": ["projected_gradient"],
        ".problem": ["PlayerProblem", "ipopt_options_key", "player_problem"],
        ".registry": [
            "BEST_RESPONSE_METHODS",
            "BR_METHODS",
            "DEFAULT_BR_METHOD",
            "make_best_response_method",
        ],
        ".results": ["BestResponseResult", "Tally"],
        ".scan": ["DEFAULT_SCAN", "global_best_response"],
    },
)

if TYPE_CHECKING:
    from .base import BestResponseMethod
    from .curves import (
        AdmissibleGrid,
        BestResponseCurve,
        BestResponseCurves,
        admissible_grid,
        best_response_curve,
        best_response_curves,
        best_response_kind,
        objective_unbounded,
    )
    from .dispatch import best_response, check_player
    from .pgd import projected_gradient
    from .problem import PlayerProblem, ipopt_options_key, player_problem
    from .registry import BEST_RESPONSE_METHODS, BR_METHODS, DEFAULT_BR_METHOD, make_best_response_method
    from .results import BestResponseResult, Tally
    from .scan import DEFAULT_SCAN, global_best_response
