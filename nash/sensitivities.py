"""How an equilibrium moves with the game's parameters (implicit function theorem).

At an equilibrium ``x* = (p*, q*)`` the first-order map of :mod:`nash.kkt`
satisfies the complementarity conditions.  A coordinate held at a bound
(``x_i = 0`` with ``F_i > 0``, ``x_i = 1`` with ``F_i < 0``) stays there
under a small change of a parameter ``θ``; on the free coordinates ``F_f(x,
θ) = 0``, so

    dx_f/dθ = −(∂F_f/∂x_f)⁻¹ ∂F_f/∂θ,      dx_held/dθ = 0,

and each player's cost moves by ``dJ_i/dθ = ∂J_i/∂θ + ∇_x J_i · dx/dθ``.

``∂F/∂θ`` and ``∂J/∂θ`` of the communication costs come from the cost graphs
themselves (``theta`` is their input, :mod:`model.cost_graphs`).  A parameter that
changes ``Φ`` (``h``, a matrix entry) is not in the graph: its partial
derivatives at fixed ``x`` are central differences of ``F`` and ``J`` between
two rebuilt games, and the result says so.  A coordinate at a bound with
``F_i = 0`` (to rounding) is *degenerate*: the derivative is one-sided there,
and the result flags it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from model import CcgameError, CostModel, Game, cost_model, with_parameters
from model.cost_graphs import COST_PARAMETERS, CostGraphs
from model.numeric import flat_function
from model.parameters import GRAPH_PARAMETERS, game_parameter
from model.validation import check_positive, check_probability

from .kkt import KKTPoint, kkt_system

__all__ = [
    "DEFAULT_WRT",
    "SENSITIVITY_KKT_TOL",
    "Sensitivity",
    "SensitivityError",
    "graph_slope",
    "sensitivity",
    "theta_partials",
]

#: Parameters differentiated when none are named.
DEFAULT_WRT = GRAPH_PARAMETERS
#: Largest relative natural residual of a point accepted as an equilibrium here.
SENSITIVITY_KKT_TOL = 1e-7
#: A free 2×2 Jacobian whose determinant is below this fraction of its size squared is singular (a fold).
SINGULAR_RTOL = 1e-12
#: ``|F_i|`` below this fraction of the cost scale at a bound counts as degenerate.
DEGENERATE_RTOL = 1e-9


class SensitivityError(CcgameError):
    """The derivative of the equilibrium does not exist at the point given."""


@dataclass(frozen=True)
class Sensitivity:
    """Derivatives of one equilibrium with respect to named parameters.

    Attributes
    ----------
    p, q, J1, J2 : float
        The equilibrium.
    wrt : tuple of str
        Parameter names.
    values : tuple of float
        Their values in the game.
    dp, dq, dJ1, dJ2 : ndarray
        ``d(·)/dθ_k`` for each parameter ``θ_k`` of ``wrt``.
    held : tuple
        Per coordinate ``(p, q)``: ``"lower"``, ``"upper"`` or ``None`` (free).
    degenerate : tuple of bool
        Per coordinate: at a bound with ``F_i = 0``, where the derivative is one-sided.
    sources : tuple of str
        Per parameter: ``"graph"`` (exact, from the cost graph) or
        ``"finite differences"`` (of ``F`` and ``J`` at fixed ``(p, q)`` between rebuilt games).
    """

    p: float
    q: float
    J1: float
    J2: float
    wrt: tuple[str, ...]
    values: tuple[float, ...]
    dp: np.ndarray
    dq: np.ndarray
    dJ1: np.ndarray
    dJ2: np.ndarray
    held: tuple[str | None, str | None]
    degenerate: tuple[bool, bool]
    sources: tuple[str, ...]

    def predict(self, changes: dict[str, float]) -> tuple[float, float]:
        """First-order prediction of ``(p*, q*)`` after the parameters move by ``changes`` (clipped to the box).

        Parameters
        ----------
        changes : dict
            Parameter name → change of its value; names of :attr:`wrt` only
            (the others count as unchanged).

        Returns
        -------
        tuple of float
            The predicted ``(p*, q*)``.

        Raises
        ------
        SensitivityError
            ``changes`` names a parameter this result has no derivative for.
        """
        unknown = set(changes) - set(self.wrt)
        if unknown:
            raise SensitivityError(
                f"no derivative with respect to {sorted(unknown)}; this one has {list(self.wrt)}"
            )
        d = np.array([changes.get(n, 0.0) for n in self.wrt], dtype=float)
        return (
            float(np.clip(self.p + self.dp @ d, 0.0, 1.0)),
            float(np.clip(self.q + self.dq @ d, 0.0, 1.0)),
        )

    def to_dict(self) -> dict[str, Any]:
        """The equilibrium, its active set and each parameter's derivatives, as JSON-ready values.

        Returns
        -------
        dict
            ``p``, ``q``, ``J1``, ``J2``, ``held``, ``degenerate`` and
            ``derivatives``: parameter name → value, ``dp``, ``dq``, ``dJ1``,
            ``dJ2`` and ``source``.
        """
        return {
            "p": self.p,
            "q": self.q,
            "J1": self.J1,
            "J2": self.J2,
            "held": list(self.held),
            "degenerate": list(self.degenerate),
            "derivatives": {
                n: {"value": v, "dp": float(a), "dq": float(b), "dJ1": float(c), "dJ2": float(e), "source": s}
                for n, v, a, b, c, e, s in zip(
                    self.wrt, self.values, self.dp, self.dq, self.dJ1, self.dJ2, self.sources
                )
            },
        }

    def format(self) -> str:
        """The equilibrium's coordinates and a table of the derivatives, one parameter a row.

        Returns
        -------
        str
        """

        def where(name: str, x: float, held: str | None, degenerate: bool) -> str:
            if degenerate:
                return f"{name}* = {x:g} at its {held or 'bound'} bound with zero gradient (one-sided derivative)"
            return f"{name}* = {x:.10g} " + (
                f"held at its {held} bound (its derivatives are zero)"
                if held
                else "interior (free: its derivatives from the implicit function theorem)"
            )

        lines = [
            where("p", self.p, self.held[0], self.degenerate[0]),
            where("q", self.q, self.held[1], self.degenerate[1]),
            f"{'parameter':<12} {'value':>12} {'dp*/dθ':>14} {'dq*/dθ':>14} {'dJ1/dθ':>14} {'dJ2/dθ':>14}  source",
        ]
        for n, v, a, b, c, e, s in zip(
            self.wrt, self.values, self.dp, self.dq, self.dJ1, self.dJ2, self.sources
        ):
            lines.append(f"{n:<12} {v:>12.6g} {a:>14.6e} {b:>14.6e} {c:>14.6e} {e:>14.6e}  {s}")
        return "\n".join(lines)


def sensitivity(
    game: Game,
    equilibrium: Any,
    wrt: Sequence[str] = DEFAULT_WRT,
    sigma: str = "exact",
    truncation: int | None = None,
    fd_step: float = 1e-6,
) -> Sensitivity:
    """Derivatives of an equilibrium ``(p*, q*)`` and of its costs with respect to named parameters.

    Parameters
    ----------
    game : Game
        The game.
    equilibrium : Equilibrium or (float, float)
        A point that satisfies the first-order conditions (an equilibrium of
        :func:`nash.solve`, or its ``(p, q)``).
    wrt : sequence of str
        Parameter names (:func:`model.parameter_names`): ``lambda11`` …
        ``lambda22``, ``h``, matrix entries such as ``A[0,0]``.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.solve`.
    fd_step : float
        Step of the central differences for parameters outside the graph,
        relative to the parameter's value (absolute for a zero value).

    Returns
    -------
    Sensitivity
        The derivatives, with the active set and where each came from.

    Raises
    ------
    ParameterError
        Unknown parameter name, or a step that makes the game invalid.
    SensitivityError
        The point is not a first-order point of the game, or the Jacobian of
        the free conditions is singular (a fold: the equilibrium is not a
        differentiable function of the parameters there).
    ProbabilityError, InadmissibleError
        ``(p, q)`` not in the box or not in the admissible set.
    """
    p, q = _point(equilibrium)
    names = _names(game, wrt)
    step = check_positive("fd_step", fd_step)
    cm = cost_model(game, sigma, truncation)
    system = kkt_system(cm)
    rho = system.rho(p, q)
    if not rho < 1.0:
        raise SensitivityError(
            f"(p, q) = ({p:g}, {q:g}) is outside the admissible set (rho = {rho:.6g} >= 1)"
        )
    pt = system.at(p, q)
    if not pt.finite or pt.residual > SENSITIVITY_KKT_TOL:
        raise SensitivityError(
            f"(p, q) = ({p:g}, {q:g}) is not an equilibrium: relative KKT residual {pt.residual:.3g} > "
            f"{SENSITIVITY_KKT_TOL:g} (pass an equilibrium from nash.solve)"
        )
    held, degenerate = _active_set(pt)
    dF, dJ, sources = _partials(game, cm, p, q, names, sigma, truncation, step)
    dx = _implicit(pt, held, dF)
    grads = [np.array([float(v) for v in g(p, q, cm.theta)]) for g in (cm.grad_J1, cm.grad_J2)]
    dJ1 = dJ[0] + grads[0] @ dx
    dJ2 = dJ[1] + grads[1] @ dx
    return Sensitivity(
        p=p,
        q=q,
        J1=pt.J1,
        J2=pt.J2,
        wrt=tuple(names),
        values=tuple(game_parameter(n, game).value(game) for n in names),
        dp=dx[0],
        dq=dx[1],
        dJ1=dJ1,
        dJ2=dJ2,
        held=held,
        degenerate=degenerate,
        sources=tuple(sources),
    )


def _point(equilibrium: Any) -> tuple[float, float]:
    if hasattr(equilibrium, "p") and hasattr(equilibrium, "q"):
        return check_probability("p", equilibrium.p), check_probability("q", equilibrium.q)
    try:
        p, q = equilibrium
    except (TypeError, ValueError):
        raise SensitivityError(
            f"equilibrium must be an Equilibrium or a pair (p, q), got {equilibrium!r}"
        ) from None
    return check_probability("p", p), check_probability("q", q)


def _names(game: Game, wrt: Any) -> list[str]:
    if isinstance(wrt, str):
        wrt = [wrt]
    names = [game_parameter(n, game).name for n in wrt]
    if not names:
        raise SensitivityError("wrt must name at least one parameter")
    if len(set(names)) != len(names):
        raise SensitivityError(f"wrt names a parameter twice: {names}")
    return names


def _active_set(pt: KKTPoint) -> tuple[tuple[str | None, str | None], tuple[bool, bool]]:
    held: list[str | None] = []
    degenerate: list[bool] = []
    tol = DEGENERATE_RTOL * pt.scale
    for x, f in ((pt.p, pt.F1), (pt.q, pt.F2)):
        bound = "lower" if x == 0.0 else "upper" if x == 1.0 else None
        pushing = bound is not None and (f > tol if bound == "lower" else f < -tol)
        held.append(bound if pushing else None)
        degenerate.append(bound is not None and not pushing)
    return (held[0], held[1]), (degenerate[0], degenerate[1])


def _partials(
    game: Game,
    cm: CostModel,
    p: float,
    q: float,
    names: list[str],
    sigma: str,
    truncation: int | None,
    step: float,
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``∂F/∂θ`` (2×k) and ``∂J/∂θ`` (2×k) at fixed ``(p, q)``, and where each column came from."""
    k = len(names)
    dF, dJ = np.zeros((2, k)), np.zeros((2, k))
    sources = []
    graph_dF, graph_dJ = theta_partials(cm, p, q)
    for j, name in enumerate(names):
        if name in GRAPH_PARAMETERS:
            i = COST_PARAMETERS.index(name)
            dF[:, j] = graph_dF[:, i]
            dJ[:, j] = graph_dJ[:, i]
            sources.append("graph")
            continue
        v = game_parameter(name, game).value(game)
        d = step * (abs(v) if v != 0.0 else 1.0)
        F_pm, J_pm = [], []
        for sign in (1.0, -1.0):
            other = kkt_system(cost_model(with_parameters(game, {name: v + sign * d}), sigma, truncation))
            if not other.rho(p, q) < 1.0:
                raise SensitivityError(
                    f"moving {name} by {sign * d:+.3g} puts (p, q) = ({p:g}, {q:g}) outside the "
                    "admissible set; the point is too close to the edge of D to differentiate"
                )
            a = other.at(p, q)
            F_pm.append(a.F)
            J_pm.append((a.J1, a.J2))
        dF[:, j] = (F_pm[0] - F_pm[1]) / (2 * d)
        dJ[:, j] = (np.array(J_pm[0]) - np.array(J_pm[1])) / (2 * d)
        sources.append("finite differences")
    return dF, dJ, sources


def theta_partials(cm: CostModel, p: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """``∂F/∂theta`` and ``(∂J1/∂theta, ∂J2/∂theta)`` at fixed ``(p, q)``, from the cost graph.

    Parameters
    ----------
    cm : CostModel
        The cost model (its graph's Function is built once per structure).
    p, q : float
        The point.

    Returns
    -------
    dF : numpy.ndarray
        2×5, columns in the order of :data:`model.cost_graphs.COST_PARAMETERS`.
    dJ : numpy.ndarray
        2×5, rows ``J1`` and ``J2``.
    """
    graphs = cm.graphs
    f = graphs.persistent("theta_partials", lambda: _theta_partials(graphs))
    v = cm.bound_function(f)(p, q)
    n = len(COST_PARAMETERS)
    return v[: 2 * n].reshape(n, 2).T, v[2 * n :].reshape(2, n)


def _theta_partials(graphs: CostGraphs) -> ca.Function:
    s = graphs.symbols
    dF = ca.jacobian(s["F"], s["theta"])
    dJ = ca.vertcat(ca.jacobian(s["J1"], s["theta"]), ca.jacobian(s["J2"], s["theta"])).T
    return flat_function("theta_partials", [s["p"], s["q"], s["theta"]], [dF, dJ], ["p", "q", "theta"])


def graph_slope(cm: CostModel, pt: KKTPoint, names: Sequence[str]) -> np.ndarray:
    """``dx*/dθ`` (2×k) at the equilibrium ``pt`` for parameters of the cost graphs only.

    The lean form of :func:`sensitivity` for a caller that holds the
    first-order map at the point already (the sweep's predictor); the point
    is not checked.

    Parameters
    ----------
    cm : CostModel
        The cost model.
    pt : KKTPoint
        The first-order map at the equilibrium.
    names : sequence of str
        Parameters of :data:`model.parameters.GRAPH_PARAMETERS`.

    Returns
    -------
    numpy.ndarray
        2×k: ``dp*/dθ`` and ``dq*/dθ`` for each name.

    Raises
    ------
    SensitivityError
        A name outside :data:`model.parameters.GRAPH_PARAMETERS`, or a singular free Jacobian (a fold).
    """
    outside = [n for n in names if n not in GRAPH_PARAMETERS]
    if outside:
        raise SensitivityError(f"graph_slope takes only {list(GRAPH_PARAMETERS)}, got {outside}")
    dF, _ = theta_partials(cm, pt.p, pt.q)
    held, _ = _active_set(pt)
    return _implicit(pt, held, dF[:, [COST_PARAMETERS.index(n) for n in names]])


def _implicit(pt: KKTPoint, held: tuple[str | None, str | None], dF: np.ndarray) -> np.ndarray:
    """``dx/dθ`` (2×k): zero on held coordinates, the implicit function theorem on the free ones."""
    free = [i for i in range(2) if held[i] is None]
    dx = np.zeros_like(dF)
    if not free:
        return dx
    (a, b), (c, e) = pt.jacobian
    if len(free) == 2:
        det, size = a * e - b * c, max(abs(a), abs(b), abs(c), abs(e))
        inverse = np.array([[e, -b], [-c, a]]) / det if abs(det) > SINGULAR_RTOL * size * size else None
    else:
        d = a if free == [0] else e
        inverse = np.array([[1.0 / d]]) if abs(d) > 0.0 else None
    if inverse is None or not np.all(np.isfinite(inverse)):
        raise SensitivityError(
            f"the Jacobian of the free first-order conditions at (p, q) = ({pt.p:g}, {pt.q:g}) is singular: "
            "a fold, where the equilibrium is not a differentiable function of the parameters"
        )
    dx[free, :] = -inverse @ dF[free, :]
    return dx
