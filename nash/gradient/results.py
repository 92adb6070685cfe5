"""Derivatives from one source, and the report that compares them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from model import OptionError

__all__ = [
    "DISCREPANCY_DEFINITION",
    "GRADIENT_KEYS",
    "SOURCES",
    "GradientReport",
    "SourceDerivatives",
    "discrepancy",
]

#: The sources, in the order they are reported.
SOURCES: tuple[str, ...] = ("ad", "structured", "truncated", "sylvester", "fd")

#: How :func:`discrepancy` compares two sources, in words (the reports quote it).
DISCREPANCY_DEFINITION = "max over entries k of |a_k - b_k| / max(1, |a_k|, |b_k|)"

#: The four partial derivatives, by name.
GRADIENT_KEYS = ("dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq")


@dataclass(frozen=True, eq=False)
class SourceDerivatives:
    """First and second derivatives of ``J1``, ``J2`` at one point, from one source.

    Attributes
    ----------
    source : str
        One of :data:`SOURCES`.
    label : str
        How the numbers were obtained (backend, ``t_p``, stencil).
    dJ1_dp, dJ1_dq, dJ2_dp, dJ2_dq : float
        The four partial derivatives.
    hess_J1, hess_J2 : ndarray
        2×2 Hessians, variables ordered ``(p, q)``.
    """

    source: str
    label: str
    dJ1_dp: float
    dJ1_dq: float
    dJ2_dp: float
    dJ2_dq: float
    hess_J1: np.ndarray
    hess_J2: np.ndarray

    @property
    def gradient(self) -> np.ndarray:
        """``[dJ1_dp, dJ1_dq, dJ2_dp, dJ2_dq]``."""
        return np.array([self.dJ1_dp, self.dJ1_dq, self.dJ2_dp, self.dJ2_dq])

    @property
    def hessians(self) -> np.ndarray:
        """Both Hessians stacked, shape (2, 2, 2)."""
        return np.stack([self.hess_J1, self.hess_J2])

    def to_dict(self) -> dict[str, float]:
        """The four partials, keyed by name.

        Returns
        -------
        dict
            :data:`GRADIENT_KEYS` → value.
        """
        return {k: float(v) for k, v in zip(GRADIENT_KEYS, self.gradient)}

    def hessian_dict(self) -> dict[str, list[list[float]]]:
        """Both Hessians as nested lists.

        Returns
        -------
        dict
            ``{"J1": [[..], [..]], "J2": [[..], [..]]}``.
        """
        return {"J1": self.hess_J1.tolist(), "J2": self.hess_J2.tolist()}


@dataclass(frozen=True, eq=False)
class GradientReport:
    """The derivatives of both costs at ``(p, q)`` from every source, compared.

    Attributes
    ----------
    p, q : float
        The point (probabilities of not transmitting).
    rho : float
        ``ρ(p, q) < 1``.
    J1, J2 : float
        Costs on the backend named by ``values``.
    values : str
        The backend of ``J1``, ``J2`` and of the finite differences: exact
        where it fits the game, else structured.
    truncation : int
        ``t_p`` of the ``"truncated"`` source.
    truncation_bound : float or None
        Bound on ``‖Σ∞ − Σ^(t_p)‖_F`` at the point (a bound on values; the
        derivatives' truncation error is of the same order times ``t_p``);
        ``None`` when that source was not run.
    fd_step, fd_hessian_step : float
        Finite-difference steps for gradients and Hessians.
    fd_stencil : dict
        ``{"gradient": {"p": kind, "q": kind}, "hessian": {...}}`` with kind
        ``"central"``, ``"forward"`` or ``"backward"``.
    sources : dict of str to SourceDerivatives
        Keyed by the names of :data:`SOURCES` that were run.
    not_run : dict of str to str
        The sources not run, each with why (too large for the game's ``n``).
    discrepancy, hessian_discrepancy : dict of str to float
        For every pair ``"a-b"`` of sources run, :func:`discrepancy` of their
        gradients (4 entries) and of their Hessians (8 entries).
    max_discrepancy, max_hessian_discrepancy : float
        The largest of each.
    """

    p: float
    q: float
    rho: float
    J1: float
    J2: float
    values: str
    truncation: int
    truncation_bound: float | None
    fd_step: float
    fd_hessian_step: float
    fd_stencil: dict[str, dict[str, str]]
    sources: dict[str, SourceDerivatives]
    not_run: dict[str, str]
    discrepancy: dict[str, float]
    hessian_discrepancy: dict[str, float]
    max_discrepancy: float
    max_hessian_discrepancy: float

    def __getitem__(self, source: str) -> SourceDerivatives:
        if source in self.not_run:
            raise OptionError(f"source {source!r} was not run: {self.not_run[source]}")
        try:
            return self.sources[source]
        except KeyError:
            raise OptionError(f"source must be one of {list(SOURCES)}, got {source!r}") from None

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready values: the point, each source's partials and Hessians, the discrepancies.

        Returns
        -------
        dict
        """
        out: dict[str, Any] = {
            "p": self.p,
            "q": self.q,
            "rho": self.rho,
            "admissible": True,
            "J1": self.J1,
            "J2": self.J2,
            "values": self.values,
            "t_p": self.truncation,
            "truncation_bound": self.truncation_bound,
            "fd_step": self.fd_step,
            "fd_hessian_step": self.fd_hessian_step,
            "fd_stencil": self.fd_stencil,
        }
        for name, d in self.sources.items():
            out[name] = d.to_dict()
        out["hessian"] = {name: d.hessian_dict() for name, d in self.sources.items()}
        out["not_run"] = dict(self.not_run)
        out["discrepancy"] = dict(self.discrepancy)
        out["max_discrepancy"] = self.max_discrepancy
        out["hessian_discrepancy"] = dict(self.hessian_discrepancy)
        out["max_hessian_discrepancy"] = self.max_hessian_discrepancy
        out["discrepancy_definition"] = DISCREPANCY_DEFINITION
        return out

    def format_header(self) -> str:
        """The point, the costs, the truncated source's bound and the finite-difference stencils.

        Returns
        -------
        str
        """
        st = self.fd_stencil
        return "\n".join(
            [
                f"(p, q) = ({self.p:g}, {self.q:g})   rho(p, q) = {self.rho:.10g}",
                f"J1 = {self.J1:.12g}   J2 = {self.J2:.12g}   ({self.values})",
                (
                    f"truncated source: t_p = {self.truncation}, "
                    f"||Sigma_inf - Sigma^(t_p)||_F <= {self.truncation_bound:.3e}"
                    if self.truncation_bound is not None
                    else f"truncated source: t_p = {self.truncation}, not run"
                ),
                (
                    f"finite differences: gradients step {self.fd_step:g} (p {st['gradient']['p']}, "
                    f"q {st['gradient']['q']}), Hessians step {self.fd_hessian_step:g} "
                    f"(p {st['hessian']['p']}, q {st['hessian']['q']})"
                ),
            ]
        )

    def format(self) -> str:
        """Human-readable tables of the derivatives and discrepancies.

        Returns
        -------
        str
        """
        w = max(len(d.label) for d in self.sources.values()) + 2
        head = "".join(f"{k:>20}" for k in GRADIENT_KEYS)
        lines = [f"  {'source':<{w}}{head}"]
        for d in self.sources.values():
            lines.append(f"  {d.label:<{w}}" + "".join(f"{v:>20.12g}" for v in d.gradient))
        for name, why in self.not_run.items():
            lines.append(f"  {name:<{w}}not run: {why}")
        lines.append("")
        cols = ("J1_pp", "J1_pq", "J1_qq", "J2_pp", "J2_pq", "J2_qq")
        lines.append(f"  {'Hessians':<{w}}" + "".join(f"{k:>16}" for k in cols))
        for d in self.sources.values():
            vals = [
                d.hess_J1[0, 0],
                d.hess_J1[0, 1],
                d.hess_J1[1, 1],
                d.hess_J2[0, 0],
                d.hess_J2[0, 1],
                d.hess_J2[1, 1],
            ]
            lines.append(f"  {d.label:<{w}}" + "".join(f"{v:>16.10g}" for v in vals))
        lines.append("")
        lines.append(f"  discrepancies ({DISCREPANCY_DEFINITION}):")
        lines.append(f"  {'pair':<22}{'gradients':>12}{'Hessians':>12}")
        for pair, g in self.discrepancy.items():
            lines.append(f"  {pair:<22}{g:>12.2e}{self.hessian_discrepancy[pair]:>12.2e}")
        lines.append(f"  {'max':<22}{self.max_discrepancy:>12.2e}{self.max_hessian_discrepancy:>12.2e}")
        return "\n".join(lines)


def discrepancy(a: np.ndarray, b: np.ndarray) -> float:
    """``max_k |a_k − b_k| / max(1, |a_k|, |b_k|)``: relative for large entries, absolute for small.

    Parameters
    ----------
    a, b : array_like
        Two sources' values, of the same size (flattened).

    Returns
    -------
    float

    Examples
    --------
    >>> from nash.gradient.results import discrepancy
    >>> round(discrepancy([100.0, 0.5], [101.0, 0.5 + 1e-3]), 6)    # 1/101, relative
    0.009901
    """
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    scale = np.maximum(1.0, np.maximum(np.abs(a), np.abs(b)))
    return float(np.max(np.abs(a - b) / scale))
