"""Which scheduling class wins: the equilibrium of every class pair against the Bernoulli game's.

For each pair of classes (player 1's, player 2's) the equilibrium is solved by the route that
fits it — the paper's game by :func:`nash.solve`, a game with a periodic player by enumeration
(:func:`nash.schedules.solve_schedules`; its mixed equilibrium where there is no pure one, marked),
a game with a threshold player by best-response iteration on Monte Carlo costs
(:func:`nash.schedules.solve_thresholds`; an ε-equilibrium with its evidence) — and set beside the
Bernoulli equilibrium ``(J1_B, J2_B)``:

* the **communication bill** each player pays, ``c (λ11 r1 + λ12 r2)`` and ``c (λ21 r1 + λ22 r2)``,
  and their sum ``B = J1 − J2`` (:mod:`nash.analysis.efficiency`);
* **vs_bernoulli**: player 1 minimises ``J1``, player 2 maximises ``J2``, so a row *dominates* the
  Bernoulli equilibrium when ``J1 ≤ J1_B`` and ``J2 ≥ J2_B`` with one strict, and is *dominated* in
  the opposite case; a simulated row counts only beyond its 99 % intervals (:func:`versus_bernoulli`);
* the **gap to the Pareto frontier** of the Bernoulli game: the row's bill over the smallest bill of a
  pair of Bernoulli policies leaving neither player worse off than at the Bernoulli equilibrium
  (``overpayment``, the ratio :func:`~nash.analysis.efficiency` defines; the Bernoulli row's is its
  own), and ``frontier_gap``, the largest gain both players would get at once by moving from the
  row's costs to a pair of Bernoulli policies of the efficiency grids (> 0: Bernoulli policies still
  dominate the row; ≤ 0: none of the grid does).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from model import Game, cost_model
from model.errors import InadmissibleError, OptionError, PolicyError, ProblemSizeError

from ..names import DEFAULT_THRESHOLD_PATHS, DEFAULT_THRESHOLD_STEPS
from .results import PolicyComparison, PolicyRow

__all__ = [
    "CLASS_PAIRS",
    "PolicyComparison",
    "PolicyRow",
    "compare_policies",
    "frontier_gap",
    "versus_bernoulli",
]

#: The class pairs of the table, in its order (player 1's class first).
CLASS_PAIRS = (
    ("bernoulli", "bernoulli"),
    ("periodic", "periodic"),
    ("periodic", "bernoulli"),
    ("bernoulli", "periodic"),
    ("threshold", "threshold"),
    ("threshold", "bernoulli"),
    ("bernoulli", "threshold"),
    ("threshold", "periodic"),
    ("periodic", "threshold"),
)


def versus_bernoulli(
    J1: float,
    J2: float,
    J1_B: float,
    J2_B: float,
    J1_ci: tuple[float, float] | None = None,
    J2_ci: tuple[float, float] | None = None,
) -> str:
    """Whether ``(J1, J2)`` dominates the Bernoulli equilibrium's costs, is dominated by them, or neither.

    Player 1 minimises ``J1`` and player 2 maximises ``J2``.  With intervals, each comparison holds only
    beyond them: ``dominates`` needs ``J1_ci[1] ≤ J1_B`` and ``J2_ci[0] ≥ J2_B`` with one strict.

    Parameters
    ----------
    J1, J2 : float
        The row's costs.
    J1_B, J2_B : float
        The Bernoulli equilibrium's.
    J1_ci, J2_ci : (float, float), optional
        The row's 99 % intervals (default: the point itself, an exact row).

    Returns
    -------
    str
        ``"dominates"``, ``"dominated"`` or ``"neither"``.

    Examples
    --------
    >>> versus_bernoulli(120.0, 100.0, 141.0, 95.0)
    'dominates'
    >>> versus_bernoulli(140.0, 96.0, 141.0, 95.0, (139.0, 141.5), (95.5, 96.5))
    'neither'
    """
    if not (math.isfinite(J1) and math.isfinite(J2)):
        return "neither"
    lo1, hi1 = J1_ci if J1_ci is not None else (J1, J1)
    lo2, hi2 = J2_ci if J2_ci is not None else (J2, J2)
    if hi1 <= J1_B and lo2 >= J2_B and (hi1 < J1_B or lo2 > J2_B):
        return "dominates"
    if lo1 >= J1_B and hi2 <= J2_B and (lo1 > J1_B or hi2 < J2_B):
        return "dominated"
    return "neither"


def frontier_gap(J1: float, J2: float, grids: list[Any]) -> float:
    """The largest gain both players get at once by moving from ``(J1, J2)`` to a grid's pair of Bernoulli policies.

    Parameters
    ----------
    J1, J2 : float
    grids : list of CostGrid
        Admissible points of the Bernoulli game with their costs (:class:`~nash.analysis.CostGrid`).

    Returns
    -------
    float
        ``max over the grids of min(J1 − J1(p, q), J2(p, q) − J2)``: > 0 when some grid point dominates
        the row; NaN without admissible points.

    Examples
    --------
    >>> import numpy as np
    >>> from nash.analysis import CostGrid
    >>> g = CostGrid(np.array([0.0]), np.array([0.0, 1.0]), np.array([[10.0, 12.0]]), np.array([[5.0, 9.0]]),
    ...              np.zeros((1, 2)), np.ones((1, 2), dtype=bool))
    >>> frontier_gap(13.0, 6.0, [g])
    1.0
    """
    best = -math.inf
    for g in grids:
        if g is None:
            continue
        ok = g.admissible & np.isfinite(g.J1) & np.isfinite(g.J2)
        if np.any(ok):
            best = max(best, float(np.max(np.minimum(J1 - g.J1[ok], g.J2[ok] - J2))))
    return best if math.isfinite(best) else math.nan


def _bills(cm, r1: float, r2: float) -> tuple[float, float]:
    lam11, lam12, lam21, lam22, c = (float(v) for v in cm.theta)
    return c * (lam11 * r1 + lam12 * r2), c * (lam21 * r1 + lam22 * r2)


def _mixed_policy(cls: str, support) -> dict[str, Any]:
    return {
        "kind": "mixed",
        "class": cls,
        "support": [{"policy": p.to_dict(), "weight": w} for p, w in support],
    }


def _schedule_row(cm, classes, res) -> dict[str, Any]:
    eqs = [e for e in res.equilibria if e.certified]
    if eqs:
        e = eqs[0]
        return {
            "policy1": e.policy1.to_dict(),
            "policy2": e.policy2.to_dict(),
            "J1": e.J1,
            "J2": e.J2,
            "rate1": e.rate1,
            "rate2": e.rate2,
            "solution": "exact",
            "exact": True,
            "certified": True,
            "evidence": {"gains": list(e.gains), "tolerance": list(e.tolerance), "scope": e.scope},
        }
    if res.mixed is not None:
        m = res.mixed
        r1 = sum(w * p.rate for p, w in m.player1)
        r2 = sum(w * p.rate for p, w in m.player2)
        return {
            "policy1": _mixed_policy(classes[0], m.player1),
            "policy2": _mixed_policy(classes[1], m.player2),
            "J1": m.J1,
            "J2": m.J2,
            "rate1": r1,
            "rate2": r2,
            "solution": "mixed",
            "exact": True,
            "certified": False,
            "evidence": {"gap": m.gap, "strategies": list(m.strategies)},
            "message": "no pure equilibrium: the finite game's mixed equilibrium, expected costs and rates",
        }
    return {"message": res.message}


def _threshold_row(res) -> dict[str, Any]:
    e = res.equilibria[0]
    return {
        "policy1": e.policy1.to_dict(),
        "policy2": e.policy2.to_dict(),
        "J1": e.J1,
        "J2": e.J2,
        "J1_ci": e.J1_ci,
        "J2_ci": e.J2_ci,
        "rate1": e.rate1,
        "rate2": e.rate2,
        "solution": "simulated",
        "exact": False,
        "certified": e.certified,
        "evidence": {
            "epsilon": list(e.epsilon),
            "gains": list(e.gains),
            "gains_ci": [list(c) for c in e.gains_ci],
            "paths": e.paths,
            "steps": e.steps,
            "seed": e.seed,
            "check_seed": e.check_seed,
            "converged": res.converged,
        },
        "message": "" if e.certified else res.message,
    }


def compare_policies(
    game: Game,
    *,
    paths: int = DEFAULT_THRESHOLD_PATHS,
    steps: int = DEFAULT_THRESHOLD_STEPS,
    seed: int = 0,
    pairs: Any = CLASS_PAIRS,
    executor: Any = None,
    progress: bool | None = None,
) -> PolicyComparison:
    """Every class pair's equilibrium, its bill, and how it stands against the Bernoulli game's (module docstring).

    Parameters
    ----------
    game : Game
    paths, steps, seed : int
        The Monte Carlo of the threshold rows (:func:`nash.schedules.solve_thresholds`).
    pairs : sequence of (str, str)
        The class pairs (default :data:`CLASS_PAIRS`; the Bernoulli pair is always computed first).
    executor, progress
        Where the Monte Carlo blocks run, and a progress bar.

    Returns
    -------
    PolicyComparison

    Raises
    ------
    PolicyError
        An unknown class pair, or a game whose Bernoulli game has no certified equilibrium.
    OptionError
        Bad Monte Carlo sizes or seed.
    """
    from model.names import POLICY_CLASSES
    from model.validation import check_int

    from ..equilibrium import solve
    from ..schedules import solve_schedules, solve_thresholds
    from .efficiency import efficiency

    t0 = time.perf_counter()
    paths, steps, seed = check_int("paths", paths), check_int("steps", steps), check_int("seed", seed, 0)
    pairs = [tuple(p) for p in pairs]
    for p in pairs:
        if len(p) != 2 or any(c not in POLICY_CLASSES for c in p):
            raise PolicyError(f"each class pair must be two of {list(POLICY_CLASSES)}, got {p!r}")
    if ("bernoulli", "bernoulli") not in pairs:
        pairs.insert(0, ("bernoulli", "bernoulli"))
    cm = cost_model(game)
    times: dict[str, float] = {}
    tb = time.perf_counter()
    eqs = [e for e in solve(game).equilibria if e.certified]
    if not eqs:
        raise PolicyError("the Bernoulli game has no certified equilibrium to compare the classes with")
    eb = eqs[0]
    eff = efficiency(game, eb, frontier_points=0)
    times["bernoulli/bernoulli"] = time.perf_counter() - tb
    grids = [eff.grid_costs, eff.zoom_costs]
    bern = {"p": eb.p, "q": eb.q, "J1": eb.J1, "J2": eb.J2, "bill": eff.bill}
    rows = []
    for classes in pairs:
        tr = time.perf_counter()
        if classes == ("bernoulli", "bernoulli"):
            d: dict[str, Any] = {
                "policy1": {"kind": "bernoulli", "p": eb.p},
                "policy2": {"kind": "bernoulli", "p": eb.q},
                "J1": eb.J1,
                "J2": eb.J2,
                "rate1": 1.0 - eb.p,
                "rate2": 1.0 - eb.q,
                "solution": "exact",
                "exact": True,
                "certified": True,
                "evidence": {
                    "gains": [float(g) for g in eb.certificate.deviation_gain],
                    "tolerance": [float(t) for t in eb.certificate.tolerance],
                },
            }
        else:
            try:
                if "threshold" in classes:
                    res = solve_thresholds(
                        game,
                        classes,
                        paths=paths,
                        steps=steps,
                        seed=seed,
                        executor=executor,
                        progress=progress,
                    )
                    d = _threshold_row(res)
                else:
                    d = _schedule_row(cm, classes, solve_schedules(game, classes))
            except ProblemSizeError:
                raise  # the command's time limit (model.pace): the whole analysis is refused
            except (PolicyError, InadmissibleError, OptionError) as exc:
                d = {"message": f"no equilibrium: {exc}"}
        times[f"{classes[0]}/{classes[1]}"] = times.get(f"{classes[0]}/{classes[1]}", 0.0) + (
            time.perf_counter() - tr
        )
        rows.append(_row(cm, classes, d, bern, eff.min_bill, grids))
    return PolicyComparison(
        rows=tuple(rows),
        bernoulli=bern,
        min_bill=eff.min_bill,
        paths=paths,
        steps=steps,
        seed=seed,
        wall_time_s=time.perf_counter() - t0,
        times=times,
    )


def _row(cm, classes, d: dict[str, Any], bern, min_bill: float, grids) -> PolicyRow:
    nan = math.nan
    J1, J2 = float(d.get("J1", nan)), float(d.get("J2", nan))
    r1, r2 = float(d.get("rate1", nan)), float(d.get("rate2", nan))
    J1_ci = tuple(float(v) for v in d.get("J1_ci", (J1, J1)))
    J2_ci = tuple(float(v) for v in d.get("J2_ci", (J2, J2)))
    bill = _bills(cm, r1, r2)
    total = bill[0] + bill[1]
    has = math.isfinite(J1) and math.isfinite(J2)
    return PolicyRow(
        classes=classes,
        policy1=d.get("policy1"),
        policy2=d.get("policy2"),
        J1=J1,
        J2=J2,
        J1_ci=J1_ci,  # type: ignore[arg-type]
        J2_ci=J2_ci,  # type: ignore[arg-type]
        rate1=r1,
        rate2=r2,
        bill=bill,
        total_bill=total,
        solution=d.get("solution", "none"),
        exact=bool(d.get("exact", False)),
        certified=bool(d.get("certified", False)),
        vs_bernoulli=versus_bernoulli(J1, J2, bern["J1"], bern["J2"], J1_ci, J2_ci),  # type: ignore[arg-type]
        overpayment=total / min_bill if has and min_bill > 0 else nan,
        frontier_gap=frontier_gap(J1, J2, grids) if has else nan,
        evidence=d.get("evidence", {}),
        message=d.get("message", ""),
    )
