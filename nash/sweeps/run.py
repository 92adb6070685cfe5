"""``sweep``: the equilibria over a grid of parameters, from one machine to a Dask cluster."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from model import Game, OptionError
from model.progress import progress_bar
from model.sigma import make_sigma_backend, resolve_sigma
from model.validation import check_int, check_positive

from ..certificate import DEFAULT_GAIN_RTOL
from .continuation import PointResult, SweepOptions
from .execution import make_executor
from .grid import SweepGrid
from .results import SweepInterrupted, SweepResult
from .store import SweepFile

__all__ = ["sweep"]


def sweep(
    game: Game,
    grid: SweepGrid | Mapping[str, Any] | Sequence[str],
    out: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    overwrite: bool = False,
    chunk_size: int | None = None,
    sigma: str = "auto",
    truncation: int | None = None,
    screen: int | None = None,
    rtol: float = DEFAULT_GAIN_RTOL,
    continuation: bool = True,
    continued_certificates: bool = True,
    progress: bool | None = None,
) -> SweepResult:
    """Certified equilibria at every point of a grid of game parameters.

    Parameters
    ----------
    game : Game
        The game at which the swept parameters take the grid's values.
    grid : SweepGrid, mapping or list of str
        ``{"lambda11": [5, 10, ...], "lambda22": "5:45:41"}`` or
        ``["lambda11=5:45:41", "lambda22=5:45:41"]`` (see
        :mod:`nash.sweeps.grid`); parameters by name as in
        :func:`model.parameter_names`.
    out : path, optional
        CSV to write the rows to as points finish (see
        :mod:`nash.sweeps.store`); ``None`` keeps them in
        :attr:`SweepResult.points`.
    workers : int, optional
        Local processes (default: every core); ``0`` runs in this process.
    scheduler : str or dask.distributed.Client, optional
        A Dask cluster instead of local processes (``"tcp://host:8786"``).
    resume : bool
        Continue the sweep already in ``out``: finished points are skipped.
    overwrite : bool
        Replace an existing ``out``.
    chunk_size : int, optional
        Neighbouring points per task (default 64).  Each chunk starts with a
        cold solve; the chunks, and so the rows, do not depend on where they run.
    sigma, truncation, screen, rtol
        As in :func:`nash.solve`, at every point (``"auto"`` is resolved once, from the game's size).
    continuation : bool
        Continue equilibria from the previous point (default); ``False``
        solves every point from scratch.
    continued_certificates : bool
        Continue each certificate's deviation searches from the previous point's scans
        where the continuation's bound allows (default; see
        :func:`nash.certificate.continued_certificate`); ``False`` scans every deviation in
        full.  The ``certificate`` column says which ran.
    progress : bool, optional
        A progress bar with the time left, on stderr (default: when stderr is a terminal).

    Returns
    -------
    SweepResult
        Counts of each kind of point, where the rows went, the time.

    Raises
    ------
    ParameterError
        Unknown parameter, malformed values.
    SweepFileError, OutputError
        ``out`` exists (without ``resume``/``overwrite``), is from another sweep, or cannot be written.
    SweepError
        Unreachable scheduler, dask missing, bad ``workers``.
    SweepInterrupted
        Ctrl-C: finished points are written; ``.result`` says how far it got.

    Examples
    --------
    >>> from model import load_game
    >>> res = sweep(load_game("examples/scalar.toml"), ["lambda11=20:30:3"], workers=0)
    >>> res.n_certified, res.n_warm, res.n_cold
    (3, 2, 1)

    A grid written to a CSV as it goes, on every core:

    >>> res = sweep(load_game("examples/scalar.toml"), ["lambda11=5:45:5", "lambda22=5:45:5"],
    ...             "s.csv", overwrite=True)                          # doctest: +SKIP
    """
    t0 = time.perf_counter()
    g = grid if isinstance(grid, SweepGrid) else SweepGrid.from_spec(game, grid)
    options = _options(
        resolve_sigma(sigma, game.n, truncation),
        truncation,
        screen,
        rtol,
        continuation,
        continued_certificates,
    )
    if chunk_size is not None:
        chunk_size = check_int("chunk_size", chunk_size, 1)
    if resume and out is None:
        raise OptionError("resume needs out: the CSV file of the sweep to continue")
    executor = make_executor(workers, scheduler)
    try:
        store, done = (
            (None, set())
            if out is None
            else SweepFile.open(out, game, g, options.describe(), resume, overwrite)
        )
    except BaseException:
        executor.close()
        raise
    todo = g.size - len(done)
    tasks = _tasks(g, chunk_size, done)
    kept: list[PointResult] = []
    counts = dict.fromkeys(("computed", "certified", "none", "failed", "warm", "cold"), 0)
    bar = progress_bar(todo, progress, "pt", "sweep", dynamic_ncols=True, smoothing=0.1)
    interrupted = False
    try:
        for _, results in executor.run(game, g.names, tasks, options):
            if store is not None:
                store.append(results)
            else:
                kept.extend(results)
            for r in results:
                counts["computed"] += 1
                counts["failed" if r.error else "certified" if r.equilibria else "none"] += 1
                if r.start in ("warm", "cold"):
                    counts[r.start] += 1
            bar.update(len(results))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        executor.close()
        bar.close()
    result = SweepResult(
        names=g.names,
        shape=g.shape,
        path=None if store is None else store.path,
        points=tuple(kept),
        n_points=g.size,
        n_skipped=len(done),
        n_computed=counts["computed"],
        n_certified=counts["certified"],
        n_none=counts["none"],
        n_failed=counts["failed"],
        n_warm=counts["warm"],
        n_cold=counts["cold"],
        wall_time_s=time.perf_counter() - t0,
        executor=executor.description,
        interrupted=interrupted,
    )
    if interrupted:
        raise SweepInterrupted(result)
    return result


def _tasks(g: SweepGrid, chunk_size: int | None, done: set[int]) -> Iterator[tuple[int, list]]:
    """``(chunk number, [(index, values), ...])`` of the points not done yet, generated as needed."""
    for cid, chunk in enumerate(g.chunks(chunk_size)):
        points = [(i, tuple(g.point(i).values())) for i in chunk if i not in done]
        if points:
            yield cid, points


def _options(
    sigma: str,
    truncation: int | None,
    screen: int | None,
    rtol: float,
    continuation: bool,
    continued: bool = True,
) -> SweepOptions:
    backend = make_sigma_backend(sigma, truncation)
    return SweepOptions(
        sigma=backend.name,
        truncation=backend.truncation,
        screen=None if screen is None else check_int("screen", screen, 2),
        rtol=check_positive("rtol", rtol),
        continuation=bool(continuation),
        continued_certificates=bool(continued),
    )
