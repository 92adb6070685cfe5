"""Shared fixtures: the paper's games, a random three-state game, and the independent reference.

Plain helpers (paths, game constructors, the CLI runner) are in
:mod:`tests.helpers`; the independent numpy/scipy model is :mod:`tests.reference`.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile

import pytest

# The suite starts dozens of Python subprocesses (the command line, examples, import checks): let
# them and this process keep the package's bytecode, which an environment that sets
# PYTHONDONTWRITEBYTECODE would have each of them compile again.
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

from model import Game, load_game
from tests.helpers import EXAMPLES, random_game

# The suite never reads or writes the user's cache of built games: one fresh directory per run,
# made by the first test process (xdist's controller, whose environment the workers inherit) and
# shared by the workers and the subprocesses they start, removed at the end by its maker.  It
# starts empty, so the first build of a structure writes its entry and later builds (in the other
# worker, or after clear_caches()) read it: the suite's numbers come from both paths, and the
# writers racing for one entry are the concurrent case the cache is built for.
_SHARED = "CCGAME_TEST_CACHE_DIR"
if os.environ.get(_SHARED) and os.path.isdir(os.environ[_SHARED]):
    CACHE_DIR = os.environ[_SHARED]
else:
    CACHE_DIR = tempfile.mkdtemp(prefix="ccgame-test-cache-")
    os.environ[_SHARED] = CACHE_DIR
    atexit.register(shutil.rmtree, CACHE_DIR, True)
os.environ["CCGAME_CACHE_DIR"] = CACHE_DIR
os.environ.pop("CCGAME_NO_CACHE", None)


@pytest.fixture(scope="session")
def scalar_game() -> Game:
    return load_game(EXAMPLES / "scalar.toml")


@pytest.fixture(scope="session")
def pe_game() -> Game:
    return load_game(EXAMPLES / "pursuit_evasion.toml")


@pytest.fixture(scope="session")
def pe_text_game() -> Game:
    return load_game(EXAMPLES / "pursuit_evasion_text.toml")


@pytest.fixture(scope="session")
def n3_game() -> Game:
    """A random three-state game (seed 2) with interior points of D used by several modules."""
    return random_game(2, n=3)


@pytest.fixture(scope="session")
def games(scalar_game, pe_game, n3_game):
    """The games tests parametrise over, by name."""
    return {"scalar": scalar_game, "pe": pe_game, "n3": n3_game}
