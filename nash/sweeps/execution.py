"""Where the chunks of a sweep run: in this process, a local process pool, or a Dask cluster.

Every executor takes the same tasks — ``(chunk number, points)`` solved by
:func:`nash.sweeps.continuation.run_chunk` — and yields results as they
finish, so the caller writes them at once: each point in this process, each
chunk from a pool or a cluster (a killed run loses at most the chunks that
were being solved, never one that came back).  The chunks do not depend
on the executor, so all three compute the same rows.

* :class:`InProcess` — one chunk after the other, here.
* :class:`ProcessPool` — ``workers`` processes of this machine.  On Linux
  they are forked (they inherit the graphs already built, and a script
  needs no ``if __name__ == "__main__"`` guard), or started from a fork
  server when the process runs threads a fork can deadlock (JAX, a Dask
  client; :func:`start_method`); other systems spawn them.  A worker that dies (killed, out of memory) breaks the
  pool; the pool is started again and the chunks that had not come back are
  sent again, each at most :data:`MAX_ATTEMPTS` times, after which its points
  are recorded as failed.
* :class:`DaskCluster` — a ``dask.distributed`` cluster given by the
  scheduler's address or by a ``Client``.  Dask itself re-runs the tasks of
  a worker that dies.  The workers must have ccgame installed (the same
  version): a task is this package's function, sent by reference.
"""

from __future__ import annotations

import concurrent.futures as cf
import gc
import itertools
import multiprocessing
import os
import re
import socket
import sys
import threading
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from model import CcgameError, Game
from model.parallel import ENV_WORKERS

from ..names import CONNECT_TIMEOUT_S
from .continuation import PointResult, SweepOptions, iter_chunk, run_chunk

__all__ = [
    "CONNECT_TIMEOUT_S",
    "IN_FLIGHT",
    "MAX_ATTEMPTS",
    "PR_SET_PDEATHSIG",
    "DaskCluster",
    "InProcess",
    "ProcessPool",
    "SweepError",
    "make_executor",
    "one_process_each",
    "start_method",
]

#: How many times a chunk is sent to a process pool before its points are recorded as failed.
MAX_ATTEMPTS = 3
#: Chunks submitted ahead per worker: enough to keep every worker busy, few enough that a grid of
#: millions of points is never held as tasks at once.
IN_FLIGHT = 4

Task = tuple[int, list[tuple[int, tuple[float, ...]]]]


class SweepError(CcgameError):
    """A sweep cannot run: no executor (an unreachable scheduler, dask missing), or a bad option."""


def failed_chunk(points: Sequence[tuple[int, tuple[float, ...]]], why: str) -> list[PointResult]:
    """Results that record every point of a chunk as failed, with the reason.

    Parameters
    ----------
    points : sequence of (int, tuple of float)
        The chunk's points.
    why : str
        The error recorded on each.

    Returns
    -------
    list of PointResult
    """
    return [PointResult(i, tuple(v), (), "failed", 0.0, error=why) for i, v in points]


class InProcess:
    """Chunks one after the other in this process, each point handed back as soon as it is solved."""

    description = "in-process"

    def run(
        self, game: Game, names: tuple[str, ...], tasks: Iterable[Task], options: SweepOptions
    ) -> Iterator[tuple[int, list[PointResult]]]:
        """Solve every task's chunk in turn, each point as soon as it is solved.

        Parameters
        ----------
        game : Game
            The game the sweep starts from.
        names : tuple of str
            The swept parameters.
        tasks : iterable of (int, list)
            ``(chunk number, points)``, consumed as they are submitted.
        options : SweepOptions
            How each point is solved.

        Yields
        ------
        (int, list of PointResult)
            A chunk number and results of its points, in the order they finish.
        """
        for cid, points in tasks:
            for point in iter_chunk(game, names, points, options):
                yield cid, [point]

    def map_tasks(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        """``[fn(*a) for a in args]`` here (the generic task interface, e.g. of :func:`model.montecarlo.monte_carlo_batch`).

        Parameters
        ----------
        fn : callable
        args : sequence of tuple

        Returns
        -------
        list
            The results in the order of ``args``.
        """
        return [fn(*a) for a in args]

    def close(self) -> None:
        """Nothing to release."""


#: ``prctl`` option (Linux): the signal a process receives when the thread that started it ends.
PR_SET_PDEATHSIG = 1


def one_process_each() -> None:
    """A pool worker's start: its own solves fork no copies (:mod:`model.parallel`), since the pool
    already gives every CPU a worker; and on Linux the worker ends with the process that started
    it, so that a sweep killed outright (``kill -9``, the kernel's out-of-memory killer) leaves no
    worker computing on (a forked worker shares the pool's pipes with the others, so it would not
    see them close)."""
    os.environ[ENV_WORKERS] = "1"
    if sys.platform.startswith("linux"):
        parent = os.getppid()
        try:
            import ctypes
            import signal

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):  # no libc to ask: the worker ends when its queue does
            return
        if os.getppid() != parent:  # the parent ended before the request took effect
            os._exit(1)


class ProcessPool:
    """Chunks on ``workers`` local processes, at most :data:`IN_FLIGHT` per worker submitted at a time.

    Parameters
    ----------
    workers : int
        Worker processes (at least 1).
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.method = start_method()
        self.description = f"process pool, {workers} worker{'s' if workers != 1 else ''}"
        self._pool: cf.ProcessPoolExecutor | None = None

    def _start(self) -> cf.ProcessPoolExecutor:
        context = multiprocessing.get_context(self.method)
        if self.method == "forkserver":
            context.set_forkserver_preload(["nash.sweeps.continuation"])
        self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=context, initializer=one_process_each)
        return self._pool

    def run(
        self, game: Game, names: tuple[str, ...], tasks: Iterable[Task], options: SweepOptions
    ) -> Iterator[tuple[int, list[PointResult]]]:
        """Solve every task's chunk on the pool, restarting a broken pool and sending its lost chunks again.

        Parameters
        ----------
        game : Game
            The game the sweep starts from.
        names : tuple of str
            The swept parameters.
        tasks : iterable of (int, list)
            ``(chunk number, points)``, consumed as they are submitted.
        options : SweepOptions
            How each point is solved.

        Yields
        ------
        (int, list of PointResult)
            A chunk number and results of its points, in the order they finish.
        """
        source = iter(tasks)
        retry: list[Task] = []  # chunks lost with a broken pool, to send again
        attempts: dict[int, int] = {}
        while True:
            pool = self._start()
            futures: dict[cf.Future, Task] = {}

            def top_up(pool: cf.ProcessPoolExecutor, futures: dict[cf.Future, Task]) -> None:
                while len(futures) < IN_FLIGHT * self.workers:
                    task = retry.pop() if retry else next(source, None)
                    if task is None:
                        return
                    attempts[task[0]] = attempts.get(task[0], 0) + 1
                    futures[pool.submit(run_chunk, game, names, task[1], options)] = task

            top_up(pool, futures)
            if not futures:
                self.close()
                return
            broken = False
            while futures and not broken:
                finished, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
                for fut in finished:
                    cid, points = futures.pop(fut)
                    try:
                        yield cid, fut.result()
                    except cf.process.BrokenProcessPool:
                        broken = True
                        retry.append((cid, points))
                    except Exception as exc:  # noqa: BLE001 - recorded in the rows; the sweep goes on
                        yield (
                            cid,
                            failed_chunk(points, f"internal error in a worker: {type(exc).__name__}: {exc}"),
                        )
                if not broken:
                    top_up(pool, futures)
            retry.extend(futures.values())  # whatever the broken pool still held
            self.close()
            for task in [t for t in retry if attempts[t[0]] >= MAX_ATTEMPTS]:
                retry.remove(task)
                yield (
                    task[0],
                    failed_chunk(
                        task[1],
                        f"a worker process died (killed or crashed) while solving "
                        f"this chunk, {MAX_ATTEMPTS} times",
                    ),
                )

    def map_tasks(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        """``fn(*a)`` for every ``a`` on the pool; the results in the order of ``args``.

        ``fn`` must be a module-level function (it is sent by reference).  A failure in a task is raised
        here, as it would be in this process.

        Parameters
        ----------
        fn : callable
        args : sequence of tuple

        Returns
        -------
        list
        """
        pool = self._start()
        try:
            futures = [pool.submit(fn, *a) for a in args]
            return [f.result() for f in futures]
        finally:
            self.close()

    def close(self) -> None:
        """Shut the pool down and wait for its processes.

        Waiting lets the pool's manager thread end, so that the next pool of
        this process still forks (:func:`start_method` counts running threads).
        """
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskCluster:
    """Chunks on a ``dask.distributed`` cluster, at most :data:`IN_FLIGHT` per worker thread submitted at a time.

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        The scheduler's address (``tcp://host:8786``) or a client (kept open on :meth:`close`).
    timeout : float, optional
        Seconds to wait for the scheduler (default :data:`CONNECT_TIMEOUT_S`).

    Raises
    ------
    SweepError
        dask.distributed is not installed, or the scheduler cannot be reached.
    """

    def __init__(self, scheduler: Any, timeout: float | None = None) -> None:
        timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
        try:
            from dask.distributed import Client
        except ImportError:
            raise SweepError(
                "a Dask scheduler was given but dask.distributed is not installed "
                "(pip install -e '.[cluster]')"
            ) from None
        self._own = not isinstance(scheduler, Client)
        if self._own:
            self.client = _connect(scheduler, timeout)
        else:
            self.client = scheduler
        workers = self.client.scheduler_info().get("workers", {})
        self.threads = max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))
        n = len(workers)
        self.description = (
            f"Dask cluster at {self.client.scheduler.address}, {n} worker{'s' if n != 1 else ''}"
        )

    def run(
        self, game: Game, names: tuple[str, ...], tasks: Iterable[Task], options: SweepOptions
    ) -> Iterator[tuple[int, list[PointResult]]]:
        """Solve every task's chunk on the cluster (the game scattered once; a failed task recorded as failed points).

        Parameters
        ----------
        game : Game
            The game the sweep starts from.
        names : tuple of str
            The swept parameters.
        tasks : iterable of (int, list)
            ``(chunk number, points)``, consumed as they are submitted.
        options : SweepOptions
            How each point is solved.

        Yields
        ------
        (int, list of PointResult)
            A chunk number and results of its points, in the order they finish.
        """
        from dask.distributed import as_completed

        game_future = self.client.scatter(game, broadcast=True)
        run_id = uuid.uuid4().hex
        source = iter(tasks)
        futures: dict[Any, Task] = {}

        def submit(task: Task) -> Any:
            fut = self.client.submit(
                run_chunk,
                game_future,
                names,
                task[1],
                options,
                pure=False,
                key=f"ccgame-sweep-{run_id}-chunk-{task[0]}",
            )
            futures[fut] = task
            return fut

        first = [submit(t) for t in itertools.islice(source, IN_FLIGHT * self.threads)]
        if not first:
            return
        queue = as_completed(first, loop=self.client.loop)
        try:
            for fut in queue:
                cid, points = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost or failed task: recorded, the sweep goes on
                    result = failed_chunk(
                        points,
                        f"the Dask task failed: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}",
                    )
                nxt = next(source, None)
                if nxt is not None:
                    queue.add(submit(nxt))
                yield cid, result
        finally:
            self.client.cancel(list(futures))

    def map_tasks(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        """``fn(*a)`` for every ``a`` on the cluster; the results in the order of ``args``.

        Parameters
        ----------
        fn : callable
            A function the workers can import (this package's).
        args : sequence of tuple

        Returns
        -------
        list
        """
        run_id = uuid.uuid4().hex
        futures = [
            self.client.submit(fn, *a, pure=False, key=f"ccgame-task-{run_id}-{k}")
            for k, a in enumerate(args)
        ]
        try:
            return self.client.gather(futures)
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        """Close the client if this executor opened it."""
        if self._own:
            self.client.close()


_ADDRESS = re.compile(r"^((tcp|tls|ws|wss|ucx)://)?\[?[A-Za-z0-9_.:-]+\]?:\d{1,5}$")


def _connect(address: Any, timeout: float) -> Any:
    """A ``Client`` of the scheduler at ``address``, or :class:`SweepError` within about ``timeout`` seconds.

    A closed port fails at once; a server that accepts the connection but does
    not speak Dask's protocol would keep ``Client`` waiting (or feed it
    garbage), so the connection runs in a thread with a deadline, and any
    failure of it is the same one-line error.
    """
    from dask.distributed import Client

    if not isinstance(address, str) or not _ADDRESS.match(address.strip()):
        raise SweepError(
            f"scheduler must be an address such as tcp://host:8786 or a dask.distributed Client, "
            f"got {address!r}"
        )
    address = address.strip()
    host, _, port = address.rpartition("://")[2].rpartition(":")
    why = f"cannot reach the Dask scheduler at {address} within {timeout:g} s"
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise SweepError(f"{why} ({exc.strerror or exc})") from None
    outcome: dict[str, Any] = {}

    def attempt() -> None:
        try:
            outcome["client"] = Client(address, timeout=f"{timeout}s", set_as_default=False)
        except BaseException as exc:  # noqa: BLE001 - any failure is the one error below
            outcome["error"] = exc

    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None  # a half-made Client complains as it is collected
    try:
        thread = threading.Thread(target=attempt, name="ccgame-dask-connect", daemon=True)
        thread.start()
        thread.join(timeout + 2.0)
        if thread.is_alive() or "client" not in outcome:
            exc = outcome.get("error")
            detail = (
                (" ".join(str(exc).split()) or type(exc).__name__)[:160]
                if exc is not None
                else "something listens there but does not answer as a Dask scheduler"
            )
            raise SweepError(f"{why} ({detail})")
        return outcome["client"]
    finally:
        gc.collect()
        sys.unraisablehook = hook


def start_method() -> str:
    """How a :class:`ProcessPool` starts its workers.

    ``"fork"`` on Linux unless the process runs something a fork can
    deadlock: other Python threads (a Dask client, a thread pool) or JAX,
    whose threads are its own; then ``"forkserver"``.  BLAS thread pools are
    not counted: they re-initialise in the child.  ``"spawn"`` on other
    systems.

    Returns
    -------
    {"fork", "forkserver", "spawn"}
    """
    if not sys.platform.startswith("linux"):
        return "spawn"
    others = [t for t in threading.enumerate() if t is not threading.main_thread() and not _benign(t)]
    return "forkserver" if others or "jax" in sys.modules else "fork"


def _benign(thread: threading.Thread) -> bool:
    # tqdm's monitor only wakes to refresh bars; a forked child never touches it.
    return type(thread).__name__ == "TMonitor"


def make_executor(workers: int | None, scheduler: Any) -> InProcess | ProcessPool | DaskCluster:
    """The executor for ``workers`` (0: in-process; ``None``: every core) or a Dask ``scheduler``.

    Parameters
    ----------
    workers : int or None
        Local worker processes; 0 runs in this process.
    scheduler : str or dask.distributed.Client or None
        A Dask cluster instead.

    Returns
    -------
    InProcess or ProcessPool or DaskCluster

    Raises
    ------
    SweepError
        Both given, a negative worker count, an unreachable scheduler, or dask missing.
    """
    if scheduler is not None:
        if workers is not None:
            raise SweepError(
                "give either workers (a local process pool) or scheduler (a Dask cluster), not both"
            )
        return DaskCluster(scheduler)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise SweepError(f"workers must be an integer >= 0 (0: in this process), got {workers!r}")
    return InProcess() if workers == 0 else ProcessPool(workers)
