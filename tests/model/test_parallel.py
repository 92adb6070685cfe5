"""model.parallel: forked copies compute what a serial loop would, and every failure costs only time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import model.parallel as par
from model.errors import OptionError

pytestmark = pytest.mark.skipif(
    not hasattr(os, "fork") or os.uname().sysname == "Darwin", reason="no safe fork"
)


def threaded() -> bool:
    """Whether another thread is alive in this test process now (left by an earlier test in the same
    worker, a process pool's manager say): forked_map then runs serially, so this module's tests run
    in a fresh interpreter instead."""
    return threading.active_count() != 1


@pytest.fixture(autouse=True)
def two_workers(request, monkeypatch):
    monkeypatch.setenv(par.ENV_WORKERS, "2")
    if request.node.name == "test_this_module_in_a_fresh_process":
        if not threaded():
            pytest.skip("this process forks: the module's tests run here")
    elif threaded():
        pytest.skip(
            "another thread is alive in this test process: run by test_this_module_in_a_fresh_process"
        )


def test_this_module_in_a_fresh_process():
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", __file__],
        capture_output=True,
        check=False,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "skipped" not in out.stdout.splitlines()[-1].replace("1 skipped", ""), out.stdout[-500:]


def _pid_and_square(x):
    return os.getpid(), x * x, np.full(3, float(x))


@pytest.mark.parametrize("count", [0, 1, 2, 7, 2 * par.QUEUE_ENTRIES + 5])
def test_results_are_those_of_a_serial_loop_in_order(count):
    items = list(range(count))
    got = par.forked_map(_pid_and_square, items)
    assert [g[1] for g in got] == [x * x for x in items]
    for x, g in zip(items, got):
        np.testing.assert_array_equal(g[2], np.full(3, float(x)))
    assert par.spare_cpus() == 1  # the token of the copy came back


def _barrier(path: Path):
    """A function for each process to call at every item: at its first, it waits until two processes
    have started (up to 30 s: on a loaded machine the copy may wait for a core), so that both take
    items whatever the scheduling."""
    seen = set()

    def wait() -> None:
        me = os.getpid()
        if me in seen:
            return
        seen.add(me)
        with open(path, "a") as fh:
            fh.write(f"{me}\n")
        deadline = time.monotonic() + 30.0
        while len(set(path.read_text().split())) < 2 and time.monotonic() < deadline:
            time.sleep(0.005)

    return wait


def test_two_processes_share_the_items(tmp_path):
    both = _barrier(tmp_path / "started")

    def fn(x):
        both()
        return os.getpid(), x

    got = par.forked_map(fn, range(40))
    assert [g[1] for g in got] == list(range(40))
    pids = {g[0] for g in got}
    assert os.getpid() in pids and len(pids) == 2


def test_a_copy_killed_by_a_signal_gives_its_cpu_back(tmp_path):
    me = os.getpid()
    for k in range(3):
        both = _barrier(tmp_path / f"started{k}")

        def fn(x, both=both):
            both()  # the copy takes an item, then dies on it
            if os.getpid() != me:
                os.kill(os.getpid(), signal.SIGKILL)
            return x

        assert par.forked_map(fn, range(6)) == list(range(6))
        assert par.spare_cpus() == 1


def test_one_worker_forks_nothing(monkeypatch):
    monkeypatch.setenv(par.ENV_WORKERS, "1")
    got = par.forked_map(lambda x: os.getpid(), range(10))
    assert set(got) == {os.getpid()}


def test_a_thread_alive_makes_it_serial():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not par.can_fork()
        got = par.forked_map(lambda x: os.getpid(), range(10))
    finally:
        stop.set()
        t.join()
    assert set(got) == {os.getpid()}


def _fails_in_a_copy(parent: int):
    def fn(x):
        if os.getpid() != parent:
            raise RuntimeError("only in the copy")
        return os.getpid(), x

    return fn


def test_an_exception_in_a_copy_is_recomputed_in_the_parent():
    me = os.getpid()
    got = par.forked_map(_fails_in_a_copy(me), range(30))
    assert got == [(me, x) for x in range(30)]
    assert par.spare_cpus() == 1


def test_a_copy_killed_by_a_signal_is_recomputed_in_the_parent():
    me = os.getpid()

    def fn(x):
        if os.getpid() != me:
            os.kill(os.getpid(), signal.SIGKILL)
        return x + 1

    assert par.forked_map(fn, range(20)) == [x + 1 for x in range(20)]


def test_a_result_that_cannot_be_pickled_is_recomputed_in_the_parent():
    me = os.getpid()
    got = par.forked_map(lambda x: (lambda: x) if os.getpid() != me else x, range(12))
    assert got == list(range(12))


def test_an_exception_in_the_parent_propagates_and_leaves_no_child(tmp_path):
    me = os.getpid()
    both = _barrier(tmp_path / "started")

    def fn(x):
        both()
        if os.getpid() == me:
            raise ValueError("in the parent")
        time.sleep(0.01)
        return x

    with pytest.raises(ValueError, match="in the parent"):
        par.forked_map(fn, range(40))
    with pytest.raises(ChildProcessError):
        os.waitpid(-1, os.WNOHANG)  # every copy was reaped
    assert par.spare_cpus() == 1


def test_nested_maps_are_right_and_never_compute_on_more_processes_than_workers(tmp_path):
    log = tmp_path / "log"

    def inner(y):
        t0 = time.monotonic()
        time.sleep(0.02)
        with open(log, "a") as fh:
            fh.write(f"{t0} {time.monotonic()}\n")
        return y

    def outer(x):
        return sum(par.forked_map(inner, range(6))) * x

    assert par.forked_map(outer, range(6)) == [15 * x for x in range(6)]
    assert par.spare_cpus() == 1
    spans = [tuple(map(float, line.split())) for line in log.read_text().splitlines()]
    assert len(spans) == 36
    events = sorted([(a, 1) for a, _ in spans] + [(b, -1) for _, b in spans], key=lambda e: (e[0], e[1]))
    busy = peak = 0
    for _, step in events:
        busy += step
        peak = max(peak, busy)
    assert peak <= 2


def test_lent_cpus_are_the_spare_tokens_and_go_back():
    """Threads borrow what forked copies would: the one spare CPU of two workers, none inside it."""
    assert par.spare_cpus() == 1
    with par.lent_cpus(3) as got:
        assert got == 1 and par.spare_cpus() == 0
        with par.lent_cpus(1) as inner:
            assert inner == 0
    assert par.spare_cpus() == 1
    with par.lent_cpus(0) as got:
        assert got == 0
    with pytest.raises(RuntimeError, match="inside"), par.lent_cpus(1):
        raise RuntimeError("inside")
    assert par.spare_cpus() == 1


def test_run_in_threads_does_every_range_and_raises_a_threads_error():
    """Every range is done, no thread outlives the call, and an error in another thread is the call's."""
    done = []
    par.run_in_threads(lambda a, b: done.append((a, b)), [(0, 2), (2, 5), (5, 9)])
    assert sorted(done) == [(0, 2), (2, 5), (5, 9)]

    def fails_away_from_the_caller(a, b):
        if a > 0:
            raise MemoryError(f"no room for {a}..{b}")

    alive = threading.active_count()
    with pytest.raises(MemoryError, match="no room for 2..5"):
        par.run_in_threads(fails_away_from_the_caller, [(0, 2), (2, 5)])
    assert threading.active_count() == alive


def test_one_worker_lends_no_cpu(monkeypatch):
    monkeypatch.setenv(par.ENV_WORKERS, "1")
    with par.lent_cpus(4) as got:
        assert got == 0


def test_workers_reads_the_environment(monkeypatch):
    monkeypatch.setenv(par.ENV_WORKERS, "3")
    assert par.workers() == 3
    monkeypatch.setenv(par.ENV_WORKERS, "1000")
    assert par.workers() == par.MAX_WORKERS
    monkeypatch.delenv(par.ENV_WORKERS)
    assert 1 <= par.workers() <= par.MAX_WORKERS


@pytest.mark.parametrize("text", ["0", "-2", "two", "1.5"])
def test_a_bad_worker_count_is_one_line_naming_the_variable(monkeypatch, text):
    monkeypatch.setenv(par.ENV_WORKERS, text)
    with pytest.raises(
        OptionError, match=rf"CCGAME_WORKERS must be a whole number of processes >= 1, got '{text}'"
    ):
        par.workers()


def _pid_and_clock(x):
    from model.pace import running_clock

    time.sleep(0.02)  # long enough that the copy takes items too
    return os.getpid(), running_clock() is not None


def test_forked_copies_stop_the_clock_the_parent_paces_the_loop():
    """A copy inherits the command's clock, and stops it: a refusal raised in a copy would be lost
    (its items are computed again in the parent), so only the parent's loop is paced."""
    from model.pace import running_clock, start_clock, stop_clock

    start_clock(limit=1e6)
    try:
        got = par.forked_map(_pid_and_clock, list(range(12)))
        assert running_clock() is not None  # the parent's clock runs on
    finally:
        stop_clock()
    mine = os.getpid()
    assert {running for pid, running in got if pid == mine} == {True}
    assert any(pid != mine for pid, _ in got) and {running for pid, running in got if pid != mine} == {False}
