"""The results of the Monte Carlo of scheduling policies: one pair's estimate, and a batch's samples.

:class:`PolicyEstimate` holds one pair's costs, rates and 99 % intervals, whether exact (the routes of
:mod:`model.periodic` and :mod:`model.threshold`) or simulated; :class:`MonteCarloBatch` holds the
per-path (or per-stretch) samples of a batch simulated with common random numbers
(:func:`model.montecarlo.monte_carlo_batch`), from which it forms each pair's estimate and the
difference of any two pairs' costs with its interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import OptionError
from .formatting import format_matrix
from .policies import SchedulingPolicy

__all__ = ["CONFIDENCE", "MonteCarloBatch", "PolicyEstimate"]

#: Confidence level of every interval.
CONFIDENCE = 0.99


def _interval(samples: np.ndarray) -> tuple[float, float]:
    """99 % Student-t interval of the mean of ``samples`` (last axis); a point when they are all equal."""
    from scipy.stats import t as student_t

    k = samples.shape[-1]
    mean = samples.mean(axis=-1)
    half = student_t.ppf(0.5 + CONFIDENCE / 2, k - 1) * samples.std(axis=-1, ddof=1) / math.sqrt(k)
    return float(mean - half), float(mean + half)


@dataclass(frozen=True, eq=False)
class PolicyEstimate:
    """The costs of one pair of scheduling policies: exact where a route exists, else by Monte Carlo.

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
    J1, J2 : float
        Both players' costs per step.
    J1_ci, J2_ci : tuple of float
        99 % intervals (a point ``(J, J)`` for an exact answer).
    estimation : float
        ``J̃* + E tr(Λ̃ e e')``: the part both costs share.
    rate1, rate2 : float
        Transmissions per step.
    rate1_ci, rate2_ci : tuple of float
    Sigma : ndarray
        The mean post-reset error covariance ``E e e'``.
    exact : bool
        Whether the numbers are the exact route's (:mod:`model.periodic`, :mod:`model.threshold`).
    method : str
        ``"open-loop exact"``, ``"fredholm"`` or ``"monte carlo"``.
    error_bound : float
        The exact route's estimated absolute error of ``E tr(Λ̃ e e')`` and the rates (0 for open loop);
        NaN for Monte Carlo.
    paths, steps, burn_in : int
        Monte Carlo sizes (0 for an exact answer).
    seed : int or None
    ci_method : str
    wall_time_s : float
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    J1: float
    J2: float
    J1_ci: tuple[float, float]
    J2_ci: tuple[float, float]
    estimation: float
    rate1: float
    rate2: float
    rate1_ci: tuple[float, float]
    rate2_ci: tuple[float, float]
    Sigma: np.ndarray
    exact: bool
    method: str
    error_bound: float = math.nan
    paths: int = 0
    steps: int = 0
    burn_in: int = 0
    seed: int | None = None
    ci_method: str = "exact"
    wall_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The estimate as JSON-ready values.

        Returns
        -------
        dict
            ``policy1``, ``policy2`` (their ``to_dict()``), ``J1``, ``J2``, ``J1_ci``, ``J2_ci`` (two-element
            lists), ``estimation``, ``rate1``, ``rate2``, ``rate1_ci``, ``rate2_ci``, ``Sigma``, ``exact``,
            ``method``, ``error_bound``, ``paths``, ``steps``, ``burn_in``, ``seed``, ``confidence``,
            ``ci_method``, ``wall_time_s``.
        """
        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "J1": self.J1,
            "J2": self.J2,
            "J1_ci": list(self.J1_ci),
            "J2_ci": list(self.J2_ci),
            "estimation": self.estimation,
            "rate1": self.rate1,
            "rate2": self.rate2,
            "rate1_ci": list(self.rate1_ci),
            "rate2_ci": list(self.rate2_ci),
            "Sigma": self.Sigma.tolist(),
            "exact": self.exact,
            "method": self.method,
            "error_bound": None if math.isnan(self.error_bound) else self.error_bound,
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "seed": self.seed,
            "confidence": CONFIDENCE,
            "ci_method": self.ci_method,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """The estimate as text, saying first whether it is exact or simulated.

        Returns
        -------
        str
        """
        head = f"player 1: {self.policy1.label()}   player 2: {self.policy2.label()}"
        if self.exact:
            how = {
                "fredholm": "EXACT (scalar threshold against a player that transmits every step: Fredholm "
                "equation of the stationary law, Nystrom with Gauss-Legendre nodes)",
                "open-loop exact": "EXACT (open-loop schedules: periodic Stein equation)",
            }.get(self.method, f"EXACT ({self.method})")
            bound = f"; estimated error {self.error_bound:.1e}" if self.error_bound > 0 else ""
            lines = [head, how + bound]

            def row(name: str, v: float, ci: tuple[float, float]) -> str:
                return f"{name} = {v:.12g}"
        else:
            lines = [
                head,
                (
                    f"SIMULATED (Monte Carlo on the error model): {self.paths} path(s) x {self.steps} steps after "
                    f"a burn-in of {self.burn_in}, seed {self.seed}; {CONFIDENCE:.0%} intervals {self.ci_method}"
                ),
            ]

            def row(name: str, v: float, ci: tuple[float, float]) -> str:
                return f"{name} = {v:.8g}   99% CI [{ci[0]:.8g}, {ci[1]:.8g}]"

        lines += [
            row("J1", self.J1, self.J1_ci) + "   (player 1 minimises)",
            row("J2", self.J2, self.J2_ci) + "   (player 2 maximises)",
            row("transmissions per step, player 1", self.rate1, self.rate1_ci),
            row("transmissions per step, player 2", self.rate2, self.rate2_ci),
            f"estimation part J~* + E tr(Lambda~ e e') = {self.estimation:.10g}",
            "mean post-reset error covariance E e e':",
            format_matrix(self.Sigma),
        ]
        if not self.exact:
            lines.append(f"wall time {self.wall_time_s:.2f} s")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class MonteCarloBatch:
    """Monte Carlo costs of a batch of policy pairs simulated with common random numbers.

    The samples are per path (or per stretch of time, see ``ci_method``), in the same order for every
    pair, so a difference of two pairs' samples is a sample of the difference of their costs.

    Attributes
    ----------
    pairs : tuple of (SchedulingPolicy, SchedulingPolicy)
    J1_samples, J2_samples : ndarray
        ``B × S`` samples of each pair's costs.
    rate_samples : ndarray
        ``B × 2 × S`` samples of both players' rates.
    estimation_samples : ndarray
        ``B × S`` samples of ``J̃* + tr(Λ̃ e e')``.
    Sigma : ndarray
        ``B × 2n × 2n`` mean post-reset error covariances.
    paths, steps, burn_in, block_paths : int
    seed : int
    ci_method : str
    wall_time_s : float
    """

    pairs: tuple
    J1_samples: np.ndarray
    J2_samples: np.ndarray
    rate_samples: np.ndarray
    estimation_samples: np.ndarray
    Sigma: np.ndarray
    paths: int
    steps: int
    burn_in: int
    block_paths: int
    seed: int
    ci_method: str
    wall_time_s: float

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def J1(self) -> np.ndarray:
        """Every pair's ``J1``."""
        return self.J1_samples.mean(axis=1)

    @property
    def J2(self) -> np.ndarray:
        """Every pair's ``J2``."""
        return self.J2_samples.mean(axis=1)

    def estimate(self, k: int) -> PolicyEstimate:
        """Pair ``k``'s costs, rates and intervals.

        Parameters
        ----------
        k : int
            The pair's index in the batch.

        Returns
        -------
        PolicyEstimate
        """
        pol1, pol2 = self.pairs[k]
        r = self.rate_samples[k]
        return PolicyEstimate(
            policy1=pol1,
            policy2=pol2,
            J1=float(self.J1_samples[k].mean()),
            J2=float(self.J2_samples[k].mean()),
            J1_ci=_interval(self.J1_samples[k]),
            J2_ci=_interval(self.J2_samples[k]),
            estimation=float(self.estimation_samples[k].mean()),
            rate1=float(r[0].mean()),
            rate2=float(r[1].mean()),
            rate1_ci=_interval(r[0]),
            rate2_ci=_interval(r[1]),
            Sigma=self.Sigma[k],
            exact=False,
            method="monte carlo",
            paths=self.paths,
            steps=self.steps,
            burn_in=self.burn_in,
            seed=self.seed,
            ci_method=self.ci_method,
            wall_time_s=self.wall_time_s,
        )

    def difference(self, k: int, j: int, player: int) -> tuple[float, tuple[float, float]]:
        """``J_player(pair k) − J_player(pair j)`` with its 99 % interval (common random numbers).

        Parameters
        ----------
        k, j : int
            Indices of two pairs of the batch.
        player : {1, 2}

        Returns
        -------
        (float, (float, float))
            The difference and its interval.
        """
        if player not in (1, 2):
            raise OptionError(f"player must be 1 or 2, got {player!r}")
        s = self.J1_samples if player == 1 else self.J2_samples
        d = s[k] - s[j]
        return float(d.mean()), _interval(d)

    def to_dict(self) -> dict[str, Any]:
        """The batch as JSON-ready values: ``pairs`` (each :meth:`PolicyEstimate.to_dict` without ``Sigma``)
        and the settings.

        Returns
        -------
        dict
        """
        rows = []
        for k in range(len(self)):
            d = self.estimate(k).to_dict()
            d.pop("Sigma")
            rows.append(d)
        return {
            "pairs": rows,
            "paths": self.paths,
            "steps": self.steps,
            "burn_in": self.burn_in,
            "block_paths": self.block_paths,
            "seed": self.seed,
            "confidence": CONFIDENCE,
            "ci_method": self.ci_method,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """One line per pair: policies, both costs with intervals, both rates.

        Returns
        -------
        str
        """
        lines = [
            (
                f"{len(self)} pair(s), {self.paths} path(s) x {self.steps} steps (burn-in {self.burn_in}), seed "
                f"{self.seed}, common random numbers; SIMULATED, {CONFIDENCE:.0%} intervals {self.ci_method}"
            )
        ]
        for k in range(len(self)):
            est = self.estimate(k)
            lines.append(
                f"  {est.policy1.label()} vs {est.policy2.label()}: J1 = {est.J1:.8g} "
                f"[{est.J1_ci[0]:.8g}, {est.J1_ci[1]:.8g}], J2 = {est.J2:.8g} [{est.J2_ci[0]:.8g}, "
                f"{est.J2_ci[1]:.8g}], rates {est.rate1:.5f}, {est.rate2:.5f}"
            )
        return "\n".join(lines)
