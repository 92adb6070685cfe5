"""Reproduce the equilibria printed in the paper, and say where and why they differ.

For each of the paper's examples (the scalar game, and pursuit–evasion with
``G = 4·I₂`` in the two readings of the evader's transmission cost) this script
prints

* the values printed in the paper,
* the paper's own algorithm (Algorithm 3 with Algorithm 1 best responses on the
  truncated series, ``t_p = 400``, ``η = ε = κ = 1e-4``) over 10 random starts:
  minimum, median and maximum of its end points,
* the exact equilibrium (stacked-KKT complementarity solve on the exact Σ∞,
  certified by global deviation searches),
* the differences, with their reasons.

Run:  python examples/reproduce_paper.py [--starts 10] [--seed 0] [--markdown] [--json FILE]

``--markdown`` prints only the table, as Markdown.

``--json FILE`` also writes the table and the raw numbers as a stamped data
record (machine and date), the one the documentation's "Reproducing the
paper" page renders (``docs/data/reproduce_paper.json``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from model import admissible_intervals, cost_model, discretize, load_game, truncation_bound
from nash import solve

HERE = Path(__file__).resolve().parent

#: (label, file, discretisation, printed p*, printed q*, note on the assumption)
CASES = [
    ("scalar", "scalar.toml", "exact", 0.4013, 0.4934, "all data given in the paper"),
    (
        "scalar, Euler",
        "scalar.toml",
        "euler",
        0.4013,
        0.4934,
        "the paper mentions an Euler approximation; Phi = I + h A_bar, W = h G_bar G_bar', Lambda~ = Lambda",
    ),
    (
        "pursuit-evasion",
        "pursuit_evasion.toml",
        "exact",
        0.8289,
        0.8785,
        "G = 4 I assumed (never given); lambda22 = 15 as in the scalar example",
    ),
    (
        "pursuit-evasion, Euler",
        "pursuit_evasion.toml",
        "euler",
        0.8289,
        0.8785,
        "as above, Euler discretisation",
    ),
    (
        "pursuit-evasion (text)",
        "pursuit_evasion_text.toml",
        "exact",
        0.8289,
        0.8785,
        "G = 4 I assumed; lambda21 = 15, lambda22 = 25 as the paper's text reads",
    ),
]


def largest_admissible_p(model, q: float) -> float:
    """The largest ``p`` with ``ρ(p, q) < 1`` (the edge of ``D`` against ``q``; NaN when none is)."""
    intervals = admissible_intervals(model, 1, q)
    return intervals[-1][1] if intervals else float("nan")


#: Where the paper's truncation bound is compared with the true error: (p, q) and t_p.
TAIL_POINT = (0.4, 0.5)
TAIL_TRUNCATION = 25


def tail_check(game, model) -> dict:
    """The true error of the truncated series at :data:`TAIL_POINT`, beside the paper's bound and ours."""
    p, q = TAIL_POINT
    exact = np.asarray(cost_model(game, "exact").evaluate(p, q).Sigma)
    truncated = np.asarray(cost_model(game, "truncated", TAIL_TRUNCATION).evaluate(p, q).Sigma)
    return {
        "p": p,
        "q": q,
        "truncation": TAIL_TRUNCATION,
        "error": float(np.linalg.norm(exact - truncated)),
        "paper_bound": truncation_bound(model, p, q, TAIL_TRUNCATION, kind="paper"),
        "rigorous_bound": truncation_bound(model, p, q, TAIL_TRUNCATION),
    }


def reproduce(starts: int = 10, seed: int = 0) -> list[dict]:
    """Run both algorithms on every case; return one record per case."""
    rows = []
    for label, fname, disc, p_print, q_print, note in CASES:
        game = load_game(HERE / fname).replace(discretization=disc)
        model = discretize(game)
        exact = solve(game, "mcp")
        paper = solve(game, "pgd", starts=starts, seed=seed)
        ends = np.array([[r.p, r.q] for r in paper.runs if r.success]).reshape(-1, 2)
        if not len(ends):  # no run converged: keep the row, with NaN spread
            ends = np.full((1, 2), np.nan)
        e = exact.equilibria[0] if exact.equilibria else None
        bound = truncation_bound(model, e.p, e.q, 400) if e else np.nan
        rows.append(
            {
                "case": label,
                "note": note,
                "printed": (p_print, q_print),
                "pgd_min": ends.min(axis=0),
                "pgd_median": np.median(ends, axis=0),
                "pgd_max": ends.max(axis=0),
                "pgd_converged": f"{len(ends)}/{len(paper.runs)}",
                "pgd_time_s": paper.solve_time_s,
                "exact": (e.p, e.q) if e else (np.nan, np.nan),
                "certified": bool(e and e.certified),
                "exact_J": (e.J1, e.J2) if e else (np.nan, np.nan),
                "n_equilibria": len(exact.equilibria),
                "exact_time_s": exact.solve_time_s + exact.certify_time_s,
                "bound_400": bound,
                "admissible_p_max": (largest_admissible_p(model, 0.0), largest_admissible_p(model, 1.0)),
                "tail_check": tail_check(game, model),
                "printed_inside_pgd_spread": bool(
                    ends[:, 0].min() - 5e-4 <= p_print <= ends[:, 0].max() + 5e-4
                    and ends[:, 1].min() - 5e-4 <= q_print <= ends[:, 1].max() + 5e-4
                ),
            }
        )
    return rows


COLUMNS = (
    "example",
    "printed (p*, q*)",
    "paper's algorithm: p* min / median / max",
    "q* min / median / max",
    "exact certified (p*, q*)",
    "exact − printed",
)


def table_rows(rows: list[dict]) -> list[list[str]]:
    """The cells of the comparison table, one list per case (see :data:`COLUMNS`)."""
    out = []
    for r in rows:
        pp, qp = r["printed"]
        pe, qe = r["exact"]
        out.append(
            [
                r["case"],
                f"({pp:.4f}, {qp:.4f})",
                f"{r['pgd_min'][0]:.4f} / {r['pgd_median'][0]:.4f} / {r['pgd_max'][0]:.4f}",
                f"{r['pgd_min'][1]:.4f} / {r['pgd_median'][1]:.4f} / {r['pgd_max'][1]:.4f}",
                f"({pe:.6f}, {qe:.6f}){'' if r['certified'] else ' NOT certified'}",
                f"({pe - pp:+.4f}, {qe - qp:+.4f})",
            ]
        )
    return out


def markdown(rows: list[dict]) -> str:
    """The comparison table as Markdown."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cells) + " |" for cells in table_rows(rows)]
    return "\n".join(lines)


def text_table(rows: list[dict]) -> str:
    """The comparison table as text columns, one line per case."""
    cells = [list(COLUMNS), *table_rows(rows)]
    widths = [max(len(row[k]) for row in cells) for k in range(len(COLUMNS))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def write_json(path: str, rows: list[dict], starts: int, seed: int) -> None:
    """The table and the raw rows as a stamped record (``benchmarks/stamp.py``)."""
    sys.path.insert(0, str(HERE.parent))
    from benchmarks.stamp import data_table, write_record

    caption = (
        f"The paper's printed equilibria, its algorithm over {starts} seeded random starts (seed {seed}), "
        "and the exact certified equilibrium."
    )
    write_record(
        path,
        command=f"python examples/reproduce_paper.py --starts {starts} --seed {seed}",
        tables={"paper": data_table(COLUMNS, table_rows(rows), caption)},
        results=rows,
    )


#: Why the numbers differ; ``{exact}`` and ``{euler}`` are the scalar game's exact equilibria
#: with the exact and the Euler discretisation, filled in from the run.
REASONS = """\
Why the numbers differ:
* The paper's Algorithm 1 uses step eta = 1e-4 and stops when |p_new - p| <= kappa = 1e-4,
  i.e. as soon as |dJ/dp| <= 1; with costs of order 100 that leaves each best response
  O(1e-2) short of the minimiser, on the side the start came from. Its end points therefore
  scatter over a band of width ~0.02-0.04 that depends on the start; the printed digits are
  one draw from that band, not an equilibrium to four digits.
* The exact equilibrium solves both players' first-order conditions to ~1e-13 and is
  certified: no unilateral deviation (global 1-D search) gains more than 1e-9 relative.
* t_p = 400 is not a source of error: the rigorous truncation bound at the equilibrium is
  printed per case above and is negligible.
* The discretisation matters at the 1e-2 level: with the Euler approximation the paper
  mentions, the exact scalar equilibrium moves from {exact} to {euler},
  nearer the printed values, which suggests the paper used it. The package's default is the
  exact (Van Loan) discretisation; both are shown.
* Where the printed value lies outside the spread seen here, the start distribution may also
  play a part: the paper does not say how its 10 starts were drawn (here: uniform on the
  admissible part of the box), and each start biases Algorithm 1's stopping point.
* Pursuit-evasion: the paper never gives G; G = 4 I is an assumption, and the text's
  evader cost (lambda22 = 25) moves q* visibly compared with lambda22 = 15."""


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--markdown", action="store_true", help="print only the markdown table")
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write the table as a stamped data record"
    )
    args = ap.parse_args(argv)
    rows = reproduce(args.starts, args.seed)
    if args.json:
        write_json(args.json, rows, args.starts, args.seed)
    if args.markdown:
        print(markdown(rows))
        return rows
    print(text_table(rows))
    print()
    for r in rows:
        print(
            f"{r['case']}: {r['note']}; {r['n_equilibria']} equilibrium; exact J1 = {r['exact_J'][0]:.6f}, "
            f"J2 = {r['exact_J'][1]:.6f}; printed value inside the paper-algorithm spread: "
            f"{'yes' if r['printed_inside_pgd_spread'] else 'no'}; paper algorithm "
            f"{r['pgd_time_s']:.2f} s ({r['pgd_converged']} converged), exact {r['exact_time_s'] * 1e3:.1f} ms; "
            f"truncation bound at t_p = 400: {r['bound_400']:.1e}; at {TAIL_POINT} with t_p = {TAIL_TRUNCATION} "
            f"the truncated series is {r['tail_check']['error']:.4g} from the exact one, the paper's bound "
            f"{r['tail_check']['paper_bound']:.4g}, the rigorous bound {r['tail_check']['rigorous_bound']:.4g}"
        )
    print()
    scalar = {r["case"]: r["exact"] for r in rows}
    exact, euler = (f"({p:.4f}, {q:.4f})" for p, q in (scalar["scalar"], scalar["scalar, Euler"]))
    print(REASONS.format(exact=exact, euler=euler))
    return rows


if __name__ == "__main__":
    main()
