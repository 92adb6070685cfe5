"""What the equilibrium methods return, and the constants they share.

Result types live here, below the methods and the dispatcher that build
them, so that every method module imports them without a cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from model.formatting import backend_label

from ..certificate import Certificate

__all__ = [
    "DEDUP_TOL",
    "PGD_DEDUP_TOL",
    "Equilibrium",
    "Run",
    "SolveResult",
    "dedupe",
    "pareto_front",
]

#: Two candidates closer than this (max-norm in (p, q)) are the same equilibrium.
DEDUP_TOL = 1e-6
#: The same for the paper's approximate algorithm, whose end points stop short of the
#: equilibrium by an amount that depends on the start (:mod:`nash.equilibrium.pgd`).
PGD_DEDUP_TOL = 1e-3
#: Costs within this (relative to ``max(1, |J1|, |J2|)``) are equal when equilibria are compared.
PARETO_RTOL = 1e-9


@dataclass(frozen=True)
class Run:
    """One start of a method: where it began, where it ended, and how.

    Attributes
    ----------
    start : (float, float)
        The start point (NaN for a run that has none, the exhaustive grid).
    p, q : float
        The end point.
    success : bool
        Whether the end point was accepted (a KKT point inside ``D``, or the
        method's own convergence test for the approximate one).
    status : str
        The solver's status, e.g. IPOPT's ``return_status``.
    message : str
        What happened, in words.
    nit, nfev, ngev : int
        Iterations, cost evaluations and derivative evaluations.
    wall_time_s : float
        Wall time of the run.
    """

    start: tuple[float, float]
    p: float
    q: float
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    ngev: int
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "start": list(self.start),
            "p": self.p,
            "q": self.q,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "nit": self.nit,
            "nfev": self.nfev,
            "ngev": self.ngev,
            "wall_time_s": self.wall_time_s,
        }


@dataclass(frozen=True)
class Equilibrium:
    """One equilibrium (or, for ``pgd``, one end point) with its certificate.

    Attributes
    ----------
    p, q : float
        The point.
    J1, J2 : float
        The costs there.
    certificate : Certificate
        The evidence that it is an equilibrium (or why not).
    found_by : int
        How many runs ended at it.
    """

    p: float
    q: float
    J1: float
    J2: float
    certificate: Certificate
    found_by: int

    @property
    def certified(self) -> bool:
        """Whether its certificate holds."""
        return self.certificate.certified

    def to_dict(self) -> dict[str, Any]:
        """The point (also as its pair of Bernoulli policies and their rates), costs, the certificate's main
        numbers and the whole certificate.

        Returns
        -------
        dict
        """
        from model.policies import Bernoulli

        c = self.certificate
        return {
            "p": self.p,
            "q": self.q,
            # The pair as the games of other policy classes write theirs (nash.schedules).
            "policy1": {"kind": Bernoulli.kind, "p": self.p},
            "policy2": {"kind": Bernoulli.kind, "p": self.q},
            "rate1": 1.0 - self.p,
            "rate2": 1.0 - self.q,
            "J1": self.J1,
            "J2": self.J2,
            "certified": c.certified,
            "deviation_gain": list(c.deviation_gain),
            "kkt_residual": list(c.kkt_residual),
            "rho": c.rho,
            "truncation_bound": c.truncation_bound,
            "found_by": self.found_by,
            "certificate": c.to_dict(),
        }


@dataclass(frozen=True)
class SolveResult:
    """Every distinct equilibrium a method found, and how it went.

    Attributes
    ----------
    equilibria : tuple of Equilibrium
        Distinct, certified equilibria (``pgd``: distinct end points, each with
        its certificate, usually not certified).
    best : int or None
        Index of the equilibrium that Pareto-dominates all others (player 1
        prefers lower ``J1``, player 2 higher ``J2``), when one does.
    pareto : tuple of int
        Indices of the equilibria no other equilibrium dominates.
    success : bool
        At least one certified equilibrium (``pgd``: at least one run converged).
    message : str
        The outcome in one line.
    runs : tuple of Run
        Every start, including the failed ones.
    method, sigma : str
        The method and the concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    nit, nfev, ngev : int
        Totals over the runs (solver iterations, cost and derivative evaluations).
    setup_time_s, solve_time_s, certify_time_s, wall_time_s : float
        Building the graphs and solvers (zero once cached), the method itself
        (start points included), the certificates, and the total.
    options : dict
        The method's settings.
    rejected : tuple of Equilibrium
        KKT points the method converged to that failed certification, with
        their certificates (the reason is in ``certificate.reason``).
    screen_time_s : float
        The part of ``solve_time_s`` spent choosing start points.
    sigma_choice : str
        How the backend was chosen: ``"auto (n = 30)"`` or ``"requested"``.
    """

    equilibria: tuple[Equilibrium, ...]
    best: int | None
    pareto: tuple[int, ...]
    success: bool
    message: str
    runs: tuple[Run, ...]
    method: str
    sigma: str
    truncation: int | None
    nit: int
    nfev: int
    ngev: int
    setup_time_s: float
    solve_time_s: float
    certify_time_s: float
    wall_time_s: float
    options: dict[str, Any] = field(default_factory=dict)
    rejected: tuple[Equilibrium, ...] = ()
    screen_time_s: float = 0.0
    sigma_choice: str = "requested"

    def to_dict(self) -> dict[str, Any]:
        """Every field as JSON-ready values (equilibria, runs and rejected points by their ``to_dict``).

        Returns
        -------
        dict
        """
        return {
            "equilibria": [e.to_dict() for e in self.equilibria],
            "best": self.best,
            "pareto": list(self.pareto),
            "success": self.success,
            "message": self.message,
            "method": self.method,
            "sigma": self.sigma,
            "sigma_choice": self.sigma_choice,
            "truncation": self.truncation,
            "nit": self.nit,
            "nfev": self.nfev,
            "ngev": self.ngev,
            "setup_time_s": self.setup_time_s,
            "screen_time_s": self.screen_time_s,
            "solve_time_s": self.solve_time_s,
            "certify_time_s": self.certify_time_s,
            "wall_time_s": self.wall_time_s,
            "options": self.options,
            "runs": [r.to_dict() for r in self.runs],
            "rejected": [e.to_dict() for e in self.rejected],
        }

    @property
    def backend_label(self) -> str:
        """``"exact"`` or ``"truncated(t_p=400)"``."""
        return backend_label(self.sigma, self.truncation)

    def format(self, game_name: str | None = None) -> str:
        """The result as text: every equilibrium with its certificate, then the run statistics.

        Parameters
        ----------
        game_name : str, optional
            Shown in a first line with the method and backend.

        Returns
        -------
        str
        """
        lines = []
        if game_name is not None:
            lines.append(
                f"game: {game_name}   method: {self.method}   Sigma backend: {self.backend_label} "
                f"({self.sigma_choice})"
            )
        lines.append(self.message)
        for k, e in enumerate(self.equilibria):
            c = e.certificate
            tag = "CERTIFIED" if c.certified else "not certified"
            if c.certified and self.truncation is not None:
                tag += f" (for the t_p = {self.truncation} costs)"
            mark = (
                "  <- best (Pareto-dominates the others)"
                if self.best == k and len(self.equilibria) > 1 and c.certified
                else ""
            )
            lines.append(
                f"  [{k}] p* = {e.p:.10f}  q* = {e.q:.10f}   J1 = {e.J1:.10g}  J2 = {e.J2:.10g}   {tag}{mark}"
            )
            # Gains of -1e-14 are rounding; to_dict keeps the raw values.
            lines.append(
                f"      deviation gains: player 1 {max(c.deviation_gain[0], 0.0):.3g}, "
                f"player 2 {max(c.deviation_gain[1], 0.0):.3g}"
                f"   KKT residual: {max(c.kkt_residual):.2g}   rho = {c.rho:.6g}"
            )
            if c.truncation_bound is not None:
                lines.append(
                    f"      truncation bound ||Sigma_inf - Sigma^(t_p)||_F <= {c.truncation_bound:.3e}"
                )
            if not c.certified:
                lines.append(f"      why not certified: {c.reason}")
            elif any(c.unevaluated):
                lines.append(
                    f"      not covered: {c.unevaluated[0]} + {c.unevaluated[1]} points of the deviation scans "
                    "next to an edge of D, where the Sigma_inf solve did not converge (or, nearer the edge, was not tried)"
                )
        if len(self.equilibria) > 1 and self.best is None:
            lines.append(f"  no equilibrium dominates all others; Pareto front: {list(self.pareto)}")
        lines.append(
            f"runs: {sum(r.success for r in self.runs)}/{len(self.runs)} succeeded; iterations {self.nit}, "
            f"evaluations {self.nfev} (cost) + {self.ngev} (derivative); wall time {self.wall_time_s:.3f} s "
            f"(build {self.setup_time_s:.3f} s, solve {self.solve_time_s:.4f} s of which starts "
            f"{self.screen_time_s:.4f} s, certify {self.certify_time_s:.4f} s)"
        )
        return "\n".join(lines)


def dedupe(points: list[tuple[float, float]], tol: float) -> list[tuple[tuple[float, float], int]]:
    """Group points closer than ``tol`` (max-norm) to the first of each group.

    Parameters
    ----------
    points : list of (float, float)
        Points in the order found.
    tol : float
        Points within this of a group's first point join it.

    Returns
    -------
    list of ((float, float), int)
        Each group's first point and how many points it holds, in order of
        first appearance.

    Examples
    --------
    >>> from nash.equilibrium.results import dedupe
    >>> dedupe([(0.5, 0.5), (0.5, 0.5 + 1e-9), (0.2, 0.3)], 1e-6)
    [((0.5, 0.5), 2), ((0.2, 0.3), 1)]
    """
    out: list[tuple[tuple[float, float], int]] = []
    for pt in points:
        for k, (ref, count) in enumerate(out):
            if max(abs(pt[0] - ref[0]), abs(pt[1] - ref[1])) <= tol:
                out[k] = (ref, count + 1)
                break
        else:
            out.append((pt, 1))
    return out


def pareto_front(eqs: list[Equilibrium]) -> tuple[tuple[int, ...], int | None]:
    """The equilibria no other dominates, and the one that dominates all others if there is one.

    Player 1 prefers a lower ``J1``, player 2 a higher ``J2``; costs within
    :data:`PARETO_RTOL` count as equal.

    Parameters
    ----------
    eqs : list of Equilibrium
        The equilibria.

    Returns
    -------
    front : tuple of int
        Indices of the undominated equilibria.
    best : int or None
        Index of the equilibrium that dominates every other (0 for a single one).
    """

    def dominates(a: Equilibrium, b: Equilibrium) -> bool:
        tol = PARETO_RTOL * max(1.0, abs(a.J1), abs(a.J2))
        no_worse = a.J1 <= b.J1 + tol and a.J2 >= b.J2 - tol
        better = a.J1 < b.J1 - tol or a.J2 > b.J2 + tol
        return no_worse and better

    front = tuple(i for i, e in enumerate(eqs) if not any(dominates(o, e) for o in eqs if o is not e))
    best = None
    if len(eqs) == 1:
        best = 0
    elif len(front) == 1 and all(dominates(eqs[front[0]], e) for i, e in enumerate(eqs) if i != front[0]):
        best = front[0]
    return front, best
