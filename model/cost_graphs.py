"""The cost graphs of one game structure: ``J1``, ``J2`` and their derivatives as CasADi Functions.

Every Function takes ``(p, q, theta)``; the costs are those of :mod:`model.costs`.

The first-order map
-------------------
Both players' first-order conditions are written once, in the sign of the
mixed complementarity problem on the box:

    F(p, q) = [∂J1/∂p, −∂J2/∂q],     x = (p, q) ∈ [0, 1]² ⊥ F(x),

i.e. ``F_i ≥ 0`` where ``x_i = 0``, ``F_i ≤ 0`` where ``x_i = 1`` and
``F_i = 0`` inside: player 1 minimises ``J1`` and player 2 minimises ``−J2``.
:attr:`CostGraphs.kkt` returns ``F`` and its Jacobian; every solver and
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
the same graph (:mod:`nash.sensitivities`).  A :class:`model.costs.CostModel` binds
the ``theta`` of one game.
"""

from __future__ import annotations

import math
import time
from collections.abc import Hashable
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from .cache import CACHE, MAX_GAMES, BoundedMemo, Derived
from .discretization import ErrorModel, discretize
from .errors import NumericalRangeError
from .game import Game
from .numeric import NumericFunction, mapped, sx_function
from .riccati import SaddlePoint, saddle_point
from .sigma import SigmaBackend, check_size, make_sigma_backend, resolve_sigma

__all__ = [
    "COST_PARAMETERS",
    "CostGraphs",
    "cost_graphs",
    "cost_parameters",
    "cost_structure",
]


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
    :class:`~model.costs.CostModel`, which binds ``theta`` of one game; this class holds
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
