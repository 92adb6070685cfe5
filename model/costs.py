"""The players' costs J1, J2 and their derivatives as CasADi Functions.

    J1(p,q) = J̃* + tr(Λ̃ Σ∞) + c (λ11 (1−p) + λ12 (1−q))      player 1 minimises over p
    J2(p,q) = J̃* + tr(Λ̃ Σ∞) − c (λ21 (1−p) + λ22 (1−q))      player 2 maximises over q

``c = 1`` per step (default: the paper's discrete formula, which reproduces
its figures) or ``1/h`` per unit time (the continuous-time objective divides
the transmission count by the horizon).  ``λ12`` and ``λ21`` change values,
never best responses.

The first-order map
-------------------
Both players' first-order conditions are written once, in the sign of the
mixed complementarity problem on the box:

    F(p, q) = [∂J1/∂p, −∂J2/∂q],     x = (p, q) ∈ [0, 1]² ⊥ F(x),

i.e. ``F_i ≥ 0`` where ``x_i = 0``, ``F_i ≤ 0`` where ``x_i = 1`` and
``F_i = 0`` inside: player 1 minimises ``J1`` and player 2 minimises ``−J2``.
:attr:`CostModel.kkt` returns ``F`` and its Jacobian; every solver and
certificate of :mod:`nash` uses that one map.

The paper's Algorithm 1 writes ``+λ11`` and ``−λ22`` in the gradients; the
derivatives of its own costs have ``∂J1/∂p = tr(Λ̃ Σ_p) − c λ11`` and
``∂J2/∂q = tr(Λ̃ Σ_q) + c λ22``, which is what CasADi differentiates here.

Parameters in the graph
-----------------------
The communication costs and ``c`` enter the graphs as one input, ``theta =
(λ11, λ12, λ21, λ22, c)`` (:func:`cost_parameters`), beside ``p`` and ``q``.
Games that differ only in them share one :class:`CostGraphs` (keyed by
:attr:`Game.structure_key`), and so does every solver built on it: a sweep over
the ``λ``'s builds once, and derivatives with respect to ``theta`` come from
the same graph (:mod:`nash.sensitivities`).  A :class:`CostModel` binds
the ``theta`` of one game; :func:`cost_model` caches it.
:meth:`CostModel.evaluate` never returns a number outside the admissible set
``D = {ρ < 1}`` without flagging it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Hashable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from .admissible import DENSE_MAX_N, spectral_radius
from .cache import CACHE, MAX_GAMES, BoundedMemo, Derived
from .discretization import ErrorModel, discretize
from .errors import InadmissibleError, NumericalRangeError
from .formatting import backend_label, format_matrix
from .game import Game
from .numeric import BoundFunction, NumericFunction, mapped, sx_function
from .perron import RhoDeadline
from .riccati import SaddlePoint, saddle_point
from .sigma import SigmaBackend, check_size, make_sigma_backend, resolve_sigma
from .structured_stein import structured_stein
from .validation import check_probability

__all__ = [
    "COST_PARAMETERS",
    "CostEvaluation",
    "CostGraphs",
    "CostModel",
    "cost_graphs",
    "cost_model",
    "cost_parameters",
    "cost_structure",
]


@dataclass(frozen=True)
class CostEvaluation:
    """Costs at one point ``(p, q)``.

    Outside the admissible set (``admissible`` false) the costs, ``Sigma`` and
    derivatives are NaN: there the series diverges and no value is meaningful.
    Inside it every value is finite (:meth:`CostModel.evaluate` raises
    :class:`~model.errors.NumericalRangeError` otherwise).

    Attributes
    ----------
    p, q : float
        The point.
    J1, J2 : float
        Player 1's cost (minimised) and player 2's (maximised).
    rho : float
        ``ρ(p, q)``; NaN where it was not found in the time given (see :attr:`rho_upper`).
    admissible : bool
        Whether ``ρ < 1``.
    Sigma : numpy.ndarray
        Σ∞(p, q), ``2n × 2n``.
    sigma : str
        The Σ∞ backend that computed it.
    truncation : int or None
        ``t_p`` of the truncated backend, else ``None``.
    truncation_bound : float or None
        Bound on the truncated series' error (:func:`~model.truncation_bound`);
        ``None`` for the other backends.
    grad_J1, grad_J2 : numpy.ndarray or None
        ``(∂Ji/∂p, ∂Ji/∂q)``, when derivatives were asked for.
    hess_J1, hess_J2 : numpy.ndarray or None
        The 2×2 Hessians in ``(p, q)``, when derivatives were asked for.
    rho_upper : float or None
        Where ``ρ`` was not found in the time given (:meth:`CostModel.evaluate` with
        ``rho_seconds``): a proved bound ``ρ ≤ rho_upper`` (``inf`` if none), and
        admissibility decided without ``ρ``; else ``None``.
    """

    p: float
    q: float
    J1: float
    J2: float
    rho: float
    admissible: bool
    Sigma: np.ndarray
    sigma: str
    truncation: int | None
    truncation_bound: float | None
    grad_J1: np.ndarray | None = None
    grad_J2: np.ndarray | None = None
    hess_J1: np.ndarray | None = None
    hess_J2: np.ndarray | None = None
    rho_upper: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The evaluation as JSON-ready values.

        Returns
        -------
        dict
            The fields by name, arrays as nested lists, non-finite numbers as
            ``None``; ``Sigma`` is ``None`` outside the admissible set.  ``policy1``,
            ``policy2``, ``rate1`` and ``rate2`` write the point as the pair of Bernoulli
            policies it is.
        """

        def arr(x):
            return None if x is None else _nan_to_none(np.asarray(x).tolist())

        from .policies import Bernoulli

        return {
            "p": self.p,
            "q": self.q,
            # The same pair as the policy evaluations write it (model.periodic.PolicyEvaluation.to_dict).
            "policy1": {"kind": Bernoulli.kind, "p": self.p},
            "policy2": {"kind": Bernoulli.kind, "p": self.q},
            "rate1": 1.0 - self.p,
            "rate2": 1.0 - self.q,
            "J1": _num(self.J1),
            "J2": _num(self.J2),
            "rho": _num(self.rho),
            "rho_upper": None if self.rho_upper is None else _num(self.rho_upper),
            "admissible": self.admissible,
            "sigma": self.sigma,
            "truncation": self.truncation,
            "truncation_bound": _num(self.truncation_bound),
            "Sigma": arr(self.Sigma) if self.admissible else None,
            "grad_J1": arr(self.grad_J1),
            "grad_J2": arr(self.grad_J2),
            "hess_J1": arr(self.hess_J1),
            "hess_J2": arr(self.hess_J2),
        }

    @property
    def backend_label(self) -> str:
        """The backend's name, with ``t_p`` for the truncated one (``"truncated(t_p=400)"``)."""
        return backend_label(self.sigma, self.truncation)

    def format(self, J_tilde_star: float | None = None) -> str:
        """The evaluation as text; outside the admissible set, says so instead of a cost.

        Parameters
        ----------
        J_tilde_star : float, optional
            ``J̃* = J* + φ(h)/h``, shown when given.

        Returns
        -------
        str
            ``ρ``, both costs, the truncation bound where there is one, and Σ∞.
        """
        if self.rho_upper is None:
            radius = f"rho(p, q) = {self.rho:.10g}"
        else:
            radius = (
                f"rho(p, q) <= {self.rho_upper:.6g} (a proved bound: the Perron root did not converge in the "
                "time given; admissibility was decided without it)"
            )
        lines = [f"p = {self.p:g}, q = {self.q:g}   {radius}"]
        if not self.admissible:
            lines.append(
                "NOT ADMISSIBLE: rho >= 1, the error covariance has no steady state; no cost is defined here."
            )
            return "\n".join(lines)
        lines.append(f"J1 = {self.J1:.12g}   (player 1 minimises)")
        lines.append(f"J2 = {self.J2:.12g}   (player 2 maximises)")
        if J_tilde_star is not None:
            lines.append(f"J~* = J* + phi(h)/h = {J_tilde_star:.12g}")
        if self.truncation_bound is not None:
            lines.append(f"truncation bound ||Sigma_inf - Sigma^(t_p)||_F <= {self.truncation_bound:.3e}")
        lines.append("Sigma_inf:")
        lines.append(format_matrix(self.Sigma))
        return "\n".join(lines)


def _num(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(x)


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, list):
        return [_nan_to_none(v) for v in obj]
    return _num(obj)


#: Names of the entries of the parameter vector ``theta`` every cost Function takes.
COST_PARAMETERS = ("lambda11", "lambda12", "lambda21", "lambda22", "cost_scale")


def cost_parameters(game: Game) -> np.ndarray:
    """``theta = (λ11, λ12, λ21, λ22, c)`` of ``game``: the cost graphs' parameter input.

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    numpy.ndarray
        The five values, read-only, named by :data:`COST_PARAMETERS`.

    Raises
    ------
    NumericalRangeError
        With ``cost_per="time"`` the costs per unit time ``c λ = λ/h``
        overflow double precision (``h`` below about ``λ/1.8e308``).
    """
    c = game.cost_scale
    lam = (game.lambda11, game.lambda12, game.lambda21, game.lambda22)
    lam_max = max(abs(v) for v in lam)
    if not math.isfinite(c * lam_max):
        raise NumericalRangeError(
            f"cost_per = 'time' with h = {game.h:g}: the transmission costs per unit time lambda/h (up to "
            f"{lam_max:g}/h) overflow double precision; use h >= {lam_max / np.finfo(float).max:.3g} "
            "or cost_per = 'step'"
        )
    theta = np.array([*lam, c], dtype=float)
    theta.setflags(write=False)
    return theta


def cost_structure(game: Game) -> Game:
    """``game`` with the parameters of ``theta`` set to fixed values: the key of its graphs.

    Two games that differ only in ``λ11, λ12, λ21, λ22`` and ``cost_per``
    share one :class:`CostGraphs` (and every solver built on it).

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    Game
        ``game`` with ``λ11 = λ22 = 1``, ``λ12 = λ21 = 0`` and ``cost_per="step"``.
    """
    return game.replace(lambda11=1.0, lambda12=0.0, lambda21=0.0, lambda22=1.0, cost_per="step")


class CostGraphs(Derived):
    """The cost Functions of one game structure and Σ∞ backend, with ``theta`` as an input.

    Every Function takes ``(p, q, theta)``, ``theta`` as in
    :func:`cost_parameters`; only the part of the costs that depends on
    ``Φ``, ``W`` and ``Λ̃`` is fixed in the graph, so a sweep over the
    communication costs builds these graphs once.  Use
    :class:`CostModel`, which binds ``theta`` of one game; this class holds
    the graphs that games of one :func:`cost_structure` share.

    It is also the owner of everything built from these graphs: later steps
    keep their solvers here (:meth:`derived`), and the cost models of single
    games live in :attr:`games` (see :mod:`model.cache`).

    Parameters
    ----------
    structure : Game
        The game with its communication costs normalised (:func:`cost_structure`).
    sigma : str
        Σ∞ backend (see :mod:`model.sigma`).
    truncation : int, optional
        ``t_p`` of the truncated backend.
    """

    def __init__(self, structure: Game, sigma: str = "auto", truncation: int | None = None) -> None:
        self.backend: SigmaBackend = make_sigma_backend(
            resolve_sigma(sigma, structure.n, truncation), truncation
        )
        # Before the saddle point, the discretisation and the graph: a game too large for the
        # backend is refused before any work, with the estimate and the backend that would serve.
        check_size(self.backend, structure.n)
        self.saddle: SaddlePoint = saddle_point(structure)
        self.error_model: ErrorModel = discretize(structure)
        t0 = time.perf_counter()
        self.symbol: type = self.backend.graph_symbol(structure.n)
        #: Entries of ``theta`` (:data:`COST_PARAMETERS`).
        self.n_theta = len(COST_PARAMETERS)
        #: Names this structure and backend in the disk cache (:meth:`persistent`); ``None``
        #: for a backend whose graphs cannot be serialised.
        self.disk_scope: bytes | None = (
            b"\0".join(
                [structure.structure_key, self.backend.name.encode(), repr(self.backend.truncation).encode()]
            )
            if self.backend.serializable
            else None
        )
        functions = self.persistent("graphs", self._build_functions)
        self.Sigma: ca.Function = functions["Sigma"]
        self.J1: ca.Function = functions["J1"]
        self.J2: ca.Function = functions["J2"]
        self.grad_J1: ca.Function = functions["grad_J1"]
        self.grad_J2: ca.Function = functions["grad_J2"]
        self.costs: ca.Function = functions["costs"]
        self.build_time_s = time.perf_counter() - t0
        #: The cost models of single games of this structure (at most :data:`~model.cache.MAX_GAMES`).
        self.games = BoundedMemo(MAX_GAMES)

    @cached_property
    def symbols(self) -> dict[str, Any]:
        """The symbolic expressions of the graphs: ``p``, ``q``, ``theta``, ``Sigma``, ``J1``, ``J2``,
        ``grad_J1``, ``grad_J2``, ``F``; built on first use (a structure read from the disk cache
        needs them only to build a Function that is not there)."""
        em = self.error_model
        sym = self.symbol
        p = sym.sym("p")
        q = sym.sym("q")
        theta = sym.sym("theta", len(COST_PARAMETERS))
        S = self.backend.build(em, p, q)
        trace = ca.sum1(ca.sum2(ca.DM(em.Lambda_tilde) * S))
        lam11, lam12, lam21, lam22, c = (theta[i] for i in range(len(COST_PARAMETERS)))
        J1 = em.J_tilde_star + trace + c * (lam11 * (1 - p) + lam12 * (1 - q))
        J2 = em.J_tilde_star + trace - c * (lam21 * (1 - p) + lam22 * (1 - q))
        x = ca.vertcat(p, q)
        g1 = ca.gradient(J1, x)
        g2 = ca.gradient(J2, x)
        F = ca.vertcat(g1[0], -g2[1])
        return {
            "p": p,
            "q": q,
            "theta": theta,
            "Sigma": S,
            "J1": J1,
            "J2": J2,
            "grad_J1": g1,
            "grad_J2": g2,
            "F": F,
        }

    def _build_functions(self) -> dict[str, ca.Function]:
        s = self.symbols
        ins, names = [s["p"], s["q"], s["theta"]], ["p", "q", "theta"]
        g1, g2 = s["grad_J1"], s["grad_J2"]
        return {
            "Sigma": sx_function("Sigma", ins, [s["Sigma"]], names, ["Sigma"]),
            "J1": sx_function("J1", ins, [s["J1"]], names, ["J1"]),
            "J2": sx_function("J2", ins, [s["J2"]], names, ["J2"]),
            "grad_J1": sx_function("grad_J1", ins, [g1[0], g1[1]], names, ["dJ1_dp", "dJ1_dq"]),
            "grad_J2": sx_function("grad_J2", ins, [g2[0], g2[1]], names, ["dJ2_dp", "dJ2_dq"]),
            "costs": sx_function(
                "costs", ins, [s["J1"], s["J2"], g1[0], g2[1]], names, ["J1", "J2", "dJ1_dp", "dJ2_dq"]
            ),
        }

    def numeric(self, f: ca.Function) -> NumericFunction:
        """The one :class:`~model.numeric.NumericFunction` (numeric buffers) of ``f``, a Function of these graphs.

        Parameters
        ----------
        f : casadi.Function
            One dense output (see :func:`~model.numeric.flat_function`).

        Returns
        -------
        NumericFunction
            Shared by every holder: see :class:`~model.numeric.BoundFunction`.
        """
        # Keyed by identity; the entry holds f, so the identity stays unique while it is kept.
        return self.derived(("numeric", id(f)), lambda: NumericFunction(f))

    def mapped(self, f: ca.Function, K: int) -> ca.Function:
        """``f`` over ``K`` points in one call (:func:`~model.numeric.mapped`), built once.

        Parameters
        ----------
        f : casadi.Function
            A Function of these graphs whose last input is the shared parameter vector.
        K : int
            Number of points.

        Returns
        -------
        casadi.Function
        """
        return self.derived(("mapped", id(f), int(K)), lambda: (f, mapped(f, int(K))))[1]

    # Second derivatives are needed by the equilibrium solvers and inspection
    # only; building them on first use keeps plain evaluation cheap.
    @cached_property
    def hess_J1(self) -> ca.Function:
        """``(p, q, theta) -> H``: the 2×2 Hessian of ``J1`` in ``(p, q)``."""
        return self.persistent("hess_J1", lambda: self._hessian("J1"))

    @cached_property
    def hess_J2(self) -> ca.Function:
        """``(p, q, theta) -> H``: the 2×2 Hessian of ``J2`` in ``(p, q)``."""
        return self.persistent("hess_J2", lambda: self._hessian("J2"))

    def _hessian(self, name: str) -> ca.Function:
        s = self.symbols
        H = ca.hessian(s[name], ca.vertcat(s["p"], s["q"]))[0]
        return sx_function(f"hess_{name}", [s["p"], s["q"], s["theta"]], [H], ["p", "q", "theta"], ["H"])

    @cached_property
    def kkt(self) -> ca.Function:
        """``(p, q, theta) -> (F, JF)``: the first-order map and its Jacobian (see the module docstring)."""
        return self.persistent("kkt", self._kkt)

    def _kkt(self) -> ca.Function:
        s = self.symbols
        JF = ca.jacobian(s["F"], ca.vertcat(s["p"], s["q"]))
        return sx_function(
            "kkt", [s["p"], s["q"], s["theta"]], [s["F"], JF], ["p", "q", "theta"], ["F", "JF"]
        )

    @cached_property
    def point(self) -> ca.Function:
        """``(p, q, theta) -> (J1, J2, F, JF)``: what a solver's last step or a certificate reads."""
        return self.persistent("point", self._point)

    def _point(self) -> ca.Function:
        s = self.symbols
        JF = ca.jacobian(s["F"], ca.vertcat(s["p"], s["q"]))
        return sx_function(
            "point",
            [s["p"], s["q"], s["theta"]],
            [s["J1"], s["J2"], s["F"], JF],
            ["p", "q", "theta"],
            ["J1", "J2", "F", "JF"],
        )


def cost_graphs(game: Game, sigma: str = "auto", truncation: int | None = None) -> CostGraphs:
    """The :class:`CostGraphs` of ``game``'s structure (:attr:`Game.structure_key`), built once and kept.

    Games that differ only in their communication costs and ``cost_per``
    get the same object (see :mod:`model.cache` for how long it is kept).

    Parameters
    ----------
    game : Game
        The game; only its structure matters.
    sigma : {"auto", "exact", "exact-symbolic", "structured", "truncated"}
        Σ∞ backend.
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).

    Returns
    -------
    CostGraphs
    """
    backend = make_sigma_backend(resolve_sigma(sigma, game.n, truncation), truncation)
    key: Hashable = (game.structure_key, backend.name, backend.truncation)
    return CACHE.graphs(key, lambda: CostGraphs(cost_structure(game), backend.name, backend.truncation))


class CostModel(Derived):
    """Costs of one game as CasADi graphs, built once for a Σ∞ backend.

    The Functions are those of the game's :class:`CostGraphs` (shared by
    every game that differs from this one only in its communication costs
    and ``cost_per``) and take ``theta`` as their third input: call them
    with :attr:`theta`, e.g. ``cm.J1(p, q, cm.theta)``.

    Parameters
    ----------
    game : Game
        The game.
    sigma : {"auto", "exact", "structured", "truncated"}
        Σ∞ backend (see :mod:`model.sigma`); ``"auto"`` (default) takes exact
        for small games and structured above (:func:`model.sigma.choose_sigma`).
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).

    Attributes
    ----------
    theta : ndarray
        ``(λ11, λ12, λ21, λ22, c)`` of this game (:func:`cost_parameters`).
    graphs : CostGraphs
        The shared graphs.
    Sigma, J1, J2 : casadi.Function
        ``(p, q, theta) -> Sigma``, ``-> J1``, ``-> J2``.
    grad_J1, grad_J2 : casadi.Function
        ``(p, q, theta) -> (dJi_dp, dJi_dq)``.
    hess_J1, hess_J2 : casadi.Function
        ``(p, q, theta) -> H`` (2×2, variables ordered ``(p, q)``).
    costs : casadi.Function
        ``(p, q, theta) -> (J1, J2, dJ1_dp, dJ2_dq)``: both costs and each
        player's own derivative, the cheapest call that both players need.
    kkt : casadi.Function
        ``(p, q, theta) -> (F, JF)``: the first-order map ``F = [∂J1/∂p,
        −∂J2/∂q]`` (see the module docstring) and its 2×2 Jacobian.
    point : casadi.Function
        ``(p, q, theta) -> (J1, J2, F, JF)`` in one call.
    build_time_s : float
        Wall time spent building the graphs (once per structure).

    Raises
    ------
    GameError, OptionError
        Invalid game (no saddle point) or backend; nothing is built then.
    NumericalRangeError
        A quantity of the model overflows double precision (see
        :func:`~model.discretization.discretize`), or with ``cost_per="time"``
        the costs per unit time ``λ/h`` do (``h`` below about ``λ/1.8e308``).

    Examples
    --------
    >>> from model import load_game
    >>> cm = CostModel(load_game("examples/scalar.toml"))
    >>> round(cm.evaluate(0.4, 0.5).J1, 6)
    141.820467
    >>> round(float(cm.J1(0.4, 0.5, cm.theta)), 6)
    141.820467
    """

    def __init__(self, game: Game, sigma: str = "auto", truncation: int | None = None) -> None:
        self.game = game
        self.theta = cost_parameters(game)
        self.graphs = cost_graphs(game, sigma, truncation)
        self.saddle: SaddlePoint = self.graphs.saddle
        self.backend: SigmaBackend = self.graphs.backend
        self.error_model: ErrorModel = self.graphs.error_model

    Sigma = property(lambda self: self.graphs.Sigma, doc="``(p, q, theta) -> Sigma``, the graphs' Function.")
    J1 = property(lambda self: self.graphs.J1, doc="``(p, q, theta) -> J1``, the graphs' Function.")
    J2 = property(lambda self: self.graphs.J2, doc="``(p, q, theta) -> J2``, the graphs' Function.")
    grad_J1 = property(lambda self: self.graphs.grad_J1, doc="``(p, q, theta) -> (dJ1_dp, dJ1_dq)``.")
    grad_J2 = property(lambda self: self.graphs.grad_J2, doc="``(p, q, theta) -> (dJ2_dp, dJ2_dq)``.")
    hess_J1 = property(lambda self: self.graphs.hess_J1, doc="``(p, q, theta) -> H``, built on first use.")
    hess_J2 = property(lambda self: self.graphs.hess_J2, doc="``(p, q, theta) -> H``, built on first use.")
    costs = property(lambda self: self.graphs.costs, doc="``(p, q, theta) -> (J1, J2, dJ1_dp, dJ2_dq)``.")
    kkt = property(lambda self: self.graphs.kkt, doc="``(p, q, theta) -> (F, JF)``, the first-order map.")
    point = property(lambda self: self.graphs.point, doc="``(p, q, theta) -> (J1, J2, F, JF)`` in one call.")
    build_time_s = property(
        lambda self: self.graphs.build_time_s, doc="Wall time spent building the shared graphs, in seconds."
    )

    @property
    def sigma(self) -> str:
        """The Σ∞ backend's name (``"auto"`` resolved)."""
        return self.backend.name

    @property
    def truncation(self) -> int | None:
        """``t_p`` of the truncated backend, else ``None``."""
        return self.backend.truncation

    def evaluate_policies(self, policy1: Any, policy2: Any, strict: bool = False) -> Any:
        """Both players' costs under a pair of scheduling policies, exactly (:func:`model.periodic.evaluate_policies`).

        Parameters
        ----------
        policy1, policy2 : SchedulingPolicy or float
            Open-loop policies (:mod:`model.policies`); a probability stands for its Bernoulli policy.
        strict : bool
            Raise :class:`InadmissibleError` instead of flagging a pair with ``ρ >= 1``.

        Returns
        -------
        PolicyEvaluation

        Raises
        ------
        PolicyError
            A closed-loop policy (a threshold: :meth:`estimate_policies` takes it), or a pair whose period
            is out of reach.
        InadmissibleError
            With ``strict``, a pair outside the admissible set.

        Examples
        --------
        >>> from model import load_game
        >>> from model.policies import Periodic
        >>> cm = cost_model(load_game("examples/scalar.toml"))
        >>> ev = cm.evaluate_policies(Periodic(3), Periodic(3, 1))
        >>> print(ev.L, ev.admissible, f"{ev.J1:.6f}")
        3 True 134.821250
        """
        from .periodic import evaluate_policies

        return evaluate_policies(self, policy1, policy2, strict)

    def estimate_policies(self, policy1: Any, policy2: Any, method: str = "auto", **options: Any) -> Any:
        """Both players' costs under any pair of policies, threshold ones included (:func:`model.montecarlo.estimate_policies`).

        Exact where a route exists (``exact=True``: two open-loop policies, or a scalar threshold player
        against one that transmits at every step), else by Monte Carlo with 99 % intervals.

        Parameters
        ----------
        policy1, policy2 : SchedulingPolicy or float
            Any policies (:mod:`model.policies`); a probability stands for its Bernoulli policy.
        method : {"auto", "exact", "montecarlo"}
        **options
            ``paths``, ``steps``, ``burn_in``, ``seed``, ``block_paths``, ``executor``, ``progress`` of the
            Monte Carlo (:func:`model.montecarlo.monte_carlo_batch`).

        Returns
        -------
        PolicyEstimate

        Raises
        ------
        OptionError, PolicyError, InadmissibleError
            As :func:`model.montecarlo.estimate_policies`.

        Examples
        --------
        >>> from model import load_game
        >>> from model.policies import Bernoulli, Threshold
        >>> cm = cost_model(load_game("examples/scalar.toml"))
        >>> est = cm.estimate_policies(Threshold(0.3), Bernoulli(0.0))
        >>> est.exact, f"{est.J1:.6f}"
        (True, '145.738119')
        """
        from .montecarlo import estimate_policies

        return estimate_policies(self, policy1, policy2, method, **options)

    def estimate_batch(self, pairs: Any, **options: Any) -> Any:
        """Monte Carlo costs of a batch of policy pairs with common random numbers (:func:`model.montecarlo.monte_carlo_batch`).

        Parameters
        ----------
        pairs : sequence of (policy, policy)
        **options
            ``paths``, ``steps``, ``burn_in``, ``seed``, ``block_paths``, ``executor``, ``progress``.

        Returns
        -------
        MonteCarloBatch

        Raises
        ------
        OptionError, PolicyError, InadmissibleError
            As :func:`model.montecarlo.monte_carlo_batch`.
        """
        from .montecarlo import monte_carlo_batch

        return monte_carlo_batch(self, pairs, **options)

    def bound_function(self, f: ca.Function, points: int | None = None) -> BoundFunction:
        """``f``, a Function of this model's graphs, evaluated numerically with buffers of its own and
        this model's parameters bound; with ``points``, over that many points in one call.

        Parameters
        ----------
        f : casadi.Function
            A Function of :attr:`graphs` whose last input is the parameter vector.
        points : int, optional
            Map ``f`` over this many points (:meth:`CostGraphs.mapped`).

        Returns
        -------
        BoundFunction
            The caller keeps it (its buffers are its own; see :class:`~model.numeric.BoundFunction`).
        """
        graphs = self.graphs
        g = f if points is None else graphs.mapped(f, points)
        return BoundFunction(graphs.numeric(g), self.theta)

    def prefetch(self, points, order: int) -> None:
        """Tell the Σ∞ backend which points a mapped evaluation is about to ask for (:meth:`SigmaBackend.prefetch`).

        The structured backend solves them together, shared among processes
        (:mod:`model.parallel`); the other backends do nothing.  Values are unchanged.

        Parameters
        ----------
        points : iterable of (float, float)
            The points ``(p, q)``.
        order : int
            Highest total order of Σ∞'s derivatives the evaluation needs: 0 for the costs, 1 for
            their gradients, 2 for their Hessians.
        """
        self.backend.prefetch(self.error_model, [(float(p), float(q)) for p, q in points], int(order))

    def _radius(self, p: float, q: float, seconds: float | None) -> tuple[float, float | None, bool]:
        """``ρ``, the bound that stands for it if it took longer than ``seconds``, and whether the
        point is admissible (see :meth:`evaluate`)."""
        if seconds is None or self.game.n <= DENSE_MAX_N or self.truncation is not None:
            rho, upper = self.rho(p, q), None
        else:
            stein = structured_stein(self.error_model)
            try:
                rho, upper = stein.rho(p, q, deadline=time.monotonic() + seconds), None
            except RhoDeadline as stop:
                rho, upper = math.nan, stop.upper
                return rho, upper, upper < 1.0 or stein.admissible(p, q)[0]
        if not math.isfinite(rho):
            raise NumericalRangeError(
                f"rho(p, q) at (p, q) = ({p:g}, {q:g}) is not a finite number: the Stein operator "
                "M o (Phi X Phi') overflows double precision (see model.discretization)"
            )
        return rho, upper, rho < 1.0

    def rho(self, p: float, q: float) -> float:
        """Spectral radius ``ρ(p, q)``; the point is admissible iff it is < 1.

        Parameters
        ----------
        p, q : float
            The players' probabilities.

        Returns
        -------
        float
            ``ρ`` (:func:`~model.spectral_radius` on this game's error model).
        """
        return spectral_radius(self.error_model, p, q)

    def evaluate(
        self,
        p: float,
        q: float,
        derivatives: bool = False,
        strict: bool = False,
        rho_seconds: float | None = None,
    ) -> CostEvaluation:
        """Costs (and optionally gradients and Hessians) at ``(p, q)``.

        Parameters
        ----------
        p, q : float
            Probabilities of not transmitting, in ``[0, 1]``.
        derivatives : bool
            Also return gradients and Hessians.
        strict : bool
            Raise :class:`InadmissibleError` instead of flagging a point with
            ``ρ ≥ 1``.
        rho_seconds : float, optional
            Seconds ``ρ`` may take above :data:`~model.admissible.DENSE_MAX_N` states, on a
            backend exact to its residual.  Past them ``ρ`` is NaN, the result holds a proved
            upper bound (:attr:`CostEvaluation.rho_upper`), and admissibility is decided by
            :meth:`model.structured_stein.StructuredStein.admissible`, which needs no
            eigenvalue.  By default ``ρ`` takes what it takes.

        Returns
        -------
        CostEvaluation
            The values; NaN costs and ``admissible=False`` outside ``D``.

        Raises
        ------
        ProbabilityError
            ``p`` or ``q`` is not a number in ``[0, 1]``.
        InadmissibleError
            With ``strict`` and ``ρ(p, q) ≥ 1``.
        NumericalRangeError
            A value at an admissible point (``J1``, ``J2``, ``Σ∞``, a derivative,
            ``ρ``) is not finite: it overflows double precision.  Values are
            returned as computed up to that limit, however large: for the scalar
            example at ``h = 200``, ``J1(0, 0) = J̃* + λ11 + λ12 ≈ 8.5e259`` is
            exact, while ``∂J1/∂p = tr(Λ̃ Σ_p) − λ11`` there is about ``1e520``
            and raises.  No ``NaN`` or ``inf`` is ever returned for an
            admissible point.
        """
        p = check_probability("p", p)
        q = check_probability("q", q)
        with np.errstate(all="ignore"):
            rho, upper, inside = self._radius(p, q, rho_seconds)
        N = 2 * self.game.n
        common = {
            "p": p,
            "q": q,
            "rho": rho,
            "rho_upper": upper,
            "sigma": self.sigma,
            "truncation": self.truncation,
        }
        if not inside:
            if strict:
                raise InadmissibleError(
                    f"(p, q) = ({p:g}, {q:g}) is outside the admissible set: "
                    + (
                        f"rho(p, q) = {rho:.6g} >= 1"
                        if upper is None
                        else "(I - L)^-1 (I) is not positive definite (rho >= 1)"
                    )
                    + ", so the error covariance has no steady state"
                )
            nan2 = np.full(2, np.nan) if derivatives else None
            nan22 = np.full((2, 2), np.nan) if derivatives else None
            return CostEvaluation(
                J1=math.nan,
                J2=math.nan,
                admissible=False,
                Sigma=np.full((N, N), np.nan),
                truncation_bound=(math.inf if self.truncation is not None else None),
                grad_J1=nan2,
                grad_J2=nan2,
                hess_J1=nan22,
                hess_J2=nan22,
                **common,
            )
        t = self.theta
        with np.errstate(all="ignore"):
            values: dict[str, Any] = {
                "J1": float(self.J1(p, q, t)),
                "J2": float(self.J2(p, q, t)),
                "Sigma": np.array(self.Sigma(p, q, t)),
            }
            if derivatives:
                values.update(
                    grad_J1=np.array([float(v) for v in self.grad_J1(p, q, t)]),
                    grad_J2=np.array([float(v) for v in self.grad_J2(p, q, t)]),
                    hess_J1=np.array(self.hess_J1(p, q, t)),
                    hess_J2=np.array(self.hess_J2(p, q, t)),
                )
            bound = self.backend.bound(self.error_model, p, q, rho)
        for name, value in values.items():
            if not np.all(np.isfinite(value)):
                raise self._overflow(name, p, q, rho, values)
        if bound is not None and not math.isfinite(bound):  # inside D a bound always exists
            raise self._overflow("truncation_bound", p, q, rho, values)
        return CostEvaluation(admissible=True, truncation_bound=bound, **common, **values)

    def _overflow(
        self, name: str, p: float, q: float, rho: float, values: dict[str, Any]
    ) -> NumericalRangeError:
        """The error for a quantity that is not finite at an admissible point: what overflowed, and why."""
        em = self.error_model
        sizes = [
            f"J~* = {em.J_tilde_star:.3g}",
            f"largest |Lambda~| = {float(np.max(np.abs(em.Lambda_tilde))):.3g}",
            f"largest |W| = {float(np.max(np.abs(em.W))):.3g}",
        ]
        sigma = values.get("Sigma")
        if sigma is not None and np.all(np.isfinite(sigma)):
            sizes.append(f"largest |Sigma_inf| = {float(np.max(np.abs(sigma))):.3g}")
        # Σ∞ ⪯ (sum of |W| over the N² entries)/(1 − ρ) entrywise in size, so the costs are at most about
        # J̃* + N² |Λ̃| N² |W| / (1 − ρ) plus the transmission costs: where that is far inside the
        # doubles, nothing overflowed, and the iterative solve is what failed.
        N = em.A_bar.shape[0]
        with np.errstate(all="ignore"):
            reach = abs(em.J_tilde_star) + float(N) ** 4 * float(np.max(np.abs(em.Lambda_tilde))) * float(
                np.max(np.abs(em.W))
            ) / max(1.0 - rho, np.finfo(float).tiny)
        if self.backend.name == "structured" and reach < 1e250:
            return NumericalRangeError(
                f"{name} at (p, q) = ({p:g}, {q:g}) could not be computed although rho = {rho:.6g} < 1 and no "
                f"quantity there is near overflow ({', '.join(sizes)}): the structured solver's iterative solve "
                f"for Sigma_inf did not converge (its iterations grow like 1/(1 - rho), here 1 - rho = "
                f"{1.0 - rho:.3g}); a point farther from the edge of D is computed"
            )
        g = self.game
        mu = float(np.max(np.linalg.eigvals(em.A_bar).real))
        lam = g.cost_scale * max(abs(g.lambda11), abs(g.lambda12), abs(g.lambda21), abs(g.lambda22))
        if lam > 1e300:
            hint = f"the transmission costs c lambda (up to {lam:.3g}, cost_per = {g.cost_per!r}) are near the largest double"
        elif mu > 0:
            hint = (
                f"with the unstable mode mu = {mu:.4g} of A these grow like e^(2 h mu) (h = {g.h:g}); "
                "a smaller h keeps them in range"
            )
        else:
            hint = "the entries of A, G, Q, R1, R2 and the lambdas span too many orders of magnitude for double precision"
        return NumericalRangeError(
            f"{name} at (p, q) = ({p:g}, {q:g}) is not a finite number although rho = {rho:.6g} < 1: "
            f"it overflows double precision ({', '.join(sizes)}); {hint}"
        )


def cost_model(game: Game, sigma: str = "auto", truncation: int | None = None) -> CostModel:
    """The :class:`CostModel` of ``game`` and backend, built once and kept with its graphs.

    ``truncation=None`` with ``sigma="truncated"`` is the default ``t_p`` and
    shares its entry.

    Parameters
    ----------
    game : Game
        The game.
    sigma : {"auto", "exact", "exact-symbolic", "structured", "truncated"}
        Σ∞ backend.
    truncation : int, optional
        ``t_p`` of the truncated backend (default 400).

    Returns
    -------
    CostModel
    """
    graphs = cost_graphs(game, sigma, truncation)
    backend = graphs.backend
    return graphs.games.get(game, lambda: CostModel(game, backend.name, backend.truncation))
