"""ccgame's model: from a game description to the players' costs.

The pipeline, one module a step:

    game (validated input; parameters by name) → riccati (saddle-point controllers)
    → wellposedness (the assumptions, checked) → discretization (error model)
    → stein (the covariance recursion as a linear map)
    → structured_stein (the same equation in O(n³)) → admissible (ρ, D, bounds)
    → sigma (Σ∞(p, q) graph backends) → costs (J1, J2 and the first-order map)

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
    "CcgameError",
    "Check",
    "CostEvaluation",
    "CostModel",
    "ErrorModel",
    "Game",
    "GameError",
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
    "WellPosednessReport",
    "admissible_intervals",
    "choose_sigma",
    "cost_model",
    "discretize",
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

__getattr__, __dir__ = attach(__name__, {
    ".admissible": ["admissible_intervals", "spectral_radii", "spectral_radius", "truncation_bound"],
    # CostGraphs and the checks and backend resolution below are not API; nash.kkt, nash.equilibrium
    # and nash.best_response.problem import them from here.
    ".costs": ["CostEvaluation", "CostGraphs", "CostModel", "cost_model"],
    ".discretization": ["ErrorModel", "discretize"],
    ".errors": ["CcgameError", "GameError", "InadmissibleError", "NumericalRangeError", "OptionError",
                "ParameterError", "ProbabilityError", "ProblemSizeError"],
    ".game": ["Game", "load_game"],
    ".parameters": ["parameter_names", "with_parameters"],
    ".riccati": ["SaddlePoint", "saddle_point"],
    ".sigma": ["DEFAULT_TRUNCATION", "SIGMA_BACKENDS", "SIGMA_CHOICES", "SigmaBackend", "choose_sigma",
               "make_sigma_backend", "resolve_sigma", "resolve_truncation"],
    ".simulate": ["SimulationResult", "Trajectories", "simulate"],
    ".stein": ["steady_state_covariance"],
    ".validation": ["check_choice", "check_int", "check_positive", "check_probability"],
    ".wellposedness": ["Check", "WellPosednessReport", "well_posedness"],
})

if TYPE_CHECKING:
    from .admissible import admissible_intervals, spectral_radii, spectral_radius, truncation_bound
    from .costs import CostEvaluation, CostModel, cost_model
    from .costs import CostGraphs as CostGraphs
    from .discretization import ErrorModel, discretize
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
    from .parameters import parameter_names, with_parameters
    from .riccati import SaddlePoint, saddle_point
    from .sigma import (
        DEFAULT_TRUNCATION,
        SIGMA_BACKENDS,
        SIGMA_CHOICES,
        SigmaBackend,
        choose_sigma,
    )
    from .sigma import make_sigma_backend as make_sigma_backend
    from .sigma import resolve_sigma as resolve_sigma
    from .sigma import resolve_truncation as resolve_truncation
    from .simulate import SimulationResult, Trajectories, simulate
    from .stein import steady_state_covariance
    from .validation import check_choice as check_choice
    from .validation import check_int as check_int
    from .validation import check_positive as check_positive
    from .validation import check_probability as check_probability
    from .wellposedness import Check, WellPosednessReport, well_posedness
