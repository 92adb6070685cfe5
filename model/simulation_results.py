"""What a simulation of the closed loop returns (:func:`model.simulate`): the costs and the kept paths.

:class:`SimulationResult` sets the simulated costs, rates and error covariance
beside the exact ones, with their intervals, and owns their ``format()`` and
``to_dict()``; :class:`Trajectories` holds the sampled paths when they are kept, and
:class:`TrajectoryRecorder` keeps them during the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .formatting import format_matrix
from .policies import SchedulingPolicy

__all__ = ["CONFIDENCE", "SimulationResult", "Trajectories", "TrajectoryRecorder"]

#: Confidence level of the intervals.
CONFIDENCE = 0.99


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Sampled paths of the closed loop (``paths × times × dimension`` arrays).

    Attributes
    ----------
    t : ndarray
        Sample times (seconds).
    x, xhat1, xhat2 : ndarray
        The state and each player's estimate of it.
    u1, u2 : ndarray
        The players' controls.
    t_sched : ndarray
        The scheduling instants (multiples of ``h``).
    transmit1, transmit2 : ndarray of bool
        At each scheduling instant, whether the player transmitted.
    """

    t: np.ndarray
    x: np.ndarray
    xhat1: np.ndarray
    xhat2: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    t_sched: np.ndarray
    transmit1: np.ndarray
    transmit2: np.ndarray

    @property
    def e1(self) -> np.ndarray:
        """Player 1's estimation error ``x − x̂1``."""
        return self.x - self.xhat1

    @property
    def e2(self) -> np.ndarray:
        """Player 2's estimation error ``x − x̂2``."""
        return self.x - self.xhat2

    def to_time_response(self, path: int = 0) -> Any:
        """One path as a ``control.TimeResponseData`` (states ``x, x̂1, x̂2``, inputs ``u1, u2``).

        The outputs are the states, so python-control's ``time_response_plot``
        and its indexing by label (``"x[0]"``, ``"xhat1[0]"``, ``"u1[0]"``) work
        on it.

        Parameters
        ----------
        path : int, optional
            Which sampled path (0 to ``paths − 1``; default the first).

        Returns
        -------
        control.TimeResponseData
            Times :attr:`t`; states and outputs ``x``, ``xhat1``, ``xhat2``
            stacked (``3n`` rows); inputs ``u1``, ``u2``.
        """
        import control

        n, m1, m2 = self.x.shape[2], self.u1.shape[2], self.u2.shape[2]
        states = np.concatenate([self.x[path], self.xhat1[path], self.xhat2[path]], axis=1).T
        inputs = np.concatenate([self.u1[path], self.u2[path]], axis=1).T
        names = (
            [f"x[{i}]" for i in range(n)]
            + [f"xhat1[{i}]" for i in range(n)]
            + [f"xhat2[{i}]" for i in range(n)]
        )
        return control.TimeResponseData(
            self.t,
            states,
            states,
            inputs,
            output_labels=names,
            state_labels=names,
            input_labels=[f"u1[{i}]" for i in range(m1)] + [f"u2[{i}]" for i in range(m2)],
            title=f"closed loop, path {path}",
        )


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Simulated costs, rates and error covariance beside the exact ones.

    Attributes
    ----------
    policy1, policy2 : SchedulingPolicy
        The players' scheduling policies.
    p, q : float
        Each player's probability of not transmitting averaged over its
        schedule's period, i.e. ``1 − rate``: a Bernoulli player's own ``p``
        (``q``), ``1 − 1/period`` for a periodic one.
    L : int
        The schedule's period in steps (the least common multiple of the
        players'; 1 for a Bernoulli pair).
    J1, J2 : float
        Exact costs (:meth:`model.CostModel.evaluate` for a Bernoulli pair,
        :meth:`model.CostModel.evaluate_policies` for any other).
    J1_mc, J2_mc : float
        Simulated costs: the time average of the running cost after the
        burn-in, plus the transmission costs at the simulated rates.
    J1_ci, J2_ci : tuple of float
        99 % confidence intervals (across paths, Student's t; by batch means
        over time when there are fewer than 10 paths, each batch a whole
        number of schedule periods).
    rate1, rate2 : float
        Simulated transmissions per step (expected ``policy1.rate`` and
        ``policy2.rate``; a periodic player's is exactly ``1/period``).
    Sigma_mc, Sigma : ndarray
        The mean, over the scheduling instants after the burn-in, of the outer
        products of the errors ``[x − x̂1; x − x̂2]`` just after the resets; and
        its exact value, the mean post-reset covariance over the schedule's
        period (``Σ∞`` for a Bernoulli pair).
    quadrature_order : str
        The bias of the running cost's trapezoid rule.
    ci_method : str
        How the intervals were computed: ``"across paths"`` or ``"batch means over time"``.
    horizon, burn_in, h : float
        Simulated time, the part of it discarded at the start, and the scheduling step (seconds).
    substeps, paths : int
        Fine steps per scheduling step, and independent paths.
    seed : int or None
    wall_time_s : float
    trajectories : Trajectories or None
        The kept paths (``keep_trajectories=True``).
    """

    policy1: SchedulingPolicy
    policy2: SchedulingPolicy
    p: float
    q: float
    J1: float
    J2: float
    J1_mc: float
    J2_mc: float
    J1_ci: tuple[float, float]
    J2_ci: tuple[float, float]
    rate1: float
    rate2: float
    Sigma_mc: np.ndarray
    Sigma: np.ndarray
    horizon: float
    burn_in: float
    h: float
    substeps: int
    paths: int
    seed: int | None
    wall_time_s: float
    L: int = 1
    quadrature_order: str = "O(dt^2), dt = h / substeps"
    ci_method: str = "across paths"
    trajectories: Trajectories | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The result as plain values (JSON-ready; the trajectories are left out).

        Returns
        -------
        dict
            Every attribute but ``trajectories``, the policies as their
            ``to_dict()``, matrices as nested lists and intervals as lists,
            plus ``expected_rate1 = policy1.rate``, ``expected_rate2 =
            policy2.rate`` and the ``confidence`` of the intervals.
        """
        return {
            "policy1": self.policy1.to_dict(),
            "policy2": self.policy2.to_dict(),
            "p": self.p,
            "q": self.q,
            "L": self.L,
            "J1": self.J1,
            "J2": self.J2,
            "J1_mc": self.J1_mc,
            "J2_mc": self.J2_mc,
            "J1_ci": list(self.J1_ci),
            "J2_ci": list(self.J2_ci),
            "rate1": self.rate1,
            "rate2": self.rate2,
            "expected_rate1": self.policy1.rate,
            "expected_rate2": self.policy2.rate,
            "Sigma_mc": self.Sigma_mc.tolist(),
            "Sigma": self.Sigma.tolist(),
            "horizon": self.horizon,
            "burn_in": self.burn_in,
            "h": self.h,
            "substeps": self.substeps,
            "paths": self.paths,
            "seed": self.seed,
            "confidence": CONFIDENCE,
            "ci_method": self.ci_method,
            "quadrature_order": self.quadrature_order,
            "wall_time_s": self.wall_time_s,
        }

    def format(self) -> str:
        """Exact and simulated values side by side.

        Returns
        -------
        str
            The policies and settings, each cost's exact value beside its
            simulated one and confidence interval (and whether it contains the
            exact value), the transmission rates beside the policies' rates,
            and both error covariances.
        """

        def row(name, a, mc, ci):
            inside = "inside" if ci[0] <= a <= ci[1] else "OUTSIDE"
            return (
                f"  {name}: analytic {a:.8g}   simulated {mc:.8g}   99% CI [{ci[0]:.8g}, {ci[1]:.8g}]"
                f"  ({inside})"
            )

        period = f"; schedule period L = {self.L} steps" if self.L > 1 else ""
        exact = "Sigma_inf" if self.L == 1 else "exact mean over the period"
        return "\n".join(
            [
                (
                    f"player 1: {self.policy1.label()}   player 2: {self.policy2.label()}   "
                    f"(p, q) = ({self.p:.10g}, {self.q:.10g}){period}"
                ),
                (
                    f"{self.paths} path(s) over {self.horizon:g} s, burn-in {self.burn_in:g} s, "
                    f"dt = h/{self.substeps} = {self.h / self.substeps:g} s, seed {self.seed}"
                ),
                row("J1", self.J1, self.J1_mc, self.J1_ci),
                row("J2", self.J2, self.J2_mc, self.J2_ci),
                (
                    f"  transmissions per step: player 1 {self.rate1:.6f} (expected {self.policy1.rate:.6f}), "
                    f"player 2 {self.rate2:.6f} (expected {self.policy2.rate:.6f})"
                ),
                "  error covariance after the resets, simulated:",
                format_matrix(self.Sigma_mc, "    "),
                f"  error covariance after the resets, {exact}:",
                format_matrix(self.Sigma, "    "),
                f"  wall time {self.wall_time_s:.2f} s",
            ]
            + (
                [
                    (
                        "  an analytic cost outside its interval: the running cost's trapezoid rule is biased "
                        f"by O(dt^2); a larger --substeps than {self.substeps} (or more paths) tells bias from chance"
                    )
                ]
                if not (
                    self.J1_ci[0] <= self.J1 <= self.J1_ci[1] and self.J2_ci[0] <= self.J2 <= self.J2_ci[1]
                )
                else []
            )
        )


class TrajectoryRecorder:
    """Keeps thinned trajectories of the first ``paths`` paths when asked (and does nothing otherwise).

    Parameters
    ----------
    on : bool
        Whether to keep anything.
    kept : int
        Fine-grid points kept per path (every ``thin``-th).
    paths : int
        Paths kept (the first ones of the simulation).
    n : int
        Dimension of the plant state.
    steps : int
        Scheduling steps of the run.
    thin : int
        Keep every ``thin``-th fine-grid point.
    saddle : model.riccati.SaddlePoint
        The controllers, for the controls of the kept paths.
    """

    def __init__(self, on: bool, kept: int, paths: int, n: int, steps: int, thin: int, saddle: Any) -> None:
        self.on, self.thin, self.n, self.s, self.paths = on, thin, n, saddle, paths
        if on:
            self.z = np.zeros((paths, kept, 3 * n))
            self.tx = np.zeros((2, paths, steps), dtype=bool)

    def fine(self, i: int, z: np.ndarray) -> None:
        """Keeps the state after fine step ``i`` (before the reset at a scheduling instant).

        Parameters
        ----------
        i : int
            The fine step.
        z : numpy.ndarray
            Every path's state ``[x; x̂1; x̂2]``, paths × 3n.
        """
        if self.on and i % self.thin == 0:
            self.z[:, i // self.thin] = z[: self.paths]

    def schedule(self, k: int, tx1: np.ndarray, tx2: np.ndarray) -> None:
        """Keeps who transmitted at scheduling instant ``k``.

        Parameters
        ----------
        k : int
            The scheduling step.
        tx1, tx2 : numpy.ndarray of bool
            Each path's transmission by player 1 and by player 2.
        """
        if self.on:
            self.tx[0, :, k], self.tx[1, :, k] = tx1[: self.paths], tx2[: self.paths]

    def result(self, h: float, dt: float) -> Trajectories | None:
        """The kept trajectories.

        Parameters
        ----------
        h : float
            Scheduling step.
        dt : float
            Fine step.

        Returns
        -------
        Trajectories or None
            ``None`` when nothing was kept.
        """
        if not self.on:
            return None
        n, z = self.n, self.z
        x, xh1, xh2 = z[..., :n], z[..., n : 2 * n], z[..., 2 * n :]
        t = np.arange(z.shape[1]) * dt * self.thin
        return Trajectories(
            t=t,
            x=x,
            xhat1=xh1,
            xhat2=xh2,
            u1=-xh1 @ self.s.K1.T,
            u2=xh2 @ self.s.K2.T,
            t_sched=np.arange(self.tx.shape[2]) * h,
            transmit1=self.tx[0],
            transmit2=self.tx[1],
        )
