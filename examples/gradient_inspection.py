"""Gradient inspection on the paper's scalar example.

Four things are shown:

1. the derivatives of both costs at one point from five independent sources
   (CasADi AD on the exact Σ∞ graph and on the structured backend, AD on the
   truncated series, the Sylvester-type fixed-point equations solved in
   numpy, finite differences)
   and how far apart they are;
2. why the transmission term of ∂J1/∂p carries a minus sign.  Player 1's
   cost contains ``+c λ11 (1 − p)``: each step it transmits with probability
   ``1 − p`` and pays ``λ11``.  Differentiating in ``p`` gives ``−c λ11``.
   The paper's Algorithm 1 uses ``+λ11`` instead, which is the derivative of
   a cost that *rewards* transmissions; with it, player 1's gradient descent
   is pushed towards always transmitting;
3. what each sign does to player 1's projected gradient descent against a
   fixed ``q``, with the paper's step ``η = 1e-4`` and stopping rule
   ``|p − p_new| ≤ κ = 1e-4``;
4. the first-order conditions ``∂J1/∂p = 0``, ``∂J2/∂q = 0`` at the exact
   equilibrium (from :func:`nash.solve`), checked with every source.

Run with ``python examples/gradient_inspection.py [--json FILE]``; ``--json FILE``
also writes the derivatives and the descents as a stamped data record
(machine and date), the one the documentation's "Gradients and code
generation" page renders (``docs/data/gradient_inspection.json``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scipy.optimize import minimize_scalar

from model import admissible_intervals, cost_model, discretize, load_game, spectral_radius
from nash import solve
from nash.best_response import projected_gradient
from nash.gradient import inspect_gradients

HERE = Path(__file__).resolve().parent
POINT = (0.3, 0.6)
Q_FIXED = 0.5
ETA = 1e-4
KAPPA = 1e-4
STARTS = (0.15, 0.75)
MAX_STEPS = 100_000


def projected_descent(gradient, p0: float, q: float, em) -> tuple[float, int, str]:
    """Paper's Algorithm 1 for player 1 (:func:`nash.best_response.projected_gradient`) with ``gradient``."""
    p, steps, status = projected_gradient(gradient, p0, ETA, KAPPA, MAX_STEPS)
    if spectral_radius(em, p, q) >= 1.0:
        return p, steps, f"stopped outside the admissible set at p = {p:.6f}: its cost means nothing"
    return (
        p,
        steps,
        {"converged": "converged (|p - p_new| <= kappa)", "max_iter": "step limit reached"}.get(
            status, status
        ),
    )


def write_json(path: str, report, descents: list[dict]) -> None:
    """The five sources' derivatives and the descents as a stamped record (``benchmarks/stamp.py``)."""
    sys.path.insert(0, str(HERE.parent))
    from benchmarks.stamp import data_table, write_record

    sources = [[d.label, *(f"{v:.12g}" for v in d.gradient)] for d in report.sources.values()]
    sources += [[name, "not run", why, "", ""] for name, why in report.not_run.items()]
    tables = {
        "sources": data_table(
            ("source", "dJ1/dp", "dJ1/dq", "dJ2/dp", "dJ2/dq"),
            sources,
            f"The derivatives of both costs of the scalar example at (p, q) = {POINT}, "
            f"from every source; largest discrepancy {report.max_discrepancy:.1e} (gradients), "
            f"{report.max_hessian_discrepancy:.1e} (Hessians).",
        ),
        "descent": data_table(
            ("sign of the transmission term", "start p", "end p", "J1 at the end", "steps", "stopped"),
            [
                [d["sign"], f"{d['start']:g}", f"{d['p']:.6f}", f"{d['J1']:.6f}", d["steps"], d["status"]]
                for d in descents
            ],
            f"Player 1's projected gradient descent against q = {Q_FIXED} with the paper's "
            f"eta = {ETA:g}, kappa = {KAPPA:g}, with either sign of the transmission term.",
        ),
    }
    write_record(
        path,
        command="python examples/gradient_inspection.py",
        tables=tables,
        results={"report": report.to_dict(), "descents": descents},
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--json", default=None, metavar="FILE", help="also write the results as a stamped data record"
    )
    args = ap.parse_args([] if argv is None else argv)
    game = load_game(HERE / "scalar.toml")
    em = discretize(game)
    c = game.cost_scale
    cm = cost_model(game)  # exact backend

    # 1. Five sources at one point.
    report = inspect_gradients(game, *POINT)
    print(f"Scalar example at (p, q) = {POINT}, rho = {report.rho:.6f}")
    print(report.format())
    print(
        f"\nAll five sources agree to {report.max_discrepancy:.1e} (gradients) and "
        f"{report.max_hessian_discrepancy:.1e} (Hessians); the finite differences set that level."
    )

    # 2. The sign of the transmission term.
    s = report["sylvester"]
    trace_part = s.dJ1_dp + c * game.lambda11
    print("\nSign of the transmission term in dJ1/dp:")
    print(f"  tr(Lambda~ Sigma_p)                 = {trace_part:.6f}")
    print(f"  dJ1/dp = tr(Lambda~ Sigma_p) - c*l11 = {s.dJ1_dp:.6f}   (derivative of J1 itself)")
    print(f"  paper's Algorithm 1: ... + c*l11     = {trace_part + c * game.lambda11:.6f}")
    fd = report["fd"].dJ1_dp
    print(f"  finite differences of J1             = {fd:.6f}   -> the minus sign is the right one")

    # 3. Player 1's projected gradient descent against q fixed, both signs.
    q = Q_FIXED

    def correct(p: float) -> float:
        return float(cm.grad_J1(p, q, cm.theta)[0])

    def paper(p: float) -> float:
        return correct(p) + 2.0 * c * game.lambda11

    lo, hi = admissible_intervals(em, 1, q)[0]
    exact_br = minimize_scalar(
        lambda p: float(cm.J1(p, q, cm.theta)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    )
    print(f"\nPlayer 1's best response to q = {q} (eta = {ETA:g}, kappa = {KAPPA:g}):")
    print(f"  exact minimiser of J1(., q): p = {exact_br.x:.6f}, J1 = {exact_br.fun:.6f}")
    print("  With eta = kappa the rule stops once |dJ1/dp| <= 1, so the correct descent")
    print(
        f"  lands within about 1/(d2J1/dp2) = {1.0 / float(cm.hess_J1(exact_br.x, q, cm.theta)[0, 0]):.3f} of it."
    )
    worst, descents = {}, []
    for name, grad in (("correct sign (-c*l11)", correct), ("paper's sign (+c*l11)", paper)):
        for p0 in STARTS:
            p_end, steps, status = projected_descent(grad, p0, q, em)
            J1_end = float(cm.J1(p_end, q, cm.theta))
            worst[name] = max(worst.get(name, -float("inf")), J1_end)
            descents.append(
                {"sign": name, "start": p0, "p": p_end, "J1": J1_end, "steps": steps, "status": status}
            )
            print(
                f"  {name}, start p = {p0}: p = {p_end:.6f}, J1 = {J1_end:.6f} after {steps} steps, {status}"
            )
    excess = worst["paper's sign (+c*l11)"] - exact_br.fun
    print(f"  The paper's sign drives p to 0 (transmit at every step): J1 ends {excess:.4f} above the")
    print("  best response, whereas the correct sign stops close to it (as close as eta = kappa allows).")

    # 4. First-order conditions at the exact equilibrium.
    result = solve(game)
    print(f"\nEquilibria (nash.solve, {result.method}): {len(result.equilibria)} found")
    for eq in result.equilibria:
        r = inspect_gradients(game, eq.p, eq.q)
        print(
            f"  p* = {eq.p:.6f}, q* = {eq.q:.6f}, J1 = {eq.J1:.6f}, J2 = {eq.J2:.6f}, "
            f"certified = {eq.certified}"
        )
        for name in ("ad", "truncated", "sylvester", "fd"):
            d = r[name]
            print(f"    {d.label:<32} dJ1/dp = {d.dJ1_dp: .2e}   dJ2/dq = {d.dJ2_dq: .2e}")
        H = r["ad"].hess_J1
        print(
            f"    second order: d2J1/dp2 = {H[0, 0]:.4f} > 0 (player 1 minimises), "
            f"d2J2/dq2 = {r['ad'].hess_J2[1, 1]:.4f} < 0 (player 2 maximises)"
        )
    print("  The paper prints p* = 0.4013, q* = 0.4934 from Algorithm 1 (t_p = 400); with eta = kappa")
    print("  those digits depend on the start.  An interior p* is what the correct sign gives; the")
    print("  paper's written sign would have sent player 1 to p = 0, as shown above.")
    if args.json:
        write_json(args.json, report, descents)


if __name__ == "__main__":
    main(sys.argv[1:])
