"""Names and defaults nash's functions offer, in a module that imports nothing heavy.

The command line lists these in its help and checks its arguments against
them before CasADi or NumPy is imported; the modules that implement them
take them from here, so each list is written once.  (:mod:`model.names`
holds the model's: Σ∞ backends, parameters, prices.)
"""

from __future__ import annotations

from model.names import DEFAULT_TRUNCATION, OWN_PRICES

from .best_response.registry import BR_METHODS
from .equilibrium.registry import METHODS

__all__ = [
    "BR_METHODS",
    "COMPARE_METHODS",
    "CONNECT_TIMEOUT_S",
    "COST_TERMS",
    "DEFAULT_BACKENDS",
    "DEFAULT_CHECK_GRID",
    "DEFAULT_CURVE_POINTS",
    "DEFAULT_FD_HESSIAN_STEP",
    "DEFAULT_FD_STEP",
    "DEFAULT_FRONTIER_POINTS",
    "DEFAULT_MIXED_GRIDS",
    "DEFAULT_PRICE_BOUNDS",
    "DEFAULT_REPEAT",
    "DEFAULT_SWEEP_FACTORS",
    "DEFAULT_THRESHOLD_PATHS",
    "DEFAULT_THRESHOLD_STEPS",
    "DESIGN_COST_MAX_ITER",
    "DESIGN_MAX_ITER",
    "DESIGN_PARAMETERS",
    "MAX_GRID",
    "MAX_MIXED_GRID",
    "MAX_PRINT_TRUNCATION",
    "METHODS",
    "MIN_GRID",
    "PGD_SERIES_MAX_N",
    "SCREEN_GRID",
    "SCREEN_GRID_LARGE",
    "SCREEN_LARGE_N",
    "SURFACE_STYLES",
]

# ---------------------------------------------------------------- equilibria and best responses
# METHODS and BR_METHODS are the names of the method registries (nash.equilibrium.registry,
# nash.best_response.registry), which import nothing heavy either.
#: Points per axis of the start-point screening grid.
SCREEN_GRID = 11
#: Points per axis of the screening grid by default above :data:`SCREEN_LARGE_N` states, where
#: each point costs a structured solve of Σ∞ and its derivatives (0.1–0.2 s at n = 100).
SCREEN_GRID_LARGE = 6
#: Above this many states the default screening grid is :data:`SCREEN_GRID_LARGE`.
SCREEN_LARGE_N = 50
#: Largest n on which ``pgd`` (equilibria and best responses) runs on the paper's truncated series
#: by default, as the paper does; above, the automatic backend serves.  The paper's settings take
#: thousands of gradient steps, and the series' work per step, about ``40 t_p k²`` operations with
#: ``k = n(2n+1)``, grows as n⁴, far faster than the automatic backend's: up to here the ten
#: starts take seconds on the series, at n = 8 several times what they take on the automatic one.
PGD_SERIES_MAX_N = 4

# ---------------------------------------------------------------- comparison
#: Every method a comparison knows, in table order.
COMPARE_METHODS: tuple[str, ...] = (*METHODS, "scipy-br", "nashopt")
#: (sigma, truncation) of every backend compared by default.
DEFAULT_BACKENDS: tuple[tuple[str, int | None], ...] = (
    ("exact", None),
    ("truncated", 25),
    ("truncated", 100),
    ("truncated", DEFAULT_TRUNCATION),
)
#: Timed repeats per row (the median is reported).
DEFAULT_REPEAT = 3

# ---------------------------------------------------------------- derivatives and expressions
#: Step of the central differences of J for the gradients.  The error is
#: about ``eps |J| / h`` (rounding) plus ``h² |J'''| / 6`` (truncation); with
#: ``|J| ~ 10²`` both stay below ~1e-8 at this step.
DEFAULT_FD_STEP = 1e-6
#: Step of the second differences of J for the Hessians.  Their rounding grows
#: as ``eps |J| / h²``, so the step is larger (≈ eps^{1/4}); the error is
#: ~1e-6 relative for costs of order 10².
DEFAULT_FD_HESSIAN_STEP = 1e-4
#: Largest ``t_p`` whose truncated expressions :func:`nash.symbolic.expression_string`
#: prints; the string grows linearly in ``t_p``, and faster than that in ``n``.
MAX_PRINT_TRUNCATION = 5

# ---------------------------------------------------------------- sweeps and figures
#: How long to wait for a Dask scheduler before giving up, in seconds.
CONNECT_TIMEOUT_S = 10.0
#: How :func:`nash.plot.plot_surface` draws a sweep (``nash.plot.surface.SURFACE_STYLES``).
SURFACE_STYLES = ("surface", "heatmap")

# ---------------------------------------------------------------- analyses
#: Points per axis of a cost grid, at least and at most.  The maximum is a fixed limit, not a
#: memory estimate: at 501 the grid has 251 001 points, and every analysis checks its answers
#: against all of them.
MIN_GRID = 5
MAX_GRID = 501
#: Points per axis of the efficiency analysis' check grid.
DEFAULT_CHECK_GRID = 101
#: Points of the traced Pareto frontier.
DEFAULT_FRONTIER_POINTS = 31
#: Factors on all four communication prices of the efficiency sweep.
DEFAULT_SWEEP_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: Opponent probabilities at which both best-response curves are computed.
DEFAULT_CURVE_POINTS = 101
#: Points per axis of the grids the mixed equilibrium is solved on, coarse to fine.
DEFAULT_MIXED_GRIDS = (21, 51, 101, 201)
#: The finest grid of a mixed equilibrium: its linear program has one variable per point of an axis
#: and one constraint per point of the other, and its payoff matrix K² entries.
MAX_MIXED_GRID = 301
#: The prices a design may move: the ones that enter the players' own first-order conditions.
DESIGN_PARAMETERS = OWN_PRICES
#: Default bounds of every free price.
DEFAULT_PRICE_BOUNDS = (1e-3, 1e4)
#: The terms a designer's cost may weight: both costs, their shared estimation part, both rates.
COST_TERMS = ("J1", "J2", "E", "rate1", "rate2")
#: Outer IPOPT iterations of a design for target rates (Gauss–Newton on the rates) ...
DESIGN_MAX_ITER = 50
#: ... and of a design that minimises a designer's cost (a limited-memory quasi-Newton method).
DESIGN_COST_MAX_ITER = 100
#: Default Monte Carlo paths of every batch of the threshold game (:mod:`nash.schedules.threshold`).
DEFAULT_THRESHOLD_PATHS = 400
#: Default measured steps per path of the threshold game (after a burn-in of a tenth of them).
DEFAULT_THRESHOLD_STEPS = 2000
