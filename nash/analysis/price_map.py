"""The inner map of a price design: log-prices → the certified equilibrium and its derivatives.

:class:`EquilibriumMap` takes the free prices ``λ = e^u`` to the certified
equilibrium of the game with those prices (:func:`nash.solve`; where the game
has several, the one nearest the previous answer) and its derivatives by the
implicit function theorem (:func:`nash.sensitivity`), cached per point.

A probability held at a bound (``p* = 0`` with ``F1 > 0``: player 1 always
transmits) does not move with the prices, so its derivative is zero and an
outer problem would stall there.  The map therefore reports, for a held
coordinate, the *virtual* position one Newton step on its own first-order
condition away, ``p̃ = p* − F1/(∂F1/∂p)`` (below 0 while the bound holds, 0
where it stops holding), with the derivative ``−(∂F1/∂θ)/(∂F1/∂p)``: the map
is continuous across the bound and its slope tells the outer problem which
way the bound lets go.  IPOPT sees the map through
:class:`.price_callback.PriceCallback`.

Also what both designs (:mod:`.design`, :mod:`.design_cost`) share: the
checks of their free prices and bounds and where they start
(:func:`design_start`), and the end (:class:`DesignStart`: the best point
solved, the prices at a bound, the re-solved equilibria).  Only ``lambda11`` and
``lambda22`` move best responses: ``λ12`` and ``λ21`` change what a player
pays for the opponent's transmissions, never what it chooses, so naming them
is an error, as is any other parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import Game, ParameterError, ProblemSizeError, cost_model, with_parameters
from model.cost_graphs import COST_PARAMETERS
from model.names import PRICES
from model.pace import Pace
from model.parameters import game_parameter
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_int

from ..equilibrium import solve
from ..kkt import kkt_system
from ..names import DEFAULT_PRICE_BOUNDS, DESIGN_PARAMETERS
from ..sensitivities import SensitivityError, sensitivity, theta_partials
from .price_callback import PriceCallback
from .results import AnalysisError, NoEquilibriumError

__all__ = [
    "BOUND_TOL",
    "DEFAULT_PRICE_BOUNDS",
    "DESIGN_PARAMETERS",
    "MAX_INNER_FAILURES",
    "DesignError",
    "DesignStart",
    "EquilibriumMap",
    "PriceCallback",
    "check_bounds",
    "check_free",
    "design_start",
    "start_prices",
]

#: After this many prices without a certified equilibrium the inner map stops solving (it answers NaN,
#: which ends IPOPT's line search) and the best point solved so far is the answer: far in a region
#: without equilibria each failed solve costs a full search of starts.
MAX_INNER_FAILURES = 100
#: A log-price within this of a log-bound is at that bound.
BOUND_TOL = 1e-9


class DesignError(AnalysisError):
    """A design request that cannot be answered as asked (bad target, a price that cannot move the rates)."""


def check_free(game: Game, free: Any) -> list[str]:
    """The free prices of a design, by canonical name.

    Parameters
    ----------
    game : Game
        The game whose parameters are named.
    free : str or sequence of str
        The prices the design may move.

    Returns
    -------
    list of str
        Names among :data:`DESIGN_PARAMETERS`, in the order given.

    Raises
    ------
    ParameterError
        A name that is no parameter of the game.
    DesignError
        None named, one named twice, or a parameter that cannot move the rates
        (an opponent's price, or no price at all).
    """
    if isinstance(free, str):
        free = [free]
    names = []
    for n in free:
        try:
            names.append(game_parameter(n, game).name)
        except ParameterError:
            raise ParameterError(
                f"unknown free parameter {n!r}: design moves {' and/or '.join(DESIGN_PARAMETERS)}"
            ) from None
    own = " and/or ".join(DESIGN_PARAMETERS)
    if not names:
        raise DesignError(f"free must name at least one price: {', '.join(DESIGN_PARAMETERS)}")
    if len(set(names)) != len(names):
        raise DesignError(f"free names a price twice: {names}")
    for n in names:
        if n in PRICES and n not in DESIGN_PARAMETERS:
            raise DesignError(
                f"free parameter {n} cannot move the rates: a price of the opponent's transmissions "
                f"changes the costs' values, never a best response; free prices are "
                f"{', '.join(DESIGN_PARAMETERS)}"
            )
        if n not in DESIGN_PARAMETERS:
            raise DesignError(
                f"free parameter {n} is not a communication price; design moves {own} "
                "(use nash.sensitivity for the effect of other parameters)"
            )
    return names


def check_bounds(bounds: Any) -> tuple[float, float]:
    """The bounds of every free price, checked.

    Parameters
    ----------
    bounds : pair of float
        ``(lo, hi)``.

    Returns
    -------
    tuple of float
        ``(lo, hi)`` with ``0 < lo < hi``, finite.

    Raises
    ------
    DesignError
        Not a pair of numbers, or not ``0 < lo < hi``.
    """
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise DesignError(f"bounds must be a pair (lo, hi) of prices, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise DesignError(f"bounds must satisfy 0 < lo < hi (finite), got ({lo}, {hi})")
    return lo, hi


def start_prices(
    game: Game, names: list[str], lo: float, hi: float
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The game's own free prices, the log-prices the design starts from (clipped to the bounds), the clipped.

    Parameters
    ----------
    game : Game
        The game.
    names : list of str
        The free prices.
    lo, hi : float
        Their bounds.

    Returns
    -------
    start : numpy.ndarray
        The game's values of the free prices.
    u0 : numpy.ndarray
        Their logarithms, clipped to ``[log lo, log hi]``.
    clipped : tuple of str
        The prices that lay outside the bounds.
    """
    start = np.array([game_parameter(n, game).value(game) for n in names])
    clipped = tuple(n for n, v in zip(names, start) if not lo <= v <= hi)
    return start, np.log(np.clip(start, lo, hi)), clipped


class EquilibriumMap:
    """Log-prices ``u`` → the certified equilibrium and its derivatives, cached per point.

    Parameters
    ----------
    game : Game
        The game whose free prices move.
    names : list of str
        The free prices (checked by :func:`check_free`).
    sigma : str
        Concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    """

    def __init__(self, game: Game, names: list[str], sigma: str, truncation: int | None) -> None:
        self.game, self.names, self.sigma, self.truncation = game, names, sigma, truncation
        self.cache: dict[tuple[float, ...], Any] = {}
        self.last: tuple[float, float] | None = None
        self.solves = 0
        self.failures = 0
        # An outer optimiser's evaluations are as many as it needs: under a command's clock
        # (model.pace) the next solve is refused when it would end past the limit.
        self.stopped: ProblemSizeError | None = None
        self._pace = Pace("the design's outer iterations", None, "inner solve", "a smaller --max-iter")

    def game_at(self, u: np.ndarray) -> Game:
        """The game with its free prices at ``exp(u)``.

        Parameters
        ----------
        u : numpy.ndarray
            Log-prices of the free prices, in the order of :attr:`names`.

        Returns
        -------
        Game
        """
        return with_parameters(self.game, {n: float(math.exp(v)) for n, v in zip(self.names, u)})

    def check_stopped(self) -> None:
        """Raise what stopped the outer iterations (the command's clock), if anything did.

        Raises
        ------
        ProblemSizeError
            The outer iterations would have passed the command's time limit.
        """
        if self.stopped is not None:
            raise self.stopped

    def point(self, u: np.ndarray) -> Any:
        """The certified equilibrium at ``u``, its sensitivity and its virtual position, solved once per ``u``.

        Where the game has several equilibria the one nearest the last answer
        is taken.  After :data:`MAX_INNER_FAILURES` prices without one, new
        points are not solved.

        Parameters
        ----------
        u : numpy.ndarray
            Log-prices of the free prices, in the order of :attr:`names`.

        Returns
        -------
        tuple or None
            ``(equilibrium, sensitivity, (x̃, dx̃/dθ))`` (the last two ``None``
            where the derivative does not exist), or ``None`` without a
            certified equilibrium.
        """
        key = tuple(float(v) for v in u)
        if key in self.cache:
            return self.cache[key]
        if self.failures >= MAX_INNER_FAILURES:
            return None
        self.solves += 1
        try:
            # The inner solve's own loops are paced too (model.pace); raised inside the outer
            # solver's callback, CasADi would catch a refusal: it is kept, and raised by
            # check_stopped once the outer solver returns; no point is solved after it.
            self._pace.tick(self.solves - 1)
            value = self._solved(self.game_at(u))
        except ProblemSizeError as exc:
            self.stopped, self.failures = exc, MAX_INNER_FAILURES
            return None
        if value is None:
            self.failures += 1
        self.cache[key] = value
        return value

    def _solved(self, g: Game) -> Any:
        """:meth:`point`'s value for the game ``g``: its certified equilibrium nearest the last answer,
        the sensitivity and the virtual position; ``None`` without a certified equilibrium."""
        res = solve(g, sigma=self.sigma, truncation=self.truncation)
        eqs = [e for e in res.equilibria if e.certified]
        if not eqs:
            return None
        ref = self.last
        eq = eqs[0] if ref is None else min(eqs, key=lambda e: max(abs(e.p - ref[0]), abs(e.q - ref[1])))
        try:
            sens = sensitivity(g, eq, wrt=self.names, sigma=self.sigma, truncation=self.truncation)
        except SensitivityError:
            sens = None
        value = (eq, sens, self._virtual(g, eq, sens))
        self.last = (eq.p, eq.q)
        return value

    def _virtual(self, g: Game, eq: Any, sens: Any) -> tuple[np.ndarray, np.ndarray] | None:
        """``(x̃, dx̃/dθ)``: the equilibrium, a held coordinate replaced by its virtual position (module docstring)."""
        if sens is None:
            return None
        x = np.array([eq.p, eq.q])
        dx = np.vstack([sens.dp, sens.dq])
        if sens.held == (None, None):
            return x, dx
        cm = cost_model(g, self.sigma, self.truncation)
        pt = kkt_system(cm).at(eq.p, eq.q)
        dF = theta_partials(cm, eq.p, eq.q)[0][:, [COST_PARAMETERS.index(n) for n in self.names]]
        JF = pt.jacobian
        for i, held in enumerate(sens.held):
            if held is not None and JF[i, i] > 0:
                x[i] -= pt.F[i] / JF[i, i]
                dx[i] = -dF[i] / JF[i, i]
        return x, dx

    def rates(self, u: np.ndarray) -> np.ndarray:
        """The players' transmission rates ``1 − x̃`` at ``u`` (virtual positions for held coordinates).

        Parameters
        ----------
        u : numpy.ndarray
            Log-prices of the free prices, in the order of :attr:`names`.

        Returns
        -------
        numpy.ndarray
            Two rates; NaN without a certified equilibrium.
        """
        v = self.point(u)
        if v is None:
            return np.full(2, np.nan)
        x = np.array([v[0].p, v[0].q]) if v[2] is None else v[2][0]
        return 1.0 - x

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """``d(rates)/du`` at ``u`` (the chain rule through ``λ = e^u``).

        Parameters
        ----------
        u : numpy.ndarray
            Log-prices of the free prices, in the order of :attr:`names`.

        Returns
        -------
        numpy.ndarray
            2 × ``len(u)``; NaN where the derivative does not exist.
        """
        v = self.point(u)
        if v is None or v[2] is None:
            return np.full((2, len(u)), np.nan)
        lam = np.exp(np.asarray(u, dtype=float))
        return -v[2][1] * lam[None, :]


@dataclass(frozen=True)
class DesignStart:
    """Where both designs start, and the steps of their end they share.

    Attributes
    ----------
    names : list of str
        The free prices, checked.
    bounds : (float, float)
        Bounds of every free price, checked.
    max_iter : int
        Iterations of the outer problem.
    sigma : str
        The concrete Σ∞ backend (``"auto"`` resolved).
    truncation : int or None
        ``t_p`` of the truncated backend.
    start : numpy.ndarray
        The game's own free prices.
    u0 : numpy.ndarray
        The log-prices the design starts from: ``start`` clipped to the bounds.
    clipped : tuple of str
        The free prices that were clipped.
    inner : EquilibriumMap
        The equilibrium map of the game, log-prices → certified equilibrium.
    """

    names: list[str]
    bounds: tuple[float, float]
    max_iter: int
    sigma: str
    truncation: int | None
    start: np.ndarray
    u0: np.ndarray
    clipped: tuple[str, ...]
    inner: EquilibriumMap

    @property
    def log_bounds(self) -> tuple[list[float], list[float]]:
        """``(lbx, ubx)`` of the log-prices, for IPOPT."""
        n = len(self.names)
        return [math.log(self.bounds[0])] * n, [math.log(self.bounds[1])] * n

    def no_start_error(self) -> NoEquilibriumError:
        """The error of a design whose starting prices have no certified equilibrium, saying which prices.

        Returns
        -------
        NoEquilibriumError
            To be raised by the design.

        Raises
        ------
        ProblemSizeError
            The starting solve was refused by the command's clock (it is not a game without an
            equilibrium).
        """
        self.inner.check_stopped()
        lo, hi = self.bounds
        at = ", ".join(f"{n} = {v:g}" for n, v in zip(self.names, np.exp(self.u0)))
        if self.clipped:
            own = ", ".join(f"{n} = {v:g}" for n, v in zip(self.names, self.start) if n in self.clipped)
            where = f"at its starting prices ({at}: the game's {own} clipped to the price bounds [{lo:g}, {hi:g}])"
        else:
            where = f"at its own prices ({at})"
        return NoEquilibriumError(
            f"the game has no certified equilibrium {where}: the design starts from one "
            "(ccgame analyse no-equilibrium explains why there is none)"
        )

    def best_solved(self, u_end: Sequence[float], objective: Callable[[np.ndarray], float]) -> np.ndarray:
        """IPOPT's end point, or the solved point with a smaller ``objective``.

        IPOPT may end on a trial point whose inner solve failed (``objective``
        NaN there), or accept a point worse than one it passed; the answer is
        the best of the points the inner map solved.

        Parameters
        ----------
        u_end : sequence of float
            IPOPT's end point (log-prices).
        objective : callable
            The outer problem's objective of log-prices.

        Returns
        -------
        numpy.ndarray
            The log-prices of the answer.

        Raises
        ------
        ProblemSizeError
            The outer iterations were stopped by the command's clock (:meth:`EquilibriumMap.check_stopped`).
        """
        self.inner.check_stopped()
        u_end = np.asarray(u_end, dtype=float)
        end = objective(u_end)
        solved = [(objective(np.array(k)), k) for k, v in self.inner.cache.items() if v is not None]
        solved = [(f, k) for f, k in solved if math.isfinite(f)]
        if solved:
            best, key = min(solved)
            if not math.isfinite(end) or best < end:
                return np.array(key)
        return u_end

    def at_bound(self, u: Sequence[float]) -> tuple[str, ...]:
        """The free prices of log-prices ``u`` that lie on a bound.

        Parameters
        ----------
        u : sequence of float
            Log-prices.

        Returns
        -------
        tuple of str
            Within :data:`BOUND_TOL` of a log-bound.
        """
        lo, hi = (math.log(b) for b in self.bounds)
        return tuple(n for n, v in zip(self.names, u) if v <= lo + BOUND_TOL or v >= hi - BOUND_TOL)

    def resolved(self, u: Sequence[float]) -> list[Any]:
        """The certified equilibria of the game at log-prices ``u``, solved afresh (not from the map's cache).

        Parameters
        ----------
        u : sequence of float
            Log-prices.

        Returns
        -------
        list of Equilibrium
        """
        designed = self.inner.game_at(np.asarray(u, dtype=float))
        return [
            e for e in solve(designed, sigma=self.sigma, truncation=self.truncation).equilibria if e.certified
        ]


def design_start(
    game: Game, free: Any, bounds: Any, max_iter: Any, sigma: Any, truncation: Any
) -> DesignStart:
    """Check a design's arguments and set up its inner map at the game's own (clipped) prices.

    Parameters
    ----------
    game : Game
        The game.
    free : str or sequence of str
        The free prices (:func:`check_free`).
    bounds : pair of float
        Their bounds (:func:`check_bounds`).
    max_iter : int
        Iterations of the outer problem.
    sigma : str
        Σ∞ backend (``"auto"`` resolved here).
    truncation : int or None
        ``t_p`` of the truncated backend.

    Returns
    -------
    DesignStart

    Raises
    ------
    DesignError
        ``free`` or ``bounds`` as :func:`check_free` and :func:`check_bounds` say.
    ParameterError
        A free parameter that does not exist.
    OptionError
        ``max_iter`` not an integer ``>= 1``, or a bad backend.
    """
    names = check_free(game, free)
    lo, hi = check_bounds(bounds)
    max_iter = check_int("max_iter", max_iter, 1)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    start, u0, clipped = start_prices(game, names, lo, hi)
    return DesignStart(
        names=names,
        bounds=(lo, hi),
        max_iter=max_iter,
        sigma=sigma,
        truncation=truncation,
        start=start,
        u0=u0,
        clipped=clipped,
        inner=EquilibriumMap(game, names, sigma, truncation),
    )
