"""What a sweep reports: counts, times, where the rows went."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .continuation import PointResult

__all__ = ["SweepInterrupted", "SweepResult"]


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`nash.sweep`.

    Attributes
    ----------
    names, shape : tuple
        The swept parameters and the number of values of each.
    path : Path or None
        The CSV written (``None`` when the rows were kept in memory only).
    points : tuple of PointResult
        The points computed in this run, in the order they finished
        (empty when written to ``path``; read them back with
        :func:`nash.sweeps.read_rows`).
    n_points, n_skipped, n_computed : int
        Points on the grid, already in the file (``resume``), and computed now.
    n_certified, n_none, n_failed : int
        Of those computed: with at least one certified equilibrium, with
        none, and failed (invalid game at those values, an error).
    n_warm, n_cold : int
        Of those solved: continued from a neighbour, solved from scratch.
    wall_time_s : float
        Wall time of the run.
    executor : str
        Where the chunks ran (:mod:`nash.sweeps.execution`), in words.
    interrupted : bool
        Whether Ctrl-C stopped the run (the points finished are written).
    """

    names: tuple[str, ...]
    shape: tuple[int, ...]
    path: Path | None
    points: tuple[PointResult, ...]
    n_points: int
    n_skipped: int
    n_computed: int
    n_certified: int
    n_none: int
    n_failed: int
    n_warm: int
    n_cold: int
    wall_time_s: float
    executor: str
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        """Every point of the grid is in the file (or in :attr:`points`) and the run was not interrupted."""
        return not self.interrupted and self.n_skipped + self.n_computed == self.n_points

    @property
    def all_certified(self) -> bool:
        """Every point of the grid computed in this run has a certified equilibrium."""
        return self.complete and self.n_certified == self.n_computed

    def to_dict(self) -> dict[str, Any]:
        """The counts, times and where the rows went, as JSON-ready values (the points are not included).

        Returns
        -------
        dict
        """
        return {
            "names": list(self.names),
            "shape": list(self.shape),
            "path": None if self.path is None else str(self.path),
            "n_points": self.n_points,
            "n_skipped": self.n_skipped,
            "n_computed": self.n_computed,
            "n_certified": self.n_certified,
            "n_none": self.n_none,
            "n_failed": self.n_failed,
            "n_warm": self.n_warm,
            "n_cold": self.n_cold,
            "wall_time_s": self.wall_time_s,
            "executor": self.executor,
            "interrupted": self.interrupted,
            "complete": self.complete,
        }

    def format(self) -> str:
        """The grid, the counts of each kind of point, the time and where the rows went, as text.

        Returns
        -------
        str
        """
        grid = " x ".join(f"{n} ({k})" for n, k in zip(self.names, self.shape))
        lines = [f"sweep over {grid} = {self.n_points} points ({self.executor})"]
        if self.n_skipped:
            lines.append(f"  {self.n_skipped} points already done (resumed)")
        per = self.wall_time_s / self.n_computed if self.n_computed else 0.0
        lines.append(
            f"  {self.n_computed} points computed in {self.wall_time_s:.2f} s ({per * 1e3:.2f} ms a point): "
            f"{self.n_warm} continued from a neighbour, {self.n_cold} solved from scratch"
        )
        lines.append(
            f"  {self.n_certified} with a certified equilibrium, {self.n_none} with none, "
            f"{self.n_failed} failed (see the error column)"
        )
        if self.path is not None:
            lines.append(f"  rows in {self.path}")
        if self.interrupted:
            left = self.n_points - self.n_skipped - self.n_computed
            lines.append(f"  INTERRUPTED with {left} points left: run again with --resume to finish")
        return "\n".join(lines)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: every finished point is written; ``result`` says how far it got.

    Parameters
    ----------
    result : SweepResult
        The sweep so far (``interrupted`` true).
    """

    def __init__(self, result: SweepResult) -> None:
        super().__init__("sweep interrupted")
        self.result = result
