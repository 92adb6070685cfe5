"""The exact costs of a scalar threshold player whose opponent transmits at every step.

When the other player transmits at every step (``Bernoulli(0)``, ``Periodic(1)``, a
threshold of 0) its block of the post-reset error is always 0, so with ``n = 1``
player ``i``'s post-reset error is a scalar Markov chain: with ``a = Φ_ii`` and
``σ² = W_ii``::

    e⁻ = a e + σ ξ,    e⁺ = e⁻ if |e⁻| < d else 0,    d = δ / √S,

(``S`` the player's 1×1 weight).  Its stationary law is an atom of mass ``r`` at 0 —
``r`` is the transmission rate — and a density ``f`` on ``(−d, d)`` solving the Fredholm
equation of the second kind

    f(y) = r φ_σ(y) + ∫_{−d}^{d} φ_σ(y − a x) f(x) dx,     r + ∫ f = 1,

``φ_σ`` the ``N(0, σ²)`` density.  With ``g = f / r``: ``(I − K) g = φ_σ``, then
``r = 1 / (1 + ∫ g)`` and ``E e² = r ∫ y² g(y) dy``.  The equation is solved by
Nyström's method on composite Gauss–Legendre nodes (panels no wider than the kernel's
width ``σ / max(1, |a|)``, on which the integrand is entire), and solved again on nodes
half as far apart: the difference is the reported error, which must be below
:data:`FREDHOLM_TOL`.

Costs follow as everywhere (:mod:`model.periodic`): the post-reset error is ``(e_i, 0)``,
so ``E tr(Λ̃ e e') = Λ̃_ii E e_i²`` and the rates are ``r`` and 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import OptionError
from .policies import Bernoulli, Periodic, SchedulingPolicy, Threshold

if TYPE_CHECKING:
    from .costs import CostModel
    from .montecarlo import PolicyEstimate

__all__ = [
    "FREDHOLM_TOL",
    "MAX_NYSTROM_NODES",
    "NODES_PER_PANEL",
    "ThresholdLaw",
    "exact_threshold_route",
    "threshold_law",
    "transmits_every_step",
]

#: Gauss–Legendre nodes on each panel of the coarser of the two Nyström solves.
NODES_PER_PANEL = 12
#: Most nodes of the finer Nyström solve (its dense matrix has this many squared entries).
MAX_NYSTROM_NODES = 4000
#: Largest accepted difference between the two Nyström solves, relative to max(1, value), of ``r`` and ``E e²``.
FREDHOLM_TOL = 1e-9


@dataclass(frozen=True)
class ThresholdLaw:
    """The stationary law of a scalar post-reset error with threshold resets.

    Attributes
    ----------
    rate : float
        The mass of the atom at 0: transmissions per step.
    second_moment : float
        ``E e²`` of the post-reset error.
    error : float
        The larger difference of ``rate`` and ``second_moment`` between the two Nyström solves.
    nodes : int
        Nodes of the finer solve.
    """

    rate: float
    second_moment: float
    error: float
    nodes: int


def _nystrom(a: float, sigma: float, d: float, panels: int, m: int) -> tuple[float, float]:
    t, wt = np.polynomial.legendre.leggauss(m)
    edges = np.linspace(-d, d, panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    x = (mid[:, None] + half[:, None] * t[None, :]).ravel()
    w = (half[:, None] * wt[None, :]).ravel()
    norm = 1.0 / (sigma * math.sqrt(2.0 * math.pi))
    K = norm * np.exp(-0.5 * ((x[:, None] - a * x[None, :]) / sigma) ** 2) * w[None, :]
    rhs = norm * np.exp(-0.5 * (x / sigma) ** 2)
    g = np.linalg.solve(np.eye(len(x)) - K, rhs)
    mass = float(w @ g)
    r = 1.0 / (1.0 + mass)
    return r, r * float(w @ (x * x * g))


def threshold_law(a: float, sigma2: float, d: float) -> ThresholdLaw:
    """The stationary law of ``e⁺ = (a e + σ ξ) 1{|a e + σ ξ| < d}`` (see the module docstring).

    Parameters
    ----------
    a : float
        The error's one-step factor ``Φ_ii``.
    sigma2 : float
        The noise variance ``W_ii`` (> 0).
    d : float
        The reset level ``δ/√S`` (>= 0, finite).

    Returns
    -------
    ThresholdLaw

    Raises
    ------
    OptionError
        ``σ² <= 0``, ``d`` not finite, more than :data:`MAX_NYSTROM_NODES` nodes needed, or the two solves
        differing by more than :data:`FREDHOLM_TOL`.

    Examples
    --------
    A random walk with unit steps, reset when it leaves ``(−1.5, 1.5)``:

    >>> law = threshold_law(1.0, 1.0, 1.5)
    >>> round(law.rate, 4), round(law.second_moment, 4)
    (0.2185, 0.4776)
    """
    if not (math.isfinite(sigma2) and sigma2 > 0.0):
        raise OptionError(f"the noise variance of the threshold player's error must be > 0, got {sigma2!r}")
    if not (math.isfinite(d) and d >= 0.0):
        raise OptionError(f"the reset level must be a finite number >= 0, got {d!r}")
    if d == 0.0:
        return ThresholdLaw(1.0, 0.0, 0.0, 0)
    sigma = math.sqrt(sigma2)
    width = sigma / max(1.0, abs(a))
    panels = max(1, math.ceil(2.0 * d / width))
    fine_m = 2 * NODES_PER_PANEL
    if panels * fine_m > MAX_NYSTROM_NODES:
        raise OptionError(
            f"the exact route needs {panels * fine_m} Nystrom nodes for a reset level d = {d:.6g} of {d / sigma:.3g} "
            f"noise standard deviations (limit {MAX_NYSTROM_NODES})"
        )
    r0, m0 = _nystrom(a, sigma, d, panels, NODES_PER_PANEL)
    r1, m1 = _nystrom(a, sigma, d, panels, fine_m)
    err = max(abs(r1 - r0), abs(m1 - m0))
    if not err <= FREDHOLM_TOL * max(1.0, abs(m1)):
        raise OptionError(
            f"the Nystrom solves of the threshold law disagree by {err:.2g} (tolerance {FREDHOLM_TOL:g})"
        )
    return ThresholdLaw(r1, m1, err, panels * fine_m)


def transmits_every_step(policy: SchedulingPolicy) -> bool:
    """Whether ``policy`` transmits at every step whatever happens (``Bernoulli(0)``, ``Periodic(1)``, ``δ = 0``).

    Parameters
    ----------
    policy : SchedulingPolicy

    Returns
    -------
    bool
    """
    if isinstance(policy, Bernoulli):
        return policy.p == 0.0
    if isinstance(policy, Periodic):
        return policy.period == 1
    if isinstance(policy, Threshold):
        return policy.delta == 0.0
    return False


def exact_threshold_route(cm: CostModel, policy1: SchedulingPolicy, policy2: SchedulingPolicy) -> Any:
    """The exact :class:`~model.montecarlo.PolicyEstimate` of a scalar threshold player against one that transmits
    at every step, or ``None`` where this route does not apply or is out of reach.

    Parameters
    ----------
    cm : CostModel
    policy1, policy2 : SchedulingPolicy

    Returns
    -------
    PolicyEstimate or None
        ``exact=True``, ``method="fredholm"``; ``None`` where the route does not apply.

    Raises
    ------
    OptionError
        The route applies but is out of reach (:func:`threshold_law`: too many nodes, or the two solves
        disagree).
    """

    em = cm.error_model
    if em.n != 1:
        return None
    pols = (policy1, policy2)
    for i in (0, 1):
        pol, other = pols[i], pols[1 - i]
        if not (isinstance(pol, Threshold) and 0.0 < pol.delta < math.inf and transmits_every_step(other)):
            continue
        S = float(pol.weight_matrix(1, f"policy{i + 1}.weight")[0, 0])
        a, sigma2 = float(em.Phi[i, i]), float(em.W[i, i])
        law = threshold_law(a, sigma2, pol.delta / math.sqrt(S))
        rates = [1.0, 1.0]
        rates[i] = law.rate
        Sigma = np.zeros((2, 2))
        Sigma[i, i] = law.second_moment
        return _estimate(cm, policy1, policy2, Sigma, rates, law.error)
    return None


def _estimate(
    cm: CostModel,
    policy1: SchedulingPolicy,
    policy2: SchedulingPolicy,
    Sigma: np.ndarray,
    rates: list,
    error: float,
) -> PolicyEstimate:
    from .montecarlo import PolicyEstimate

    em = cm.error_model
    lam11, lam12, lam21, lam22, c = (float(v) for v in cm.theta)
    E = em.J_tilde_star + float(np.sum(em.Lambda_tilde * Sigma))
    r1, r2 = rates
    J1 = E + c * (lam11 * r1 + lam12 * r2)
    J2 = E - c * (lam21 * r1 + lam22 * r2)
    bound = error * (
        float(np.max(np.abs(em.Lambda_tilde))) + c * max(abs(lam11), abs(lam12), abs(lam21), abs(lam22))
    )
    return PolicyEstimate(
        policy1=policy1,
        policy2=policy2,
        J1=J1,
        J2=J2,
        J1_ci=(J1, J1),
        J2_ci=(J2, J2),
        estimation=E,
        rate1=r1,
        rate2=r2,
        rate1_ci=(r1, r1),
        rate2_ci=(r2, r2),
        Sigma=Sigma,
        exact=True,
        method="fredholm",
        error_bound=bound,
    )
