"""ccgame: Nash equilibria of communication–control co-design games, on CasADi and IPOPT.

The package's face: every public name of :mod:`model` (the game, its
controllers, error model and costs) and of :mod:`nash` (equilibria, best
responses, certificates and their uses) under one roof, and the version::

    import ccgame

    game = ccgame.load_game("examples/scalar.toml")
    print(ccgame.solve(game).format())

``model`` and ``nash`` stay the packages the code lives in; names are
imported from them on first use (:mod:`model.lazy`), so ``import ccgame``
loads neither CasADi nor NumPy.  ``python -m ccgame`` runs the command line.
"""

from typing import TYPE_CHECKING

import model
import nash
from model.lazy import attach
from model.version import __version__

__all__ = ["__version__"]
__all__ += model.__all__
__all__ += nash.__all__

__getattr__, __dir__ = attach(__name__, {"model": model.__all__, "nash": nash.__all__})

if TYPE_CHECKING:
    from model import *
    from nash import *
