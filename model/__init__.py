"""ccgame's model: from a game description to the players' costs.

The pipeline, one module a step:

    game (validated input; parameters by name) → riccati (saddle-point controllers)
    → wellposedness (the assumptions, checked) → discretization (error model)
    → stein (the covariance recursion as a linear map)
    → structured_stein (the same equation in O(n³)) → admissible (ρ, D, bounds)
    → sigma (Σ∞(p, q) graph backends) → costs (J1, J2 and the first-order map)

Nothing here solves for an equilibrium; that is :mod:`nash`.  ``docs/model.md``
states the mathematics and the conventions.
"""

from .admissible import EDGE_MARGIN, admissible_intervals, spectral_radii, spectral_radius, truncation_bound
from .cache import CacheInfo, cache_info, clear_caches
from .costs import (
    COST_PARAMETERS,
    CostEvaluation,
    CostGraphs,
    CostModel,
    cost_graphs,
    cost_model,
    cost_parameters,
    cost_structure,
)
from .discretization import ErrorModel, discretize, error_drift
from .errors import (
    CcgameError,
    GameError,
    InadmissibleError,
    NumericalRangeError,
    OptionError,
    ParameterError,
    ProbabilityError,
    ProblemSizeError,
)
from .game import Game, load_game
from .parameters import (
    GRAPH_PARAMETERS,
    SCALAR_PARAMETERS,
    GameParameter,
    game_parameter,
    parameter_names,
    with_parameters,
)
from .riccati import SaddlePoint, saddle_point
from .sigma import (
    DEFAULT_TRUNCATION,
    MAX_TRUNCATION,
    SIGMA_BACKENDS,
    ExactSigma,
    SigmaBackend,
    TruncatedSigma,
    choose_sigma,
    make_sigma_backend,
    resolve_sigma,
    resolve_truncation,
)
from .simulate import SimulationResult, Trajectories, simulate
from .stein import mask, steady_state_covariance, stein_reduced
from .validation import check_choice, check_int, check_positive, check_probability
from .wellposedness import Check, WellPosednessReport, well_posedness

__all__ = [
    "COST_PARAMETERS",
    "DEFAULT_TRUNCATION",
    "EDGE_MARGIN",
    "GRAPH_PARAMETERS",
    "MAX_TRUNCATION",
    "SCALAR_PARAMETERS",
    "SIGMA_BACKENDS",
    "CacheInfo",
    "CcgameError",
    "Check",
    "CostEvaluation",
    "CostGraphs",
    "CostModel",
    "ErrorModel",
    "ExactSigma",
    "Game",
    "GameError",
    "GameParameter",
    "InadmissibleError",
    "NumericalRangeError",
    "OptionError",
    "ParameterError",
    "ProbabilityError",
    "ProblemSizeError",
    "SaddlePoint",
    "SigmaBackend",
    "SimulationResult",
    "Trajectories",
    "TruncatedSigma",
    "WellPosednessReport",
    "admissible_intervals",
    "cache_info",
    "check_choice",
    "check_int",
    "check_positive",
    "check_probability",
    "choose_sigma",
    "clear_caches",
    "cost_graphs",
    "cost_model",
    "cost_parameters",
    "cost_structure",
    "discretize",
    "error_drift",
    "game_parameter",
    "load_game",
    "make_sigma_backend",
    "mask",
    "parameter_names",
    "resolve_sigma",
    "resolve_truncation",
    "saddle_point",
    "simulate",
    "spectral_radii",
    "spectral_radius",
    "steady_state_covariance",
    "stein_reduced",
    "truncation_bound",
    "well_posedness",
    "with_parameters",
]
