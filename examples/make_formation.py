"""Write ``formation_<n>.toml``: a seeded random formation game with n states.

A ring of n agents whose relative positions drift with a weak coupling
(``A = 0.3 (S − S') − 0.2 I`` with ``S`` the cyclic shift, plus a small seeded
random perturbation); the controller (player 1) acts on every other agent,
the disturbance (player 2) on every third; ``G`` is a seeded random noise
input.  The transmission costs are those of the paper's scalar example.

Run:  python examples/make_formation.py 30      # writes examples/formation_30.toml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from model import Game


def formation_game(n: int, seed: int = 0) -> Game:
    """The seeded formation game with ``n`` states (see the module docstring)."""
    rng = np.random.default_rng(seed)
    S = np.roll(np.eye(n), 1, axis=1)
    A = 0.3 * (S - S.T) - 0.2 * np.eye(n) + rng.normal(scale=0.05, size=(n, n))
    B1 = np.eye(n)[:, ::2]
    B2 = 0.5 * np.eye(n)[:, ::3]
    G = 4.0 * rng.normal(size=(n, n)) / np.sqrt(n)
    return Game(
        A=A,
        B1=B1,
        B2=B2,
        G=G,
        Q=np.eye(n),
        R1=np.eye(B1.shape[1]),
        R2=4.0 * np.eye(B2.shape[1]),
        lambda11=25.0,
        lambda12=17.0,
        lambda21=25.0,
        lambda22=15.0,
        h=0.01,
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description="Write examples/formation_<n>.toml, the seeded ring of n agents."
    )
    parser.add_argument("n", nargs="?", type=int, default=30, help="number of agents (states), default 30")
    parser.add_argument(
        "--out", type=Path, default=None, help="file to write (default examples/formation_<n>.toml)"
    )
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error(f"n must be a positive integer, got {args.n}")
    path = args.out or Path(__file__).resolve().parent / f"formation_{args.n}.toml"
    try:
        path.write_text(formation_game(args.n).to_toml())
    except OSError as exc:
        parser.error(f"cannot write {path}: {exc.strerror}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
