"""The players' costs of one game: :class:`CostModel` binds a game's prices to its cost graphs.

    J1(p,q) = J̃* + tr(Λ̃ Σ∞) + c (λ11 (1−p) + λ12 (1−q))      player 1 minimises over p
    J2(p,q) = J̃* + tr(Λ̃ Σ∞) − c (λ21 (1−p) + λ22 (1−q))      player 2 maximises over q

``c = 1`` per step (default: the paper's discrete formula, which reproduces
its figures) or ``1/h`` per unit time (the continuous-time objective divides
the transmission count by the horizon).  ``λ12`` and ``λ21`` change values,
never best responses.

The graphs themselves, with the prices as an input and the first-order map
every solver uses, are :mod:`model.cost_graphs`; a :class:`CostModel` binds
the ``theta`` of one game, and :func:`cost_model` caches it.
:meth:`CostModel.evaluate` (its result, :class:`model.cost_evaluation.CostEvaluation`)
never returns a number outside the admissible set ``D = {ρ < 1}`` without
flagging it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from .admissible import DENSE_MAX_N, spectral_radius
from .cache import Derived
from .cost_evaluation import CostEvaluation
from .cost_graphs import cost_graphs, cost_parameters
from .discretization import ErrorModel
from .errors import InadmissibleError, NumericalRangeError
from .game import Game
from .numeric import BoundFunction
from .perron import RhoDeadline
from .riccati import SaddlePoint
from .sigma import SigmaBackend
from .structured_stein import structured_stein
from .validation import check_probability

__all__ = ["CostModel", "cost_model"]


class CostModel(Derived):
    """Costs of one game as CasADi graphs, built once for a Σ∞ backend.

    The Functions are those of the game's :class:`~model.cost_graphs.CostGraphs` (shared by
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
        ``(λ11, λ12, λ21, λ22, c)`` of this game (:func:`~model.cost_graphs.cost_parameters`).
    graphs : model.cost_graphs.CostGraphs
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
            Map ``f`` over this many points (:meth:`~model.cost_graphs.CostGraphs.mapped`).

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
                if stop.upper < 1.0:
                    return math.nan, stop.upper, True
                # The identity test decides the point unless its solve stalls (g is NaN then):
                # only a decided verdict stands for ρ; else ρ itself, however long it takes.
                inside, g = stein.level_test(p, q)
                if inside or math.isfinite(g):
                    return math.nan, stop.upper, inside
                rho, upper = stein.rho(p, q), None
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
                raise self._overflow(name, p, q, rho, upper, values)
        if bound is not None and not math.isfinite(bound):  # inside D a bound always exists
            raise self._overflow("truncation_bound", p, q, rho, upper, values)
        return CostEvaluation(admissible=True, truncation_bound=bound, **common, **values)

    def _overflow(
        self, name: str, p: float, q: float, rho: float, upper: float | None, values: dict[str, Any]
    ) -> NumericalRangeError:
        """The error for a quantity that is not finite at an admissible point: what overflowed, and why.

        Where ρ was not found in its time (``upper`` its proved bound), the bound stands in for it:
        it overstates what the costs can reach, so nothing is said to be far from overflow that is not.
        """
        em = self.error_model
        if upper is not None:
            rho = upper if upper < 1.0 else 1.0 - np.finfo(float).eps
        said = (
            f"rho = {rho:.6g} < 1"
            if upper is None
            else f"rho <= {upper:.6g} (proved bound) and inside D"
            if upper < 1.0
            else "the point is inside D (the identity test; no bound on rho below 1 was proved in time)"
        )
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
                f"{name} at (p, q) = ({p:g}, {q:g}) could not be computed although {said} and no "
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
            f"{name} at (p, q) = ({p:g}, {q:g}) is not a finite number although {said}: "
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
