"""Certificates: evidence that a point ``(p, q)`` is a Nash equilibrium.

A point is an equilibrium when neither player gains by deviating alone.  The
certificate measures exactly that: for each player the largest gain of a
unilateral deviation, found by the global one-dimensional best response
(:func:`nash.best_response`, scan + IPOPT on the admissible interval) against
the opponent's fixed probability:

    g1 = J1(p, q) − min_{p'} J1(p', q) ≥ 0,     g2 = max_{q'} J2(p, q') − J2(p, q) ≥ 0.

It also reports the natural residual of both players' first-order conditions
(:mod:`nash.kkt`), ``ρ(p, q)`` and, for the truncated backend, the bound on
the truncation error.  ``certified`` is true only when the point is
admissible, both best responses exist and were verified, both gains are at
most the tolerance, and the Newton step on the first-order conditions — an
estimate of the distance to the equilibrium — is at most ``xtol`` (the gains
alone are quadratic in that distance, so they would accept points 1e-5 away).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from model import Game, OptionError, cost_model
from model.parallel import FORK_MIN_N, forked_map
from model.sigma import resolve_sigma, resolve_truncation
from model.validation import check_positive, check_probability

from .best_response import BestResponseResult, global_best_response, player_problem
from .best_response.continued import ScanReference, continued_best_response, referenced_best_response
from .best_response.scan import NewtonPolish
from .kkt import KKTPoint, KKTSystem, kkt_system

__all__ = [
    "CERTIFY_METHOD",
    "DEFAULT_GAIN_RTOL",
    "DEFAULT_XTOL",
    "Certificate",
    "certificate",
    "certify",
    "continued_certificate",
]

#: Tolerance on a deviation gain, relative to ``max(1, |J|)``.  The best
#: response is polished to IPOPT's tolerance 1e-12 in the gradient; a point
#: within δ of the equilibrium gains about H δ²/2, so 1e-9 accepts points
#: accurate to about 1e-5 relative in p, q for the examples' curvatures — and a
#: genuinely non-equilibrium point shows gains orders of magnitude larger.
DEFAULT_GAIN_RTOL = 1e-9

#: The best-response method of the certificates: the global scan polished by the safeguarded
#: Newton iteration of :mod:`nash.best_response`, much cheaper than an IPOPT solve
#: for the same one-dimensional problem (no solver call, closed-form steps).  The certificate checks
#: somebody else's answer; what makes it global is the scan.
CERTIFY_METHOD = NewtonPolish()

#: Largest accepted estimate of the distance to the equilibrium: the Newton step
#: on the first-order conditions of the free coordinates (the deviation gain is
#: quadratic in the distance, so it alone would accept points 1e-5 away).
DEFAULT_XTOL = 1e-7


@dataclass(frozen=True)
class Certificate:
    """Deviation gains and first-order residuals at one point.

    Attributes
    ----------
    p, q : float
        The point.
    J1, J2 : float
        Costs at the point (NaN if inadmissible).
    deviation_gain : tuple of float
        ``(g1, g2)``; ``inf`` when a player's best response does not exist.
    best_deviation : tuple of float
        The best responses ``(p', q')`` behind the gains.
    kkt_residual : tuple of float
        Natural residuals of the two players' first-order conditions.
    rho : float
        ``ρ(p, q)``.
    truncation_bound : float or None
        Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` for the truncated backend.
    tolerance : tuple of float
        The absolute gain tolerances used, per player.
    distance_estimate : float
        Max-norm length of the Newton step on both players' first-order
        conditions in the coordinates not held at a bound: an estimate of the
        distance to the equilibrium.
    xtol : float
        The largest distance estimate accepted.
    deviation_search : tuple of str
        How each player's deviation was searched: ``"full"`` (admissible intervals, scan,
        polish) or ``"continued"`` from a nearby point's scan
        (:func:`continued_certificate`).
    unevaluated : tuple of int
        Points of each player's deviation scan, inside the admissible set, where the cost could
        not be computed (next to an edge of ``D``, where the iterative Σ∞ solve may not
        converge) or was not tried (nearer the edge than such a point); the gains are over the
        others, and the reason says so.
    certified : bool
        Whether every condition of the module docstring holds.
    reason : str
        Why the point is, or is not, certified.
    sigma : str
        The Σ∞ backend of the costs certified.
    truncation : int or None
        ``t_p`` of the truncated backend, else ``None``.
    """

    p: float
    q: float
    J1: float
    J2: float
    deviation_gain: tuple[float, float]
    best_deviation: tuple[float, float]
    kkt_residual: tuple[float, float]
    rho: float
    truncation_bound: float | None
    tolerance: tuple[float, float]
    certified: bool
    reason: str
    sigma: str
    truncation: int | None
    distance_estimate: float = math.nan
    xtol: float = math.nan
    deviation_search: tuple[str, str] = ("full", "full")
    unevaluated: tuple[int, int] = (0, 0)

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values (pairs as lists).

        Returns
        -------
        dict
        """
        d = asdict(self)
        for k in (
            "deviation_gain",
            "best_deviation",
            "kkt_residual",
            "tolerance",
            "deviation_search",
            "unevaluated",
        ):
            d[k] = list(d[k])
        return d


def certify(
    game: Game,
    p: float,
    q: float,
    sigma: str = "auto",
    truncation: int | None = None,
    *,
    rtol: float = DEFAULT_GAIN_RTOL,
    xtol: float = DEFAULT_XTOL,
    best_responses: tuple[BestResponseResult, BestResponseResult] | None = None,
) -> Certificate:
    """Certify ``(p, q)`` as a Nash equilibrium (or explain why not).

    Parameters
    ----------
    game : Game
        The game.
    p, q : float
        Candidate equilibrium (probabilities of not transmitting).
    sigma, truncation
        Σ∞ backend of the costs being certified.
    rtol : float
        Gain tolerance relative to ``max(1, |J_i|)``.
    xtol : float
        Largest accepted distance estimate (see :class:`Certificate`).
    best_responses : pair of BestResponseResult, optional
        Reuse already computed global best responses: player 1's against
        ``q`` and player 2's against ``p``, on the same backend (checked).

    Returns
    -------
    Certificate

    Raises
    ------
    ProbabilityError, OptionError
        Bad point or backend.
    """
    p = check_probability("p", p)
    q = check_probability("q", q)
    sigma = resolve_sigma(sigma, game.n, truncation)
    truncation = resolve_truncation(sigma, truncation)
    rtol, xtol = check_positive("rtol", rtol), check_positive("xtol", xtol)
    if best_responses is not None:
        _check_best_responses(best_responses, p, q, cost_model(game, sigma, truncation))
    return certificate(
        kkt_system(cost_model(game, sigma, truncation)), game, p, q, rtol, xtol, best_responses
    )


def _check_best_responses(best_responses: Any, p: float, q: float, cm) -> None:
    """The supplied best responses must be player 1's against ``q`` and player 2's against ``p``, same backend."""
    try:
        br1, br2 = best_responses
    except (TypeError, ValueError):
        raise OptionError(
            f"best_responses must be a pair (player 1's, player 2's) of BestResponseResult, "
            f"got {best_responses!r}"
        ) from None
    for i, (br, against) in enumerate(((br1, q), (br2, p)), start=1):
        if not isinstance(br, BestResponseResult):
            raise OptionError(f"best_responses[{i - 1}] must be a BestResponseResult, got {br!r}")
        other = "q" if i == 1 else "p"
        if br.player != i or br.against != against:
            raise OptionError(
                f"best_responses[{i - 1}] must be player {i}'s best response against {other} = "
                f"{against!r}, got player {br.player}'s against {br.against!r}"
            )
        if (br.sigma, br.truncation) != (cm.sigma, cm.truncation):
            raise OptionError(
                f"best_responses[{i - 1}] was computed on sigma={br.sigma!r} (t_p={br.truncation}), "
                f"the certificate on sigma={cm.sigma!r} (t_p={cm.truncation})"
            )


def certificate(
    system: KKTSystem,
    game: Game,
    p: float,
    q: float,
    rtol: float = DEFAULT_GAIN_RTOL,
    xtol: float = DEFAULT_XTOL,
    best_responses: tuple[BestResponseResult, BestResponseResult] | None = None,
    *,
    searches: tuple[str, str] = ("full", "full"),
    point: KKTPoint | None = None,
    rho: float | None = None,
) -> Certificate:
    """:func:`certify` without the argument checks, for callers that validated them.

    Parameters
    ----------
    system : KKTSystem
        The first-order conditions of the game on the backend certified.
    game : Game
        The game (for the players' best-response problems).
    p, q : float
        The candidate, in ``[0, 1]``.
    rtol, xtol : float
        As :func:`certify`.
    best_responses : pair of BestResponseResult, optional
        Already computed global best responses (not checked here).
    searches : pair of str
        How those were searched (recorded as :attr:`Certificate.deviation_search`).
    point : KKTPoint, optional
        ``system.at(p, q)`` when the caller holds it already.
    rho : float, optional
        ``ρ(p, q)`` when the caller computed it.

    Returns
    -------
    Certificate
    """
    cm = system.cm
    rho = system.rho(p, q) if rho is None else rho
    common = {"p": p, "q": q, "rho": rho, "sigma": cm.sigma, "truncation": cm.truncation}
    if not rho < 1.0:
        nan2 = (math.nan, math.nan)
        return Certificate(
            J1=math.nan,
            J2=math.nan,
            deviation_gain=(math.inf, math.inf),
            best_deviation=nan2,
            kkt_residual=nan2,
            tolerance=nan2,
            certified=False,
            truncation_bound=cm.backend.bound(cm.error_model, p, q, rho),
            reason=f"not admissible: rho(p, q) = {rho:.6g} >= 1",
            **common,
        )
    if point is None or (point.p, point.q) != (p, q):
        point = system.at(p, q)
    kkt = point.residuals
    if best_responses is None:
        # The deviations are found by the global scan; the light Newton polish refines
        # the scan's bracket (see nash.best_response), so the check stays global.
        def deviation(player: int) -> BestResponseResult:
            problem = player_problem(game, cm.sigma, cm.truncation, player)
            return global_best_response(problem, q if player == 1 else p, CERTIFY_METHOD)

        # The two searches are independent: from FORK_MIN_N states on they run side by side in
        # copies of this process (model.parallel), where a fork costs less than a search.
        players = [1, 2]
        br1, br2 = forked_map(deviation, players) if game.n >= FORK_MIN_N else [deviation(i) for i in players]
    else:
        br1, br2 = best_responses
    J1, J2 = point.J1, point.J2
    tol = (rtol * max(1.0, abs(J1)), rtol * max(1.0, abs(J2)))
    gains = []
    reasons = []
    for i, (br, own) in enumerate(((br1, J1), (br2, J2)), start=1):
        if br.success:
            gain = own - br.J if i == 1 else br.J - own
            gains.append(float(gain))
            if gain > tol[i - 1]:
                reasons.append(f"player {i} gains {gain:.3g} > {tol[i - 1]:.3g} by deviating to {br.x:.10g}")
        elif br.status == "no_minimiser":
            gains.append(math.inf)
            reasons.append(f"player {i} has no best response (objective improves towards rho -> 1)")
        elif br.status == "no_admissible_point":
            gains.append(math.nan)
            reasons.append(
                f"nothing is admissible for player {i} against the other's probability there (rho >= 1)"
            )
        else:
            gains.append(math.nan)
            reasons.append(f"player {i}'s best response was not verified ({br.status})")
    step = point.newton_step()
    dist = math.inf if step is None else max(abs(step[0]), abs(step[1]))
    if step is None:
        reasons.append(
            "no estimate of the distance to the equilibrium: the Newton step on the first-order conditions "
            "is singular or not finite there"
        )
    elif not dist <= xtol:
        reasons.append(
            f"estimated distance to the equilibrium {dist:.2g} > xtol {xtol:g} "
            "(Newton step on the first-order conditions)"
        )
    certified = not reasons
    reason = (
        f"no unilateral deviation gains more than the tolerance (rtol {rtol:g}), estimated distance to "
        f"the equilibrium {dist:.1e} <= {xtol:g}; rho = {rho:.6g} < 1"
        if certified
        else "; ".join(reasons)
    )
    unevaluated = (br1.unevaluated, br2.unevaluated)
    if any(unevaluated):
        reason += (
            f"; the deviation scans could not evaluate {unevaluated[0]} (player 1) and {unevaluated[1]} "
            "(player 2) of their points, next to an edge of D where the Sigma_inf solve did not converge (or, nearer the "
            "edge, was not tried)"
        )
    return Certificate(
        J1=J1,
        J2=J2,
        deviation_gain=(gains[0], gains[1]),
        best_deviation=(br1.x, br2.x),
        kkt_residual=(float(kkt[0]), float(kkt[1])),
        tolerance=tol,
        certified=certified,
        reason=reason,
        distance_estimate=dist,
        xtol=xtol,
        truncation_bound=cm.backend.bound(cm.error_model, p, q, rho),
        deviation_search=searches,
        unevaluated=unevaluated,
        **common,
    )


def continued_certificate(
    system: KKTSystem,
    game: Game,
    p: float,
    q: float,
    references: tuple[ScanReference | None, ScanReference | None] | None = None,
    rtol: float = DEFAULT_GAIN_RTOL,
    xtol: float = DEFAULT_XTOL,
    point: KKTPoint | None = None,
) -> tuple[Certificate, tuple[ScanReference | None, ScanReference | None], tuple[str, str]]:
    """:func:`certificate` with each deviation search continued from a nearby point's scan where that is sound.

    Each player's deviation is searched by
    :func:`~nash.best_response.continued.continued_best_response` from ``references[i]`` (the
    scan of a nearby point: a sweep's previous one); where the continuation's bound does
    not suffice (see :class:`~nash.best_response.continued.ScanReference`), or there is no
    reference, by the full global search, whose scan becomes the new reference.  Both
    reach the same verdict: the continued search accepts a best response only when no
    bracket of the scan could beat it.

    Parameters
    ----------
    system : KKTSystem
        The first-order conditions of the game on the backend certified.
    game : Game
        The game.
    p, q : float
        The candidate, in ``[0, 1]``.
    references : pair of ScanReference or None, optional
        Player 1's scan (against a nearby ``q``) and player 2's (against a nearby ``p``).
    rtol, xtol : float
        As :func:`certify`.
    point : KKTPoint, optional
        ``system.at(p, q)`` when the caller holds it already.

    Returns
    -------
    certificate : Certificate
        Its :attr:`~Certificate.deviation_search` says which searches were continued.
    references : pair of ScanReference or None
        What the next point continues from.
    reasons : pair of str
        Why a search was not continued (empty where it was, or where there was no reference).
    """
    cm = system.cm
    rho = system.rho(p, q)
    if not rho < 1.0:
        return certificate(system, game, p, q, rtol, xtol), (None, None), ("", "")
    refs = references or (None, None)
    brs, new_refs, searches, reasons = [], [], [], []
    # f and f' of each player's objective at its own probability, from the KKT point when given:
    # player 1's (J1, ∂J1/∂p), player 2's (−J2, −∂J2/∂q).
    known = (None, None)
    if point is not None and (point.p, point.q) == (p, q):
        known = ((point.J1, point.F1), (-point.J2, point.F2))
    for player, y, own, ref, at_own in ((1, q, p, refs[0], known[0]), (2, p, q, refs[1], known[1])):
        problem = player_problem(game, cm.sigma, cm.truncation, player, cm=cm)
        br, why = None, ""
        if ref is not None:
            br, ref, why = continued_best_response(problem, y, ref, own, rho, at_own)
        if br is None:
            br, ref = referenced_best_response(problem, y, CERTIFY_METHOD)
            searches.append("full")
        else:
            searches.append("continued")
        brs.append(br)
        new_refs.append(ref)
        reasons.append(why)
    cert = certificate(
        system,
        game,
        p,
        q,
        rtol,
        xtol,
        (brs[0], brs[1]),
        searches=(searches[0], searches[1]),
        point=point,
        rho=rho,
    )
    return cert, (new_refs[0], new_refs[1]), (reasons[0], reasons[1])
