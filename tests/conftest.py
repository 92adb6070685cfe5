"""Shared fixtures: the paper's games and a generator of random well-posed games."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from model import Game, GameError, load_game, saddle_point

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def scalar_game() -> Game:
    return load_game(EXAMPLES / "scalar.toml")


@pytest.fixture(scope="session")
def pe_game() -> Game:
    return load_game(EXAMPLES / "pursuit_evasion.toml")


@pytest.fixture(scope="session")
def pe_text_game() -> Game:
    return load_game(EXAMPLES / "pursuit_evasion_text.toml")


def scalar_kwargs(**changes):
    base = {"A": 1.5, "B1": 1.0, "B2": 0.5, "G": 4.0, "Q": 4.0, "R1": 1.0, "R2": 0.5,
                "lambda11": 25.0, "lambda12": 17.0, "lambda21": 25.0, "lambda22": 15.0, "h": 0.01}
    base.update(changes)
    return base


def random_game(seed: int, n: int | None = None) -> Game:
    """A random game with a saddle point (n <= 3), rejecting ill-posed draws."""
    rng = np.random.default_rng(seed)
    while True:
        dim = n or int(rng.integers(1, 4))
        A = rng.normal(scale=0.8, size=(dim, dim))
        B1 = rng.normal(size=(dim, int(rng.integers(1, dim + 1))))
        B2 = rng.normal(scale=0.4, size=(dim, int(rng.integers(1, dim + 1))))
        G = rng.normal(size=(dim, dim))
        Lq = rng.normal(size=(dim, dim))
        Q = Lq @ Lq.T + 0.5 * np.eye(dim)
        R1 = np.diag(rng.uniform(0.5, 2.0, B1.shape[1]))
        R2 = np.diag(rng.uniform(1.0, 3.0, B2.shape[1]))
        lam = rng.uniform(5.0, 30.0, 4)
        game = Game(A=A, B1=B1, B2=B2, G=G, Q=Q, R1=R1, R2=R2,
                    lambda11=lam[0], lambda12=lam[1] - 15, lambda21=lam[2] - 15, lambda22=lam[3], h=0.01)
        try:
            saddle_point(game)
        except GameError:
            continue
        return game
