"""ccgame's model: from a game description to the players' costs.

Game (validated input) → saddle-point controllers (:mod:`model.riccati`) →
discretised error model (:mod:`model.discretization`) → Σ∞(p, q) graph
(:mod:`model.covariance`) → costs J1, J2 (:mod:`model.costs`).
Nothing here solves for an equilibrium; that is :mod:`nash`.
"""

from .costs import CostEvaluation, CostModel, check_probability, cost_model
from .covariance import (
    DEFAULT_TRUNCATION,
    SIGMA_BACKENDS,
    ExactSigma,
    SigmaBackend,
    TruncatedSigma,
    admissible_intervals,
    make_sigma_backend,
    spectral_radius,
    steady_state_covariance,
    truncation_bound,
)
from .discretization import ErrorModel, discretize
from .errors import CcgameError, GameError, InadmissibleError, OptionError, ProbabilityError
from .game import Game, load_game
from .riccati import Check, SaddlePoint, WellPosednessReport, saddle_point, well_posedness

__all__ = [
    "DEFAULT_TRUNCATION",
    "SIGMA_BACKENDS",
    "CcgameError",
    "Check",
    "CostEvaluation",
    "CostModel",
    "ErrorModel",
    "ExactSigma",
    "Game",
    "GameError",
    "InadmissibleError",
    "OptionError",
    "ProbabilityError",
    "SaddlePoint",
    "SigmaBackend",
    "TruncatedSigma",
    "WellPosednessReport",
    "admissible_intervals",
    "check_probability",
    "cost_model",
    "discretize",
    "load_game",
    "make_sigma_backend",
    "saddle_point",
    "spectral_radius",
    "steady_state_covariance",
    "truncation_bound",
    "well_posedness",
]
