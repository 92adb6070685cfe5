"""What :meth:`model.costs.CostModel.evaluate` returns: the costs, ``ρ`` and ``Σ∞`` at one point, with its text and JSON forms."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .formatting import backend_label, format_matrix

__all__ = ["CostEvaluation"]


@dataclass(frozen=True)
class CostEvaluation:
    """Costs at one point ``(p, q)``.

    Outside the admissible set (``admissible`` false) the costs, ``Sigma`` and
    derivatives are NaN: there the series diverges and no value is meaningful.
    Inside it every value is finite (:meth:`~model.costs.CostModel.evaluate` raises
    :class:`~model.errors.NumericalRangeError` otherwise).

    Attributes
    ----------
    p, q : float
        The point.
    J1, J2 : float
        Player 1's cost (minimised) and player 2's (maximised).
    rho : float
        ``ρ(p, q)``; NaN where it was not found in the time given (see :attr:`rho_upper`).
    admissible : bool
        Whether ``ρ < 1``.
    Sigma : numpy.ndarray
        Σ∞(p, q), ``2n × 2n``.
    sigma : str
        The Σ∞ backend that computed it.
    truncation : int or None
        ``t_p`` of the truncated backend, else ``None``.
    truncation_bound : float or None
        Bound on the truncated series' error (:func:`~model.truncation_bound`);
        ``None`` for the other backends.
    grad_J1, grad_J2 : numpy.ndarray or None
        ``(∂Ji/∂p, ∂Ji/∂q)``, when derivatives were asked for.
    hess_J1, hess_J2 : numpy.ndarray or None
        The 2×2 Hessians in ``(p, q)``, when derivatives were asked for.
    rho_upper : float or None
        Where ``ρ`` was not found in the time given (:meth:`~model.costs.CostModel.evaluate` with
        ``rho_seconds``): a proved bound ``ρ ≤ rho_upper`` (``inf`` if none), and
        admissibility decided without ``ρ``; else ``None``.
    """

    p: float
    q: float
    J1: float
    J2: float
    rho: float
    admissible: bool
    Sigma: np.ndarray
    sigma: str
    truncation: int | None
    truncation_bound: float | None
    grad_J1: np.ndarray | None = None
    grad_J2: np.ndarray | None = None
    hess_J1: np.ndarray | None = None
    hess_J2: np.ndarray | None = None
    rho_upper: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The evaluation as JSON-ready values.

        Returns
        -------
        dict
            The fields by name, arrays as nested lists, non-finite numbers as
            ``None``; ``Sigma`` is ``None`` outside the admissible set.  ``policy1``,
            ``policy2``, ``rate1`` and ``rate2`` write the point as the pair of Bernoulli
            policies it is.  ``rho_converged`` says whether ``rho`` was found: where it was not,
            ``rho`` is ``None`` and ``rho_upper`` its proved bound (``None`` too when no bound was
            proved, :attr:`rho_upper` ``inf``).
        """

        def arr(x):
            return None if x is None else _nan_to_none(np.asarray(x).tolist())

        from .policies import Bernoulli

        return {
            "p": self.p,
            "q": self.q,
            # The same pair as the policy evaluations write it (model.periodic.PolicyEvaluation.to_dict).
            "policy1": {"kind": Bernoulli.kind, "p": self.p},
            "policy2": {"kind": Bernoulli.kind, "p": self.q},
            "rate1": 1.0 - self.p,
            "rate2": 1.0 - self.q,
            "J1": _num(self.J1),
            "J2": _num(self.J2),
            "rho": _num(self.rho),
            "rho_converged": self.rho_upper is None,
            "rho_upper": None if self.rho_upper is None else _num(self.rho_upper),
            "admissible": self.admissible,
            "sigma": self.sigma,
            "truncation": self.truncation,
            "truncation_bound": _num(self.truncation_bound),
            "Sigma": arr(self.Sigma) if self.admissible else None,
            "grad_J1": arr(self.grad_J1),
            "grad_J2": arr(self.grad_J2),
            "hess_J1": arr(self.hess_J1),
            "hess_J2": arr(self.hess_J2),
        }

    @property
    def backend_label(self) -> str:
        """The backend's name, with ``t_p`` for the truncated one (``"truncated(t_p=400)"``)."""
        return backend_label(self.sigma, self.truncation)

    def format(self, J_tilde_star: float | None = None) -> str:
        """The evaluation as text; outside the admissible set, says so instead of a cost.

        Parameters
        ----------
        J_tilde_star : float, optional
            ``J̃* = J* + φ(h)/h``, shown when given.

        Returns
        -------
        str
            ``ρ``, both costs, the truncation bound where there is one, and Σ∞.
        """
        if self.rho_upper is None:
            radius = f"rho(p, q) = {self.rho:.10g}"
        else:
            radius = (
                f"rho(p, q) <= {self.rho_upper:.6g} (a proved bound: the Perron root did not converge in the "
                "time given; admissibility was decided without it)"
            )
        lines = [f"p = {self.p:g}, q = {self.q:g}   {radius}"]
        if not self.admissible:
            lines.append(
                "NOT ADMISSIBLE: rho >= 1, the error covariance has no steady state; no cost is defined here."
            )
            return "\n".join(lines)
        lines.append(f"J1 = {self.J1:.12g}   (player 1 minimises)")
        lines.append(f"J2 = {self.J2:.12g}   (player 2 maximises)")
        if J_tilde_star is not None:
            lines.append(f"J~* = J* + phi(h)/h = {J_tilde_star:.12g}")
        if self.truncation_bound is not None:
            lines.append(f"truncation bound ||Sigma_inf - Sigma^(t_p)||_F <= {self.truncation_bound:.3e}")
        lines.append("Sigma_inf:")
        lines.append(format_matrix(self.Sigma))
        return "\n".join(lines)


def _num(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(x)


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, list):
        return [_nan_to_none(v) for v in obj]
    return _num(obj)
