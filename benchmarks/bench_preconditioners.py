"""GMRES iterations of the structured Σ∞ solve against ρ, per preconditioner, beside the fixed point.

Along the line q = 0.5, at the points where ρ(p, 0.5) = 0.5, 0.9, 0.99, 0.999, 0.9999
(located with the package's ρ), one solve of ``(I − L)Σ = M∘W`` to a relative residual of
1e-13: GMRES right-preconditioned block by block (the default, ``"auto"``) and by the Stein
operator ``S(X) = X − pq·ΦXΦ'`` (``"stein"``), and the plain regular-splitting fixed point
``Σ ← S⁻¹(M∘W + B(ΦΣΦ'))``.  Games: a random one (n = 4) and the formation game (n = 16).

Run:  python benchmarks/bench_preconditioners.py [--json FILE]    (about a minute)

The results go to ``docs/data/bench_preconditioners.json`` (``--json`` for
another file), a stamped record (``benchmarks/stamp.py``) the documentation renders.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "examples"))

from make_formation import formation_game

from benchmarks.stamp import DATA_DIR, data_table, write_record
from model import discretize, spectral_radius
from model.structured_stein import StructuredStein
from tests.helpers import random_game

LEVELS = (0.5, 0.9, 0.99, 0.999, 0.9999)
FIXED_POINT_MAXITER = 50_000


def row(name, game) -> list[str]:
    em = discretize(game)
    s = StructuredStein(em.Phi, em.W)
    cells = []
    for level in LEVELS:
        if not spectral_radius(em, 0.0, 0.5) < level < spectral_radius(em, 1.0, 0.5):
            cells.append("—")
            continue
        p = brentq(lambda x, r=level: spectral_radius(em, x, 0.5) - r, 0.0, 1.0, xtol=1e-14)
        C = s.mask(p, 0.5) * em.W
        _, auto = s.solve(p, 0.5, C)
        _, stein = s.solve(p, 0.5, C, preconditioner="stein")
        _, k = s.fixed_point(p, 0.5, C, rtol=1e-13, maxiter=FIXED_POINT_MAXITER)
        fp = f"> {FIXED_POINT_MAXITER}" if k >= FIXED_POINT_MAXITER else str(k)

        def show(info):
            return str(info.nit) if info.success else f"{info.nit} (residual {info.residual:.0e})"

        cells.append(f"{show(auto)} / {show(stein)} / {fp}")
    return [f"{name}: block / Stein / fixed point", *cells]


def main(argv: list[str] | None = None) -> list[list[str]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--json",
        type=Path,
        default=DATA_DIR / "bench_preconditioners.json",
        help="the stamped data record to write (default docs/data/bench_preconditioners.json)",
    )
    args = ap.parse_args(argv)
    columns = ["game", *(f"ρ = {v:g}" for v in LEVELS)]
    print("| " + " | ".join(columns) + " |")
    print("|---|" + "---|" * len(LEVELS))
    rows = []
    for name, game in (("random, n = 4", random_game(12, 4)), ("formation, n = 16", formation_game(16))):
        rows.append(row(name, game))
        print("| " + " | ".join(rows[-1]) + " |")
    write_record(
        args.json,
        command="python benchmarks/bench_preconditioners.py",
        tables={
            "iterations": data_table(
                columns,
                rows,
                "GMRES iterations of one structured Sigma solve "
                "to a relative residual of 1e-13 along q = 0.5, per "
                "preconditioner, beside the plain fixed point.",
            )
        },
        results=rows,
    )
    print(f"results written to {args.json}")
    return rows


if __name__ == "__main__":
    main()
