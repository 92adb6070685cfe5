"""What a best response returns, and the evaluation counts its solvers add up."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from model.formatting import backend_label

__all__ = ["BestResponseResult", "Tally"]


@dataclass(frozen=True)
class BestResponseResult:
    """A best response of one player against a fixed opponent.

    Attributes
    ----------
    player : int
        1 (chooses ``p``, minimises ``J1``) or 2 (chooses ``q``, maximises ``J2``).
    against : float
        The opponent's fixed probability.
    x : float
        The best response (the player's probability of not transmitting).  With
        ``success = False`` it is the last iterate, not a best response.
    J : float
        The player's own cost at ``x`` (``J1`` for player 1, ``J2`` for player 2).
    success : bool
        True only if a minimiser was found and verified (solver converged, point
        admissible, not beaten by any scanned point).
    status : str
        Solver status (IPOPT's ``return_status``, or a short code such as
        ``"no_minimiser"``, ``"left_admissible_set"``, ``"max_iter"``).
    message : str
        Human-readable explanation.
    nit : int
        Iterations (IPOPT iterations summed over starts, or gradient steps).
    nfev, ngev : int
        Evaluations of the cost and of its derivative.
    multiplier : float
        Multiplier of the active bound of ``x`` (0 when ``x`` is interior); its
        sign follows CasADi: positive at an upper bound, negative at a lower one.
    active_bound : str or None
        ``"lower"`` or ``"upper"`` when ``x`` sits on a bound of ``[0, 1]``.
    interval : tuple of float
        The admissible interval the answer lies in.
    edge : float or None
        When no minimiser exists: the edge of ``D`` the objective improves towards.
    rho : float
        ``ρ`` at the answer.
    method, sigma : str
        The best-response method and the concrete Σ∞ backend.
    truncation : int or None
        ``t_p`` of the truncated backend.
    wall_time_s : float
        Wall time of the request.
    unevaluated : int
        Points of the scan, inside the admissible set, where the cost could not be computed
        (next to an edge of ``D``, where the iterative Σ∞ solve may not converge), or was not
        tried, nearer the edge than the first such point; the search covers the others.
    """

    player: int
    against: float
    x: float
    J: float
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    ngev: int
    multiplier: float
    active_bound: str | None
    interval: tuple[float, float] | None
    edge: float | None
    rho: float
    method: str
    sigma: str
    truncation: int | None
    wall_time_s: float
    unevaluated: int = 0

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values.

        Returns
        -------
        dict
        """
        d = asdict(self)
        d["interval"] = list(self.interval) if self.interval is not None else None
        return d

    def format(self) -> str:
        """The best response (or why there is none) and the solver statistics, as text.

        Returns
        -------
        str
        """
        own, other = ("p", "q") if self.player == 1 else ("q", "p")
        goal = "minimises J1" if self.player == 1 else "maximises J2"
        lines = [
            (
                f"player {self.player} ({goal}) against {other} = {self.against:g}   method: {self.method}   "
                f"Sigma backend: {backend_label(self.sigma, self.truncation)}"
            )
        ]
        if self.success:
            lines.append(
                f"best response {own} = {self.x:.12g}   J{self.player} = {self.J:.12g}   rho = {self.rho:.6g}"
            )
            if self.active_bound:
                mult = (
                    f"multiplier {self.multiplier:.4g}"
                    if math.isfinite(self.multiplier)
                    else "its derivative there overflows double precision"
                )
                lines.append(f"on the {self.active_bound} bound of [0, 1] ({mult})")
            lines.append(self.message)
            if self.unevaluated:
                lines.append(
                    f"{self.unevaluated} scanned point(s) next to an edge of D could not be evaluated "
                    "(the Sigma_inf solve did not converge there, or was not tried nearer the edge than a point where it did not); "
                    "the search covers the others"
                )
        elif self.status in ("no_minimiser", "no_admissible_point"):
            msg = self.message.removeprefix("no best response: ")
            lines.append(f"NO BEST RESPONSE: {msg}")
        else:
            lines.append(f"FAILED ({self.status}): {self.message}")
        lines.append(
            f"iterations {self.nit}, evaluations {self.nfev} + {self.ngev}; "
            f"wall time {self.wall_time_s:.4f} s"
        )
        return "\n".join(lines)


@dataclass
class Tally:
    """Iterations and evaluations of the cost and of its derivatives, added up over a best response.

    Attributes
    ----------
    nit : int
        Iterations.
    nfev, ngev : int
        Evaluations of the cost and of its derivatives.
    unevaluated : int
        Scanned points inside the admissible set where the cost could not be computed, or was not
        tried (nearer an edge of ``D`` than such a point, :mod:`nash.best_response.sampling`).
    """

    nit: int = 0
    nfev: int = 0
    ngev: int = 0
    unevaluated: int = 0
