"""Names and defaults the model offers, in a module that imports nothing.

The command line shows these in its help and checks its arguments against
them before anything heavy is imported; the modules that implement them
(:mod:`model.game`, :mod:`model.parameters`, :mod:`model.sigma`) take them
from here, so each list is written once.
"""

from __future__ import annotations

__all__ = [
    "AUTO",
    "DEFAULT_TRUNCATION",
    "ESTIMATE_METHODS",
    "GAME_POLICY_CLASSES",
    "MATRIX_FIELDS",
    "MAX_TRUNCATION",
    "MONTE_CARLO_PATHS",
    "MONTE_CARLO_STEPS",
    "OPEN_LOOP_CLASSES",
    "OWN_PRICES",
    "POLICY_CLASSES",
    "PRICES",
    "SCALAR_PARAMETERS",
    "SIGMA_CHOICES",
    "SIGMA_NAMES",
]

#: The communication prices of a game: own transmissions (``λ11``, ``λ22``), the opponent's (``λ12``, ``λ21``).
PRICES = ("lambda11", "lambda12", "lambda21", "lambda22")
#: The prices of a player's own transmissions: each must be > 0, and only they move a best response.
OWN_PRICES = ("lambda11", "lambda22")
#: Every scalar field of a game that can be moved by name.
SCALAR_PARAMETERS = (*PRICES, "h")
#: Matrices whose entries can be moved as ``NAME[i,j]``.
MATRIX_FIELDS = ("A", "B1", "B2", "G", "Q", "R1", "R2")

#: The automatic Σ∞ backend: resolved by the game's size (:func:`model.sigma.choose_sigma`).
AUTO = "auto"
#: Every Σ∞ backend, by name, in the order of :data:`model.sigma.SIGMA_BACKENDS`.
SIGMA_NAMES = ("exact", "exact-symbolic", "structured", "truncated")
#: Every accepted value of ``sigma``.
SIGMA_CHOICES = (AUTO, *SIGMA_NAMES)
#: The paper's ``t_p``: the truncated backend's number of terms when none is given.
DEFAULT_TRUNCATION = 400
#: The scheduling-policy classes (:mod:`model.policies`), the paper's coin flip first (the default).
POLICY_CLASSES = ("bernoulli", "periodic", "threshold")
#: The classes whose games are solved (the strategy spaces of ``solve``): a threshold player's by Monte Carlo.
GAME_POLICY_CLASSES = ("bernoulli", "periodic", "threshold")
#: The open-loop classes (the strategy spaces of ``br`` and ``simulate``, whose costs are exact or simulated in time).
OPEN_LOOP_CLASSES = ("bernoulli", "periodic")
#: How a pair with a threshold player may be answered: the exact route where one exists, only it, or Monte Carlo.
ESTIMATE_METHODS = ("auto", "exact", "montecarlo")
#: Default paths and measured steps per path of the Monte Carlo of threshold policies (:mod:`model.montecarlo`).
MONTE_CARLO_PATHS = 1000
MONTE_CARLO_STEPS = 20_000
#: Largest t_p accepted: the unrolled graph has ~20 SX nodes per term and vech entry.
MAX_TRUNCATION = 20_000
