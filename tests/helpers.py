"""Plain helpers shared by the test modules (``from tests.helpers import ...``).

Fixtures live in ``tests/conftest.py``; this module holds what tests call
directly: paths, game constructors, and the in-process CLI runner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model import Game, GameError, saddle_point

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SCALAR = str(EXAMPLES / "scalar.toml")
PURSUIT_EVASION = str(EXAMPLES / "pursuit_evasion.toml")


def scalar_kwargs(**changes):
    """The paper's scalar example as ``Game`` keyword arguments, with ``changes`` applied."""
    base = {
        "A": 1.5,
        "B1": 1.0,
        "B2": 0.5,
        "G": 4.0,
        "Q": 4.0,
        "R1": 1.0,
        "R2": 0.5,
        "lambda11": 25.0,
        "lambda12": 17.0,
        "lambda21": 25.0,
        "lambda22": 15.0,
        "h": 0.01,
    }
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
        game = Game(
            A=A,
            B1=B1,
            B2=B2,
            G=G,
            Q=Q,
            R1=R1,
            R2=R2,
            lambda11=lam[0],
            lambda12=lam[1] - 15,
            lambda21=lam[2] - 15,
            lambda22=lam[3],
            h=0.01,
        )
        try:
            saddle_point(game)
        except GameError:
            continue
        return game


def write_game(tmp_path: Path, game: Game, name: str = "game.toml") -> str:
    """Write ``game`` as TOML under ``tmp_path``; return the path as a string (for the CLI)."""
    path = tmp_path / name
    path.write_text(game.to_toml())
    return str(path)


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """``nash.cli.main(argv)`` in-process: ``(exit status, stdout, stderr)``."""
    from nash.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    """The single line of an input error on stderr (fails if there are more, or a traceback)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


#: A two-state game (found by a random search) whose admissible p against q = 1 has a
#: second, narrow component [0.9999973, 1]: Sigma_inf at (1, 1) (rho = 0.998) is well
#: conditioned for a dense solve, and a hard case for a symbolic one.
NEAR_ONE_GAME = {
    "A": [[-1.3303128881133006, 0.5696241105734654], [-0.6269902114661764, -0.010753952412597296]],
    "B1": [[1.3029505506087475], [-1.0882991951291932]],
    "B2": [[1.9361125005641047, -0.45636126143687866], [-0.9057639672462334, 1.3971583326361279]],
    "G": [[-0.9577163776941331, 0.4305816853921289], [-1.4980772058156278, 0.6489451034504877]],
    "Q": 1.0184350535787954 * np.eye(2),
    "R1": 1.4735612380736545,
    "R2": 2.929062644152143 * np.eye(2),
    "lambda11": 27.36823450909174,
    "lambda12": 0.0,
    "lambda21": 0.0,
    "lambda22": 24.194298182289323,
    "h": 0.01,
    "cost_per": "time",
}


def formation_game(n: int) -> Game:
    """The seeded formation game of ``examples/make_formation.py`` (a script, not a module of the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_formation", EXAMPLES / "make_formation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.formation_game(n)
