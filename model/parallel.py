"""Independent numeric work shared among forked copies of this process.

The structured Σ∞ solver runs on one BLAS thread (:mod:`model.blas`): at its sizes two threads
in one product gain little, and two Python threads running solves side by side gain about 1.2×
(measured on 2 cores).  Two *processes* gain about 1.85×.  A batch of points whose Σ∞ is wanted
at once — a screening grid, a best-response scan — is therefore split among copies of this
process made by ``fork``: each copy inherits every factorisation already computed, solves its
share, and sends the results back through a pipe.  :func:`forked_map` does that for any function
of one item; the parent computes a share too, and the copies take items from a common queue,
so that the costly ones (solves next to an edge of D take 30 times the others) spread out.

Forking is safe only where this process runs one thread (a copy inherits the calling thread
only, and any lock another thread held stays locked in it), so :func:`forked_map` runs serially
wherever another Python thread is alive (a Dask worker, a notebook kernel), where ``os.fork`` is
missing (Windows) or unsafe (macOS, whose system libraries do not support it), or where
:func:`workers` is 1.  A child that fails in any way — an exception, a signal, a result that
cannot be pickled — costs only time: the items it took are computed again in the parent.  The results
are the same as a serial run's, bit for bit (every copy runs the same code on the same data on
one BLAS thread).

Threads that release the GIL (the Monte Carlo's compiled loop) borrow the same CPUs through
:func:`lent_cpus`, so the loop's threads and the copies together never compute on more than
:func:`workers` (the Monte Carlo's thread that draws the random numbers runs beside them).

``$CCGAME_WORKERS`` sets the number of processes (1: no forking); by default it is the number of
CPUs this process may run on.  Sweep workers set it to 1 for themselves, so that a pool of them
does not fork again.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from .errors import OptionError
from .pace import stop_clock

__all__ = [
    "ENV_WORKERS",
    "FORK_MIN_N",
    "MAX_WORKERS",
    "QUEUE_ENTRIES",
    "can_fork",
    "forked_map",
    "lent_cpus",
    "run_in_threads",
    "spare_cpus",
    "workers",
]

T = TypeVar("T")
R = TypeVar("R")

#: The environment variable that sets :func:`workers`.
ENV_WORKERS = "CCGAME_WORKERS"
#: From this many states on, the package's batches of solves go to :func:`forked_map`; below, one
#: solve costs less than forking a copy of the process (about 10 ms).
FORK_MIN_N = 20
#: Processes at most, whatever the machine offers (each copy costs its own working memory).
MAX_WORKERS = 8
#: Entries of :func:`forked_map`'s queue at most (4 bytes each: one page, the smallest pipe
#: buffer); longer lists go in runs of consecutive items.
QUEUE_ENTRIES = 1024


def workers() -> int:
    """Processes :func:`forked_map` uses: ``$CCGAME_WORKERS``, else the CPUs available, at most :data:`MAX_WORKERS`.

    Returns
    -------
    int
        At least 1.

    Raises
    ------
    OptionError
        ``$CCGAME_WORKERS`` is set but is not a whole number >= 1.
    """
    text = os.environ.get(ENV_WORKERS)
    if text is not None and text.strip():
        try:
            value = int(text)
        except ValueError:
            value = 0
        if value < 1:
            raise OptionError(f"{ENV_WORKERS} must be a whole number of processes >= 1, got {text!r}")
        return min(value, MAX_WORKERS)
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_WORKERS))


def can_fork() -> bool:
    """Whether this process may fork copies of itself now: Linux-like, one thread alive.

    Returns
    -------
    bool
    """
    return hasattr(os, "fork") and sys.platform != "darwin" and threading.active_count() == 1


# The CPUs of this process tree, as tokens: every process that computes holds one, and the spare
# ones are bytes in a pipe that every copy inherits.  A forked_map takes spare tokens for the
# copies it starts (no token, no copy), a copy gives its token back when it leaves, and a parent
# lends its own while it waits for its copies.  So a forked_map inside a copy (a best response
# in a copy that prefetches its own scan) uses a CPU only when one is free, and the tree never
# computes on more than workers() processes at once.
_slots: tuple[int, int, int, int] | None = None  # (read end, write end, creator's pid, size)
_in_copy = False  # this process is a copy made by forked_map (it shares its parent's tokens)
_depth = 0  # forked_maps running in this process
_debt = 0  # tokens this process took back without finding one free (repaid before taking more)


def _pool() -> tuple[int, int]:
    """The token pipe, made by the first forked_map of a process tree (anew where ``workers()`` changed)."""
    global _slots, _debt
    size = workers()
    if _slots is not None and (_in_copy or _depth > 0 or (_slots[2] == os.getpid() and _slots[3] == size)):
        return _slots[0], _slots[1]
    if _slots is not None and _slots[2] == os.getpid():
        os.close(_slots[0])
        os.close(_slots[1])
    read, write = os.pipe()
    os.set_blocking(read, False)
    if size > 1:
        os.write(write, b"x" * (size - 1))
    _slots, _debt = (read, write, os.getpid(), size), 0
    return read, write


def _acquire(want: int) -> int:
    """Take up to ``want`` spare tokens without waiting; how many were taken."""
    global _debt
    read, _ = _pool()
    try:
        got = len(os.read(read, want + _debt)) if want + _debt > 0 else 0
    except BlockingIOError:
        got = 0
    repaid = min(got, _debt)
    _debt -= repaid
    return got - repaid


def _release(count: int) -> None:
    """Give ``count`` tokens back."""
    if count > 0:
        os.write(_pool()[1], b"x" * count)


def spare_cpus() -> int:
    """CPUs of this process tree that no process computes on now (the tokens in the pool).

    Returns
    -------
    int
        Between 0 and ``workers() - 1`` (more only where a copy was killed after giving its
        token back).
    """
    read, write = _pool()
    try:
        got = os.read(read, 4 * MAX_WORKERS)
    except BlockingIOError:
        got = b""
    if got:
        os.write(write, got)
    return len(got)


@contextlib.contextmanager
def lent_cpus(want: int) -> Iterator[int]:
    """Up to ``want`` CPUs of this process tree that no process computes on, for threads of this one.

    The CPUs are the same tokens :func:`forked_map` takes for its copies, so threads and copies
    together never compute on more than :func:`workers` CPUs; they go back when the block ends.

    Parameters
    ----------
    want : int
        CPUs wanted besides the calling thread's own.

    Yields
    ------
    int
        CPUs lent, between 0 and ``want`` (0 where :func:`workers` is 1 or none is free).
    """
    got = 0
    if want > 0 and workers() > 1:
        try:
            got = _acquire(want)
        except OSError:  # no pipe to be had (or none that does not block): no CPU to lend
            got = 0
    try:
        yield got
    finally:
        _release(got)


def run_in_threads(fn: Callable[[int, int], None], ranges: Sequence[tuple[int, int]]) -> None:
    """``fn(a, b)`` for every range, the first in this thread and each other in a thread of its own.

    For work that releases the GIL on disjoint parts of shared arrays (the Monte Carlo's runs of
    tiles).  Every thread is joined before it returns, so that no thread outlives the call (a
    later :func:`forked_map` may fork); the first error any of them raised is raised here.

    Parameters
    ----------
    fn : callable
        The work on one range.
    ranges : sequence of (int, int)
        The ranges.

    Returns
    -------
    None
    """
    failed: list[BaseException] = []

    def guarded(a: int, b: int) -> None:
        try:
            fn(a, b)
        except BaseException as exc:  # noqa: BLE001 - raised in the calling thread below
            failed.append(exc)

    threads = [threading.Thread(target=guarded, args=ab) for ab in ranges[1:]]
    for t in threads:
        t.start()
    try:
        if ranges:
            fn(*ranges[0])
    finally:
        for t in threads:
            t.join()
    if failed:  # a thread's part was not done: its error is the call's
        raise failed[0]


def forked_map(fn: Callable[[T], R], items: Sequence[T], processes: int | None = None) -> list[R]:
    """``[fn(x) for x in items]``, the items shared among ``processes`` copies of this process.

    The copies (the parent is one) take items one at a time from a common queue, a pipe of item
    numbers, so that a copy that drew a costly item takes fewer.  A copy is started only for a
    CPU that no other part of this process tree computes on (``forked_map`` inside a copy gets
    one only when another copy has finished or waits), so the tree never computes on more than
    :func:`workers` processes.  Runs serially where forking is not safe (:func:`can_fork`), with
    fewer than two items, with one process, or when no CPU is free.

    Parameters
    ----------
    fn : callable
        A function of one item whose result can be pickled.  It runs in the copies with the
        parent's state as it was at the call; what it changes there is lost.
    items : sequence
        The items.
    processes : int, optional
        Copies to use at most, the parent included (default :func:`workers`).

    Returns
    -------
    list
        ``fn(x)`` for every item, in order.  An exception ``fn`` raises in the parent
        propagates; one it raises in a copy makes the parent compute the items that copy took.
    """
    global _depth, _in_copy, _debt
    items = list(items)
    k = min(workers() if processes is None else int(processes), len(items))
    if k < 2 or not can_fork():
        return [fn(x) for x in items]
    spare = _acquire(k - 1)
    if spare == 0:
        return [fn(x) for x in items]
    # The queue holds at most QUEUE_ENTRIES numbers, each of a run of consecutive items; all are
    # in the pipe before the first copy starts (they fit in the smallest pipe buffer, one page),
    # so that the copies only read, and a read of 4 bytes takes exactly one number.
    size = -(-len(items) // QUEUE_ENTRIES)
    runs = [range(a, min(a + size, len(items))) for a in range(0, len(items), size)]
    queue_read, queue_write = os.pipe()
    os.write(queue_write, b"".join(r.to_bytes(4, "little") for r in range(len(runs))))
    os.close(queue_write)
    children: list[tuple[int, int]] = []  # (pid, read end of its results)
    _depth += 1
    try:
        for _ in range(spare):
            read, write = os.pipe()
            try:
                pid = os.fork()
            except OSError:  # no process to be had: the tokens go back, the parent computes
                os.close(read)
                os.close(write)
                break
            if pid == 0:  # the copy: compute, send, leave without running the parent's exit handlers
                code = 1
                try:
                    _in_copy, _depth, _debt = True, 0, 0
                    stop_clock()  # the parent paces the loop (model.pace); a copy's refusal would be lost
                    os.close(read)
                    done = [(i, fn(items[i])) for r in _take(queue_read) for i in runs[r]]
                    with os.fdopen(write, "wb") as out:
                        pickle.dump(done, out, protocol=pickle.HIGHEST_PROTOCOL)
                    code = 0
                finally:
                    try:
                        _release(1)
                    finally:
                        os._exit(code)
            os.close(write)
            children.append((pid, read))
        _release(spare - len(children))
        results: dict[int, Any] = {i: fn(items[i]) for r in _take(queue_read) for i in runs[r]}
        _release(1)  # this process only waits now: its CPU is lent
        for pid, read in children:
            for i, value in _receive(pid, read):
                results[i] = value
        children = []
        if _acquire(1) == 0:
            _debt += 1  # every token is in use elsewhere: repaid by a later _acquire
        # Items a failed copy took, and so never returned: computed here.
        return [results[i] if i in results else fn(items[i]) for i in range(len(items))]
    finally:
        _depth -= 1
        os.close(queue_read)
        for pid, read in children:  # left only when the parent itself raised
            _discard(pid, read)


def _take(queue: int):
    """Numbers from the shared queue until it is empty."""
    while True:
        data = os.read(queue, 4)
        while data and len(data) < 4:  # not on Linux, whose pipe reads of whole numbers are whole
            more = os.read(queue, 4 - len(data))
            if not more:
                return
            data += more
        if not data:
            return
        yield int.from_bytes(data, "little")


def _receive(pid: int, read: int) -> list:
    """A copy's ``(item number, result)`` pairs, none where it failed; the copy is reaped either way,
    and the token of a copy killed by a signal (which could not give it back) is given back here."""
    try:
        with os.fdopen(read, "rb") as inp:
            data = inp.read()
    except OSError:
        data = b""
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        _release(1)
    if not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0) or not data:
        return []
    try:
        got = pickle.loads(data)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError, ValueError):
        # a truncated or foreign stream: its items are recomputed
        return []
    return got if isinstance(got, list) else []


def _discard(pid: int, read: int) -> None:
    """Stop a copy whose results are no longer wanted and reap it (its token back if it was killed)."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        os.close(read)
    except OSError:
        pass
    try:
        _, status = os.waitpid(pid, 0)
    except ChildProcessError:
        return
    if os.WIFSIGNALED(status):
        _release(1)
