"""One player's best-response problem as CasADi graphs, numeric twins and a parametric IPOPT solver."""

from __future__ import annotations

import math
import time
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from model import Game, OptionError, admissible_intervals, cost_model, spectral_radius
from model.cache import BoundedMemo, Derived
from model.cost_graphs import CostGraphs
from model.numeric import BoundFunction, flat_function, sx_function

from ..kkt import IPOPT_DEFAULTS
from .results import BestResponseResult, Tally

__all__ = [
    "BR_IPOPT_OPTIONS",
    "PlayerGraphs",
    "PlayerProblem",
    "ipopt_options_key",
    "player_graphs",
    "player_problem",
]

#: IPOPT options of the one-dimensional best response on top of :data:`IPOPT_DEFAULTS`:
#: it starts at a scanned point close to the minimiser, so a small barrier parameter
#: and a small push off the bounds save iterations (an IPOPT iteration costs the work of
#: several cost evaluations).
BR_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.mu_init": 1e-6,
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "calc_lam_p": False,
}
#: Scan sizes whose vectorised objective a :class:`PlayerProblem` keeps.
SCAN_SIZES_KEPT = 16


class PlayerGraphs(Derived):
    """One player's objective as ``(x, y, theta)`` Functions and its parametric IPOPT solvers.

    Built once per graph structure (:class:`model.cost_graphs.CostGraphs`) and player by
    :func:`player_graphs` and kept with the graphs, so that games differing
    only in their communication costs share them; :class:`PlayerProblem`
    binds one game's ``theta``.

    Parameters
    ----------
    graphs : model.cost_graphs.CostGraphs
        The cost graphs of one structure and backend.
    player : {1, 2}
        Whose objective (1: ``J1`` over ``p``, 2: ``−J2`` over ``q``).
    """

    def __init__(self, graphs: CostGraphs, player: int) -> None:
        self.symbol = graphs.symbol
        self.player = player
        self.graphs = graphs
        functions = graphs.persistent(("player_graphs", player), self._build_functions)
        self.f: ca.Function = functions["f"]
        self.df: ca.Function = functions["df"]
        self.fgh: ca.Function = functions["fgh"]
        self.fgh_flat: ca.Function = functions["fgh_flat"]

    @cached_property
    def _nlp_parts(self) -> tuple[Any, Any, Any, Any]:
        """``(x, y, theta, f)``: the symbols and the objective; built only when something is built from them."""
        sym, graphs = self.symbol, self.graphs
        x, y = sym.sym("x"), sym.sym("y")
        theta = sym.sym("theta", graphs.n_theta)
        if self.player == 1:
            f = graphs.J1.call({"p": x, "q": y, "theta": theta})["J1"]
        else:
            f = -graphs.J2.call({"p": y, "q": x, "theta": theta})["J2"]
        return x, y, theta, f

    def _build_functions(self) -> dict[str, ca.Function]:
        x, y, theta, f = self._nlp_parts
        player = self.player
        df = ca.gradient(f, x)
        d2f = ca.gradient(df, x)
        ins, names = [x, y, theta], ["x", "y", "theta"]
        return {
            "f": sx_function(f"f{player}", ins, [f], names, ["f"]),
            "df": sx_function(f"df{player}", ins, [df], names, ["df"]),
            "fgh": sx_function(f"fgh{player}", ins, [f, df, d2f], names, ["f", "df", "d2f"]),
            "fgh_flat": flat_function(f"fgh{player}_flat", ins, [f, df, d2f], names),
        }

    @cached_property
    def node_data(self) -> ca.Function:
        """``(x, y, theta) -> [f, f', ∂f/∂y, ∂f/∂θ]`` stacked in one output, built on first use.

        What a continued deviation search (:mod:`nash.best_response.continued`) keeps of
        each node of a full scan.

        Returns
        -------
        casadi.Function
            One output of ``3 + k`` values, ``k`` the length of ``theta``.
        """
        x, y, theta, f = self._nlp_parts
        outs = [f, ca.gradient(f, x), ca.gradient(f, y), ca.gradient(f, theta)]
        return flat_function(f"nodes{self.player}", [x, y, theta], outs, ["x", "y", "theta"])

    @cached_property
    def theta_structure(self) -> tuple[np.ndarray]:
        """Where ``f`` is not affine in ``theta``, structurally.

        Returns
        -------
        tuple of numpy.ndarray
            ``(hessian,)``: ``k × k`` booleans, entry ``(i, j)`` true where ``∂²f/∂θ_i∂θ_j``
            is not structurally zero.
        """
        _, _, theta, f = self._nlp_parts
        return (np.array(ca.jacobian(ca.gradient(f, theta), theta).sparsity(), dtype=bool),)

    def solver(self, options: tuple = ()) -> ca.Function:
        """IPOPT on ``min f(x; y, theta)/s`` over ``lo ≤ x ≤ hi``, parameters ``(y, s, theta)``.

        Built on first use for each set of extra options and kept (on disk too, see
        :meth:`model.cache.Derived.persistent`).

        Parameters
        ----------
        options : tuple
            Extra IPOPT options as sorted ``(name, value)`` pairs (:func:`ipopt_options_key`).

        Returns
        -------
        casadi.Function

        Raises
        ------
        OptionError
            CasADi or IPOPT rejects an option.
        """
        return self.derived(
            ("solver", options),
            lambda: self.graphs.persistent(
                ("br_solver", self.player, options), lambda: self._build_solver(dict(options))
            ),
        )

    def _build_solver(self, options: dict[str, Any]) -> ca.Function:
        x, y, theta, f = self._nlp_parts
        # The objective is divided by a parameter s ~ |f| so that IPOPT's tolerance
        # is relative: costs scaled by 1e4 are the same game and must solve the same.
        s = self.symbol.sym("s")
        try:
            return ca.nlpsol(
                f"br{self.player}",
                "ipopt",
                {"x": x, "p": ca.vertcat(y, s, theta), "f": f / s},
                {**IPOPT_DEFAULTS, **BR_IPOPT_OPTIONS, **options},
            )
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "rejected"
            raise OptionError(f"ipopt_options were rejected by CasADi/IPOPT: {first}") from None


def player_graphs(graphs: CostGraphs, player: int) -> PlayerGraphs:
    """The :class:`PlayerGraphs` of one graph structure and player, built once and kept with the graphs.

    Parameters
    ----------
    graphs : model.cost_graphs.CostGraphs
        The cost graphs of one structure and backend.
    player : {1, 2}
        The player.

    Returns
    -------
    PlayerGraphs
    """
    return graphs.derived(("player_graphs", player), lambda: PlayerGraphs(graphs, player))


class PlayerProblem:
    """One player's best-response problem in one game: its graphs bound to the game's ``theta``.

    The objective to minimise is ``f(x; y) = J1(x, y)`` for player 1 and
    ``f(x; y) = −J2(y, x)`` for player 2; ``x`` is the player's own
    probability, ``y`` the opponent's.  Built per game, backend and player
    by :func:`player_problem`; the graphs and the IPOPT solver are shared
    (:class:`PlayerGraphs`).

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        A concrete Σ∞ backend name.
    truncation : int or None
        ``t_p`` of the truncated backend.
    player : {1, 2}
        The player.
    options : tuple
        Extra IPOPT options as sorted ``(name, value)`` pairs (:func:`ipopt_options_key`).
    cm : model.CostModel, optional
        ``cost_model(game, sigma, truncation)``, when the caller holds it.

    Attributes
    ----------
    f, df : casadi.Function
        ``(x, y, theta) -> f`` and ``(x, y, theta) -> f'``.
    fgh : casadi.Function
        ``(x, y, theta) -> (f, f', f'')`` in one call (the Newton polish).
    theta : casadi.DM
        The game's cost parameters, the third input of those Functions.
    """

    def __init__(
        self, game: Game, sigma: str, truncation: int | None, player: int, options: tuple = (), cm: Any = None
    ) -> None:
        self.cm = cost_model(game, sigma, truncation) if cm is None else cm
        self.player = player
        self.options = options
        graphs = self.cm.graphs
        self.graphs = player_graphs(graphs, player)
        self.f, self.df, self.fgh = self.graphs.f, self.graphs.df, self.graphs.fgh
        self._maps = BoundedMemo(SCAN_SIZES_KEPT)

    # Numeric twins for the hot paths (see model.numeric), bound on first use.
    @cached_property
    def _f(self) -> BoundFunction:
        return self.cm.bound_function(self.f)

    @cached_property
    def _fgh(self) -> BoundFunction:
        return self.cm.bound_function(self.graphs.fgh_flat)

    @cached_property
    def theta(self) -> ca.DM:
        """The game's cost parameters as a ``DM`` (converted once; a plain Function call takes it as is)."""
        return ca.DM(self.cm.theta)

    def ipopt(self, x0: float, y: float, scale: float, lo: float, hi: float) -> tuple[dict, dict]:
        """IPOPT from ``x0`` on ``[lo, hi]`` against ``y``, objective divided by ``scale``.

        Parameters
        ----------
        x0 : float
            The start.
        y : float
            The opponent's probability.
        scale : float
            Divides the objective, so that IPOPT's tolerance is relative.
        lo, hi : float
            The bounds (an admissible interval).

        Returns
        -------
        solution : dict
            The ``nlpsol`` result (``x``, ``f``, multipliers).
        stats : dict
            ``solver.stats()``: ``success``, ``return_status``, counts.
        """
        solver = self.graphs.solver(self.options)
        sol = solver(x0=x0, p=ca.vertcat(y, scale, self.theta), lbx=lo, ubx=hi)
        return sol, solver.stats()

    def gradient(self, x: float, y: float) -> float:
        """``f'(x; y)`` by a plain Function call.

        Parameters
        ----------
        x, y : float
            Own and opponent's probability.

        Returns
        -------
        float
        """
        return float(self.df(x, y, self.theta))

    def scan(self, xs: np.ndarray, y: float) -> np.ndarray:
        """``f`` at every point of ``xs`` in one vectorised evaluation.

        Parameters
        ----------
        xs : numpy.ndarray
            Own probabilities.
        y : float
            The opponent's probability.

        Returns
        -------
        numpy.ndarray
            ``f(xs[k]; y)``, one per point.
        """
        n = len(xs)
        fm = self._maps.get(n, lambda: self.cm.bound_function(self.f, n))
        self.cm.prefetch(self._points(xs, y), 0)
        return fm(xs, y)

    def _points(self, xs: np.ndarray, y: float) -> list[tuple[float, float]]:
        """The points ``(p, q)`` of own probabilities ``xs`` against ``y``."""
        return [(float(x), y) for x in xs] if self.player == 1 else [(y, float(x)) for x in xs]

    def nodes(self, xs: np.ndarray, y: float) -> np.ndarray:
        """:attr:`PlayerGraphs.node_data` at every point of ``xs`` in one vectorised evaluation.

        Parameters
        ----------
        xs : numpy.ndarray
            Own probabilities.
        y : float
            The opponent's probability.

        Returns
        -------
        numpy.ndarray
            ``len(xs) × (3 + k)``: one row per point, columns as :attr:`PlayerGraphs.node_data`.
        """
        n = len(xs)
        fm = self._maps.get(("nodes", n), lambda: self.cm.bound_function(self.graphs.node_data, n))
        self.cm.prefetch(self._points(xs, y), 1)
        return fm(xs, y).reshape(n, -1)

    def value(self, x: float, y: float) -> float:
        """``f(x; y)`` as a float.

        Parameters
        ----------
        x, y : float
            Own and opponent's probability.

        Returns
        -------
        float
        """
        return float(self._f(x, y)[0])

    def derivatives(self, x: float, y: float) -> np.ndarray:
        """``[f, f', f'']`` at ``x``.

        Parameters
        ----------
        x, y : float
            Own and opponent's probability.

        Returns
        -------
        numpy.ndarray
            Three values.
        """
        return self._fgh(x, y)

    def own_cost(self, f_value: float) -> float:
        """The player's own cost (``J1`` or ``J2``) from the objective value.

        Parameters
        ----------
        f_value : float
            ``f(x; y)``.

        Returns
        -------
        float
            ``f`` for player 1, ``−f`` for player 2.
        """
        return f_value if self.player == 1 else -f_value

    def rho(self, x: float, y: float) -> float:
        """``ρ`` at the player's ``x`` against the opponent's ``y`` (the arguments in the game's order).

        Parameters
        ----------
        x, y : float
            Own and opponent's probability.

        Returns
        -------
        float
        """
        em = self.cm.error_model
        return spectral_radius(em, x, y) if self.player == 1 else spectral_radius(em, y, x)

    def intervals(self, y: float) -> list[tuple[float, float]]:
        """The admissible intervals of the player's own probability against ``y``.

        Parameters
        ----------
        y : float
            The opponent's probability.

        Returns
        -------
        list of (float, float)
            :func:`model.admissible_intervals`.
        """
        return admissible_intervals(self.cm.error_model, self.player, y)

    def result(self, y: float, method: str, t0: float, tally: Tally, **kw: Any) -> BestResponseResult:
        """A :class:`BestResponseResult` at ``kw["x"]`` with objective ``kw["f"]`` (NaN outside D).

        Parameters
        ----------
        y : float
            The opponent's probability.
        method : str
            The method's name, for the result.
        t0 : float
            ``time.perf_counter()`` when the request began.
        tally : Tally
            The work counted.
        **kw
            ``x`` and ``f``, and the result's other fields (``success``,
            ``status``, ``message``, ...); ``known_rho = (x, ρ)`` saves computing
            ``ρ`` again at that ``x``.

        Returns
        -------
        BestResponseResult
        """
        cm = self.cm
        x = kw.pop("x")
        fval = kw.pop("f")
        known = kw.pop("known_rho", None)  # (x, ρ there) when the caller computed it
        rho = (
            known[1]
            if known is not None and known[0] == x
            else self.rho(x, y)
            if math.isfinite(x)
            else math.nan
        )
        return BestResponseResult(
            player=self.player,
            against=y,
            x=float(x),
            J=float(self.own_cost(fval)) if rho < 1.0 else math.nan,
            rho=float(rho),
            method=method,
            sigma=cm.sigma,
            truncation=cm.truncation,
            nit=tally.nit,
            nfev=tally.nfev,
            ngev=tally.ngev,
            unevaluated=tally.unevaluated,
            wall_time_s=time.perf_counter() - t0,
            **kw,
        )


def player_problem(
    game: Game, sigma: str, truncation: int | None, player: int, options: tuple = (), cm: Any = None
) -> PlayerProblem:
    """The :class:`PlayerProblem` of ``player``, built once and kept with the game's cost model.

    Parameters
    ----------
    game : Game
        The game.
    sigma : str
        A concrete Σ∞ backend name (resolved, not ``"auto"``).
    truncation : int, optional
        ``t_p`` of the truncated backend.
    player : {1, 2}
        The player.
    options : tuple
        Extra IPOPT options as a sorted tuple of pairs (:func:`ipopt_options_key`).
    cm : model.CostModel, optional
        ``cost_model(game, sigma, truncation)`` when the caller holds it already (saves the look-up).

    Returns
    -------
    PlayerProblem
    """
    cm = cost_model(game, sigma, truncation) if cm is None else cm
    return cm.derived(
        ("player_problem", player, options),
        lambda: PlayerProblem(game, sigma, truncation, player, options, cm),
    )


def ipopt_options_key(options: Any) -> tuple:
    """User IPOPT options as a hashable, sorted tuple (validated).

    Parameters
    ----------
    options : dict or None
        CasADi/IPOPT option names to values.

    Returns
    -------
    tuple
        Sorted ``(name, value)`` pairs; ``()`` for ``None``.

    Raises
    ------
    OptionError
        Not a dict with string keys, or a value that cannot be hashed.
    """
    if options is None:
        return ()
    if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
        raise OptionError(f"ipopt_options must be a dict of CasADi/IPOPT options, got {options!r}")
    try:
        key = tuple(sorted(options.items()))
        hash(key)
    except TypeError:
        raise OptionError("ipopt_options values must be numbers or strings") from None
    return key
