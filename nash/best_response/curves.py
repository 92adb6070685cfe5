"""Best-response curves: each player's global best response on a grid of the opponent's probability.

:func:`best_response_curve` computes one player's curve: the global best
response (:func:`nash.best_response`, method ``"newton"``) at each opponent
value, and what kind of answer it is — a best response exists, the objective
grows without bound towards an edge of ``D`` (``"unbounded"``), it improves up
to the edge without reaching its supremum (``"not_attained"``), nothing is
admissible against that opponent (``"none_admissible"``), or the answer could
not be verified (``"failed"``).  :func:`objective_unbounded` tells the two
kinds without a minimiser apart.  :func:`best_response_curves` computes both
players' curves on a uniform grid of ``[0, 1]`` and the edge of ``D`` they are
drawn against (:func:`admissible_grid`), with the certified equilibria where they
cross when the caller passes them (equilibria come after best responses in the
pipeline); :mod:`nash.analysis.no_equilibrium` builds on the same curves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from model import ErrorModel, Game, admissible_intervals, cost_model, spectral_radii
from model.admissible import DENSE_MAX_N
from model.pace import Pace
from model.sigma import resolve_sigma, resolve_truncation

from ..names import DEFAULT_CURVE_POINTS
from ..options import check_grid
from .dispatch import best_response, check_player
from .problem import player_problem
from .results import BestResponseResult
from .sampling import EDGE_OFFSETS

__all__ = [
    "CURVE_KINDS",
    "DEFAULT_CURVE_POINTS",
    "DEFAULT_EDGE_POINTS",
    "MAX_CURVE_POINTS",
    "MAX_EDGE_POINTS",
    "AdmissibleGrid",
    "BestResponseCurve",
    "BestResponseCurves",
    "admissible_grid",
    "best_response_curve",
    "best_response_curves",
    "best_response_kind",
    "objective_unbounded",
]

#: What a point of a best-response curve can be (see the module docstring).
CURVE_KINDS = ("exists", "unbounded", "not_attained", "none_admissible", "failed")
#: Opponent probabilities of a curve, by default.
#: The most opponent values of a curve (each is a global best-response search).
MAX_CURVE_POINTS = 1001
#: Why a curve is capped at :data:`MAX_CURVE_POINTS`.
CURVE_LIMIT_REASON = "the fixed limit of a best-response curve: each value is a global best-response search"
#: Points per axis of the grid that marks the edge of ``D``, by default and at most (``ρ`` at every point).
DEFAULT_EDGE_POINTS = 121
MAX_EDGE_POINTS = 501
#: Distances to the edge of ``D``, as shares of the admissible interval, at which an objective
#: without a minimiser is probed: the decades the global scan approaches the edge by.
EDGE_PROBE_OFFSETS = EDGE_OFFSETS
#: An objective is unbounded when its improvement over the last decade towards the edge is at least
#: this share of the improvement over the first (a bounded one improves by less each decade).
UNBOUNDED_GROWTH = 0.3

#: Kinds whose ``x`` is a point of the curve (the best response, or the edge it improves towards).
_HAS_X = ("exists", "not_attained", "unbounded")
#: Kinds whose ``J`` is finite: the best value, or the supremum at the edge.
_HAS_J = ("exists", "not_attained")


def _finite(values: Any) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


def objective_unbounded(
    game: Game, br: BestResponseResult, sigma: str = "auto", truncation: int | None = None
) -> bool:
    """Whether the objective of a best response without a minimiser grows without bound at its edge of ``D``.

    Along ``x_k = edge ∓ w 10^-k`` (``w`` the interval's width, ``k = 2..8``,
    :data:`EDGE_PROBE_OFFSETS`) a bounded objective approaching its supremum
    improves by less each decade; one that grows like ``1/(1 − ρ)`` (or like
    its logarithm) does not (:data:`UNBOUNDED_GROWTH`).

    Parameters
    ----------
    game : Game
    br : BestResponseResult
        A best response; without an edge (``br.edge``) the answer is False.
    sigma, truncation
        Σ∞ backend of the probe.

    Returns
    -------
    bool
    """
    if br.edge is None or br.interval is None:
        return False
    lo, hi = br.interval
    width = hi - lo
    edge = float(br.edge)
    inward = -1.0 if abs(edge - hi) <= abs(edge - lo) else 1.0
    xs = edge + inward * width * EDGE_PROBE_OFFSETS
    prob = player_problem(game, sigma, truncation, br.player)
    with np.errstate(all="ignore"):
        f = prob.scan(np.clip(xs, lo, hi), br.against)
    if not np.all(np.isfinite(f)):
        return True
    d = -np.diff(f)  # improvement per decade towards the edge (positive: improves)
    return bool(d[0] > 0 and d[-1] >= UNBOUNDED_GROWTH * d[0])


def best_response_kind(
    game: Game, br: BestResponseResult, sigma: str = "auto", truncation: int | None = None
) -> str:
    """What ``br`` is, one of :data:`CURVE_KINDS` (probing the objective when there is no minimiser).

    Parameters
    ----------
    game : Game
    br : BestResponseResult
    sigma, truncation
        Σ∞ backend of the probe (:func:`objective_unbounded`).

    Returns
    -------
    str
    """
    if br.success:
        return "exists"
    if br.status == "no_admissible_point":
        return "none_admissible"
    if br.status == "no_minimiser":
        return "unbounded" if objective_unbounded(game, br, sigma, truncation) else "not_attained"
    return "failed"


@dataclass(frozen=True)
class BestResponseCurve:
    """One player's best response on a grid of the opponent's probability.

    ``kind[k]`` is one of :data:`CURVE_KINDS`: ``"exists"``, ``"unbounded"``
    (the objective grows without bound at an edge of ``D``), ``"not_attained"``
    (bounded, supremum at the edge), ``"none_admissible"`` or ``"failed"``;
    ``x`` is the best response (the edge where there is none, NaN if nothing is
    admissible), ``J`` the player's own cost there (NaN where unbounded).

    Attributes
    ----------
    player : int
        1 (``x`` is ``p``, against ``q``) or 2.
    against : ndarray
        The opponent's probabilities.
    x : ndarray
        The best response at each (or the edge of ``D`` it improves towards; NaN if nothing is admissible).
    J : ndarray
        The player's own cost there (NaN where there is no best response).
    kind : tuple of str
        What each answer is (:data:`CURVE_KINDS`).
    """

    player: int
    against: np.ndarray
    x: np.ndarray
    J: np.ndarray
    kind: tuple[str, ...]

    def counts(self) -> dict[str, int]:
        """How many points of each kind.

        Returns
        -------
        dict of str to int
            In the order of :data:`CURVE_KINDS`, kinds that occur only.
        """
        return {k: self.kind.count(k) for k in CURVE_KINDS if k in self.kind}

    def to_dict(self) -> dict[str, Any]:
        """The curve as JSON-ready values (NaN as ``None``).

        Returns
        -------
        dict
            ``player``, ``against``, ``x``, ``J``, ``kind``.
        """
        return {
            "player": self.player,
            "against": self.against.tolist(),
            "x": _finite(self.x),
            "J": _finite(self.J),
            "kind": list(self.kind),
        }

    def format(self) -> str:
        """One line: the player, the grid and how many points of each kind.

        Returns
        -------
        str
        """
        own, other = ("p", "q") if self.player == 1 else ("q", "p")
        words = {
            "exists": "exist",
            "unbounded": "unbounded (no best response)",
            "not_attained": "supremum not attained (no best response)",
            "none_admissible": "nothing admissible",
            "failed": "not verified",
        }
        counts = ", ".join(f"{n} {words[k]}" for k, n in self.counts().items())
        span = f"[{self.against[0]:g}, {self.against[-1]:g}]" if len(self.against) else "[]"
        return (
            f"  player {self.player} ({own} = BR{self.player}({other})) at {len(self.against)} values of {other} "
            f"in {span}: {counts}"
        )


def best_response_curve(
    game: Game, player: int, against: Any, sigma: str = "auto", truncation: int | None = None
) -> BestResponseCurve:
    """``player``'s global best response at each opponent probability of ``against``, with its kind.

    Parameters
    ----------
    game : Game
    player : {1, 2}
    against : array_like
        The opponent's probabilities, each in ``[0, 1]``.
    sigma, truncation
        Σ∞ backend, as in :func:`nash.best_response`.

    Returns
    -------
    BestResponseCurve

    Raises
    ------
    OptionError, ProbabilityError
        An unknown player or backend; an opponent value outside ``[0, 1]``.
    """
    player = check_player(player)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    ys = np.asarray(against, dtype=float).ravel()
    brs = [best_response(game, player, float(y), "newton", sigma, truncation) for y in ys]
    kinds = tuple(best_response_kind(game, b, sigma, truncation) for b in brs)
    x = np.array([b.x if k in _HAS_X else math.nan for b, k in zip(brs, kinds)])
    J = np.array([b.J if k in _HAS_J else math.nan for b, k in zip(brs, kinds)])
    return BestResponseCurve(player=player, against=ys, x=x, J=J, kind=kinds)


@dataclass(frozen=True, eq=False)
class AdmissibleGrid:
    """The admissible set ``D`` on the grid ``p[i]``, ``q[j]`` (arrays indexed ``[i, j]``).

    ``inside`` marks the admissible points; ``rho`` is ``ρ`` there, NaN
    everywhere above ``n = 8`` (:data:`model.admissible.DENSE_MAX_N`), where
    each row's admissible intervals decide instead (see :func:`admissible_grid`).

    Attributes
    ----------
    p, q : ndarray
        The grid's axes.
    rho : ndarray
        ``ρ(p[i], q[j])``; NaN above ``n = 8``.
    inside : ndarray of bool
        Whether each point is admissible.
    """

    p: np.ndarray
    q: np.ndarray
    rho: np.ndarray
    inside: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """The grid as JSON-ready values.

        Returns
        -------
        dict
            ``p``, ``q``, ``rho`` (``None`` where it was not computed), ``inside``.
        """
        rho = None if not np.isfinite(self.rho).any() else [_finite(row) for row in self.rho]
        return {"p": self.p.tolist(), "q": self.q.tolist(), "rho": rho, "inside": self.inside.tolist()}

    def format(self) -> str:
        """One line: how many grid points are admissible.

        Returns
        -------
        str
        """
        return (
            f"  edge of D: {int(self.inside.sum())} of the {len(self.p)}x{len(self.q)} grid points are "
            "admissible"
        )


def admissible_grid(error_model: ErrorModel, p: Any, q: Any) -> AdmissibleGrid:
    """Which points of the grid ``p × q`` are admissible, and ``ρ`` there.

    Up to ``n = 8`` ``ρ`` is computed at every point and decides; above, each
    row's admissible intervals (:func:`model.admissible_intervals`, the exact
    definiteness test) decide and ``ρ`` is not computed (Arnoldi at every point
    of a grid costs about ten solves a point).

    Parameters
    ----------
    error_model : ErrorModel
        The discretised error model (``cost_model(game).error_model``).
    p, q : array_like
        The axes.

    Returns
    -------
    AdmissibleGrid

    Raises
    ------
    ProblemSizeError
        While a command's clock runs (:mod:`model.pace`): the rows' measured pace would pass the
        command's time limit.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    P, Q = np.meshgrid(p, q, indexing="ij")
    with np.errstate(all="ignore"):
        if error_model.n > DENSE_MAX_N:
            rho = np.full(P.shape, np.nan)
            inside = np.zeros(P.shape, dtype=bool)
            # Under a command's clock (model.pace) the rows measure their pace.
            pace = Pace(
                f"the admissible set on {len(q)} rows", len(q), "row", "fewer points (--points, --grid)"
            )
            for j, qj in enumerate(q):
                for lo, hi in admissible_intervals(error_model, 1, float(qj)):
                    inside[:, j] |= (p >= lo) & (p <= hi)
                pace.tick(j + 1)
        else:
            rho = spectral_radii(error_model, P.ravel(), Q.ravel()).reshape(P.shape)
            inside = rho < 1.0
    return AdmissibleGrid(p=p, q=q, rho=rho, inside=inside)


@dataclass(frozen=True, eq=False)
class BestResponseCurves:
    """Both players' best-response curves, the certified equilibria where they cross, the edge of ``D``.

    Attributes
    ----------
    player1 : BestResponseCurve
        ``p = BR1(q)`` on the grid of ``q``.
    player2 : BestResponseCurve
        ``q = BR2(p)`` on the grid of ``p``.
    equilibria : tuple of (p, q, J1, J2), or None
        The certified equilibria given to :func:`best_response_curves` (``None``: none given).
    edge : AdmissibleGrid
        ``D`` on a grid of the box, for its edge and the part outside it.
    sigma : str
    truncation : int or None
    wall_time_s : float
    """

    player1: BestResponseCurve
    player2: BestResponseCurve
    equilibria: tuple[tuple[float, float, float, float], ...] | None
    edge: AdmissibleGrid
    sigma: str
    truncation: int | None
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        """The curves, the equilibria and the edge grid as JSON-ready values.

        Returns
        -------
        dict
            ``player1``, ``player2``, ``equilibria`` (``None`` when none were given), ``edge``,
            ``sigma``, ``truncation``, ``wall_time_s``.
        """
        return {
            "player1": self.player1.to_dict(),
            "player2": self.player2.to_dict(),
            "equilibria": None
            if self.equilibria is None
            else [{"p": p, "q": q, "J1": a, "J2": b} for p, q, a, b in self.equilibria],
            "edge": self.edge.to_dict(),
            "sigma": self.sigma,
            "truncation": self.truncation,
            "wall_time_s": self.wall_time_s,
        }

    def format(self, game_name: str | None = None) -> str:
        """Both curves' counts by kind, the equilibria and the edge grid, as text.

        Parameters
        ----------
        game_name : str, optional
            Named on the first line.

        Returns
        -------
        str
        """
        backend = self.sigma if self.truncation is None else f"{self.sigma}(t_p={self.truncation})"
        lines = [] if game_name is None else [f"game: {game_name}"]
        lines += [
            f"best-response curves (Sigma backend {backend}):",
            self.player1.format(),
            self.player2.format(),
        ]
        if self.equilibria is None:
            lines.append("  equilibria: none given to mark")
        elif self.equilibria:
            lines.append(
                "  certified equilibria where they cross: "
                + ", ".join(f"(p, q) = ({p:.6f}, {q:.6f})" for p, q, _, _ in self.equilibria)
            )
        else:
            lines.append("  no certified equilibrium: the curves do not cross")
        lines += [self.edge.format(), f"  wall time {self.wall_time_s:.2f} s"]
        return "\n".join(lines)


def best_response_curves(
    game: Game,
    points: int = DEFAULT_CURVE_POINTS,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    equilibria: Iterable[Any] | None = None,
    edge_points: int = DEFAULT_EDGE_POINTS,
) -> BestResponseCurves:
    """Both players' global best responses on ``points`` uniform values of the opponent's probability in ``[0, 1]``.

    Parameters
    ----------
    game : Game
    points : int
        Opponent values of each curve (at most :data:`MAX_CURVE_POINTS`).
    sigma, truncation
        Σ∞ backend, as in :func:`nash.best_response` and :func:`nash.solve`.
    equilibria : iterable of Equilibrium, optional
        Equilibria to mark where the curves cross, e.g. ``nash.solve(game).equilibria``; the
        certified ones are kept.  The curves do not solve for them: best responses come before
        equilibria in the pipeline, so a caller that wants them marked passes them.
    edge_points : int
        Points per axis of the grid that marks ``D`` (at most :data:`MAX_EDGE_POINTS`).

    Returns
    -------
    BestResponseCurves

    Raises
    ------
    OptionError
        A grid too fine or too coarse, or a bad backend.

    Examples
    --------
    >>> from model import load_game
    >>> from nash import solve
    >>> game = load_game("examples/scalar.toml")
    >>> c = best_response_curves(game, points=11, equilibria=solve(game).equilibria)
    >>> print(c.player1.kind[0], [round(p, 4) for p, *_ in c.equilibria])
    exists [0.3921]
    """
    t0 = time.perf_counter()
    n = check_grid("points", points, maximum=MAX_CURVE_POINTS, reason=CURVE_LIMIT_REASON)
    k = check_grid(
        "edge_points",
        edge_points,
        maximum=MAX_EDGE_POINTS,
        reason="the fixed limit of the grid that marks D: rho is computed at every point",
    )
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    ys = np.linspace(0.0, 1.0, n)
    c1 = best_response_curve(game, 1, ys, sigma, truncation)
    c2 = best_response_curve(game, 2, ys, sigma, truncation)
    eqs = None if equilibria is None else tuple((e.p, e.q, e.J1, e.J2) for e in equilibria if e.certified)
    axis = np.linspace(0.0, 1.0, k)
    edge = admissible_grid(cost_model(game, sigma, truncation).error_model, axis, axis)
    return BestResponseCurves(
        player1=c1,
        player2=c2,
        equilibria=eqs,
        edge=edge,
        sigma=sigma,
        truncation=truncation,
        wall_time_s=time.perf_counter() - t0,
    )
