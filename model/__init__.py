"""ccgame's model: from a game description to the players' costs.

The pipeline, one module a step:

    game (validated input; parameters by name) → riccati (saddle-point controllers)
    → wellposedness (the assumptions, checked) → discretization (error model)
    → stein (the covariance recursion as a linear map)
    → structured_stein (the same equation in O(n³)) → admissible (ρ, D, bounds)
    → sigma (Σ∞(p, q) graph backends) → cost_graphs (J1, J2 and the first-order map
    as Functions of the prices) → costs (one game's costs; cost_evaluation, their values at
    a point)

Nothing here solves for an equilibrium; that is :mod:`nash`.  ``docs/model.md``
states the mathematics and the conventions.

``__all__`` lists what a user calls; the steps' other functions are imported
from their modules (``from model.stein import mask``).  Every name is imported
from its module on first use (:mod:`model.lazy`), so ``import model`` loads
neither CasADi nor NumPy.
"""

from typing import TYPE_CHECKING

from model.lazy import attach

__all__ = [
    "DEFAULT_TRUNCATION",
    "SIGMA_BACKENDS",
    "SIGMA_CHOICES",
    "Bernoulli",
    "CacheInfo",
    "CcgameError",
    "Check",
    "CostEvaluation",
    "CostModel",
    "ErrorModel",
    "Game",
    "GameError",
    "InadmissibleError",
    "MonteCarloBatch",
    "NumericalRangeError",
    "OptionError",
    "ParameterError",
    "Periodic",
    "PolicyError",
    "PolicyEstimate",
    "PolicyEvaluation",
    "ProbabilityError",
    "ProblemSizeError",
    "SaddlePoint",
    "SchedulingPolicy",
    "SigmaBackend",
    "SimulationResult",
    "Threshold",
    "Trajectories",
    "WellPosednessReport",
    "admissible_intervals",
    "cache_info",
    "choose_sigma",
    "clear_caches",
    "cost_model",
    "discretize",
    "disk_cache_info",
    "load_game",
    "parameter_names",
    "saddle_point",
    "simulate",
    "spectral_radii",
    "spectral_radius",
    "steady_state_covariance",
    "truncation_bound",
    "well_posedness",
    "with_parameters",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        ".admissible": ["admissible_intervals", "spectral_radii", "spectral_radius", "truncation_bound"],
        ".cache": ["CacheInfo", "cache_info", "clear_caches", "disk_cache_info"],
        ".cost_evaluation": ["CostEvaluation"],
        ".costs": ["CostModel", "cost_model"],
        ".discretization": ["ErrorModel", "discretize"],
        ".errors": [
            "CcgameError",
            "GameError",
            "InadmissibleError",
            "NumericalRangeError",
            "OptionError",
            "ParameterError",
            "PolicyError",
            "ProbabilityError",
            "ProblemSizeError",
        ],
        ".game": ["Game", "load_game"],
        ".parameters": ["parameter_names", "with_parameters"],
        ".montecarlo": ["MonteCarloBatch", "PolicyEstimate"],
        ".periodic": ["PolicyEvaluation"],
        ".policies": ["Bernoulli", "Periodic", "SchedulingPolicy", "Threshold"],
        ".riccati": ["SaddlePoint", "saddle_point"],
        ".sigma": ["DEFAULT_TRUNCATION", "SIGMA_BACKENDS", "SIGMA_CHOICES", "SigmaBackend", "choose_sigma"],
        ".simulate": ["simulate"],
        ".simulation_results": ["SimulationResult", "Trajectories"],
        ".stein": ["steady_state_covariance"],
        ".wellposedness": ["Check", "WellPosednessReport", "well_posedness"],
    },
)

if TYPE_CHECKING:
    from .admissible import admissible_intervals, spectral_radii, spectral_radius, truncation_bound
    from .cache import CacheInfo, cache_info, clear_caches, disk_cache_info
    from .cost_evaluation import CostEvaluation
    from .costs import CostModel, cost_model
    from .discretization import ErrorModel, discretize
    from .errors import (
        CcgameError,
        GameError,
        InadmissibleError,
        NumericalRangeError,
        OptionError,
        ParameterError,
        PolicyError,
        ProbabilityError,
        ProblemSizeError,
    )
    from .game import Game, load_game
    from .montecarlo import MonteCarloBatch, PolicyEstimate
    from .parameters import parameter_names, with_parameters
    from .periodic import PolicyEvaluation
    from .policies import Bernoulli, Periodic, SchedulingPolicy, Threshold
    from .riccati import SaddlePoint, saddle_point
    from .sigma import (
        DEFAULT_TRUNCATION,
        SIGMA_BACKENDS,
        SIGMA_CHOICES,
        SigmaBackend,
        choose_sigma,
    )
    from .simulate import simulate
    from .simulation_results import SimulationResult, Trajectories
    from .stein import steady_state_covariance
    from .wellposedness import Check, WellPosednessReport, well_posedness
