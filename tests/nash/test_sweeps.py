"""Parameter sweeps: grid, continuation, executors, the resumable CSV."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from model import ParameterError, with_parameters
from nash import solve
from nash.sweeps import (
    SweepError,
    SweepFileError,
    SweepGrid,
    SweepInterrupted,
    SweepOptions,
    parse_values,
    read_rows,
    sweep,
)
from nash.sweeps.continuation import iter_chunk, run_chunk
from nash.sweeps.execution import DaskCluster, start_method
from tests.helpers import ROOT, SCALAR
from tests.reference import reference_equilibrium

GRID = ["lambda11=20:30:4", "lambda22=10:20:3"]


def rows_of(path):
    """Rows without the timing, sorted: what must agree between ways of running one sweep."""
    _, rows = read_rows(path)
    drop = ("wall_time_s",)
    return sorted(
        (tuple((k, v) for k, v in r.items() if k not in drop) for r in rows), key=lambda t: (t[0], t[1])
    )


def test_values_parse_in_both_forms_and_reject_malformed_text():
    assert parse_values("5:45:5") == (5.0, 15.0, 25.0, 35.0, 45.0)
    assert parse_values("1, 2.5,4") == (1.0, 2.5, 4.0)
    assert parse_values("3:3:1") == (3.0,)
    for bad, match in [
        ("5:45", "three fields"),
        ("5:45:0", "integer >= 1"),
        ("5:45:2.5", "integer >= 1"),
        ("a:2:3", "not a number"),
        ("1,,2", "not a number"),
        ("", "expected"),
        ("1:2:1", "count 1"),
        ("inf:2:3", "finite"),
    ]:
        with pytest.raises(ParameterError, match=match):
            parse_values(bad, "lambda11")


def test_grid_validates_names_and_visits_neighbours(scalar_game):
    g = SweepGrid.from_spec(scalar_game, {"lambda11": [1, 2, 3], "h": "0.01,0.02", "A[0,0]": [1.0, 1.5]})
    assert g.names == ("lambda11", "h", "A[0,0]") and g.shape == (3, 2, 2) and g.size == 12
    order = list(g.snake())
    assert sorted(order) == list(range(12))
    for a, b in itertools.pairwise(order):
        step = np.abs(np.subtract(g.multi_index(a), g.multi_index(b)))
        assert step.sum() == 1  # one step in one parameter
    assert [i for c in g.chunks(5) for i in c] == order
    with pytest.raises(ParameterError, match="unknown parameter 'lambda_11'; valid parameters are lambda11"):
        SweepGrid.from_spec(scalar_game, ["lambda_11=1:2:2"])
    with pytest.raises(ParameterError, match="given twice"):
        SweepGrid.from_spec(scalar_game, ["lambda11=1,2", "lambda11=3,4"])
    with pytest.raises(ParameterError, match="name=start:stop:count"):
        SweepGrid.from_spec(scalar_game, ["lambda11"])
    with pytest.raises(ParameterError, match="values repeat"):
        SweepGrid.from_spec(scalar_game, {"lambda22": [1, 1]})


def test_rows_are_the_equilibria_of_each_point(scalar_game):
    res = sweep(scalar_game, GRID, workers=0, progress=False)
    assert res.complete and res.all_certified and res.n_points == 12 and res.n_warm > 0
    grid = SweepGrid.from_spec(scalar_game, GRID)
    for pt in res.points:
        values = grid.point(pt.index)
        assert pt.values == tuple(values.values())
        cold = solve(with_parameters(scalar_game, values))
        assert len(cold.equilibria) == pt.n_equilibria == 1
        e = cold.equilibria[0]
        np.testing.assert_allclose(pt.equilibria[0], (e.p, e.q, e.J1, e.J2), rtol=1e-9, atol=1e-10)
    # Two interior points against the independent brute-force reference.
    for pt in res.points[1:3]:
        want = reference_equilibrium(with_parameters(scalar_game, grid.point(pt.index)))
        np.testing.assert_allclose(pt.equilibria[0][:2], want, atol=1e-6)


@pytest.mark.slow
def test_process_pool_and_a_dask_local_cluster_give_identical_rows(scalar_game, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sweep(scalar_game, GRID, tmp_path / "here.csv", workers=0, chunk_size=4, progress=False)
    sweep(scalar_game, GRID, tmp_path / "pool.csv", workers=2, chunk_size=4, progress=False)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc,
        distributed.Client(lc) as client,
    ):
        res = sweep(scalar_game, GRID, tmp_path / "dask.csv", scheduler=client, chunk_size=4, progress=False)
    assert "Dask cluster" in res.executor and res.all_certified
    here = rows_of(tmp_path / "here.csv")
    assert len(here) == 12
    assert rows_of(tmp_path / "pool.csv") == here
    assert rows_of(tmp_path / "dask.csv") == here


def test_a_point_where_the_game_is_invalid_is_recorded_and_the_sweep_goes_on(scalar_game, tmp_path):
    res = sweep(
        scalar_game, {"lambda11": [-1.0, 0.0, 25.0, 30.0]}, tmp_path / "s.csv", workers=0, progress=False
    )
    assert res.complete and res.n_failed == 2 and res.n_certified == 2 and not res.all_certified
    _, rows = read_rows(tmp_path / "s.csv")
    by = {r["index"]: r for r in rows}
    assert "lambda11 must be > 0" in by[0]["error"] and by[0]["start"] == "failed" and np.isnan(by[0]["p"])
    assert by[2]["certified"] and by[3]["certified"] and by[3]["error"] == ""


def test_an_existing_file_is_kept_and_another_sweep_is_not_resumed(scalar_game, tmp_path):
    out = tmp_path / "s.csv"
    sweep(scalar_game, {"lambda11": [20.0, 25.0]}, out, workers=0, progress=False)
    with pytest.raises(SweepFileError, match="exists; pass --resume"):
        sweep(scalar_game, {"lambda11": [20.0, 25.0]}, out, workers=0, progress=False)
    with pytest.raises(
        SweepFileError, match=r"different sweep: lambda11 has 2 values 20\.\.25 there, 3 values"
    ):
        sweep(scalar_game, {"lambda11": [20.0, 25.0, 30.0]}, out, workers=0, resume=True, progress=False)
    with pytest.raises(SweepFileError, match="different sweep: the game's lambda22 is 15.0 there, 16.0 here"):
        sweep(scalar_game.replace(lambda22=16.0), {"lambda11": [20.0, 25.0]}, out, workers=0, resume=True)
    with pytest.raises(SweepFileError, match="option sigma is 'exact-symbolic' there, 'truncated' here"):
        sweep(scalar_game, {"lambda11": [20.0, 25.0]}, out, workers=0, resume=True, sigma="truncated")
    done = sweep(scalar_game, {"lambda11": [20.0, 25.0]}, out, workers=0, resume=True, progress=False)
    assert done.n_skipped == 2 and done.n_computed == 0 and done.complete


_KILLED_RUN = """
import sys
from model import load_game
from nash.sweeps import sweep
sweep(load_game(sys.argv[1]), ["lambda11=10:40:16", "lambda22=10:40:16"], sys.argv[2], workers=0, chunk_size=4,
      overwrite=True, progress=False, continuation=False)
"""


@pytest.mark.slow
def test_resume_after_sigkill_completes_with_no_duplicate_or_partial_row(scalar_game, tmp_path):
    out = tmp_path / "s.csv"
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(_KILLED_RUN), str(SCALAR), str(out)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_text().count("\n") > 20:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # A torn last line, as a kill in the middle of a write leaves it, is dropped on resume.
    with open(out, "a") as f:
        f.write("999,0,12.0")
    res = sweep(
        scalar_game,
        ["lambda11=10:40:16", "lambda22=10:40:16"],
        out,
        workers=0,
        chunk_size=4,
        resume=True,
        progress=False,
        continuation=False,
    )
    assert res.complete and res.n_skipped >= 20 and res.n_skipped + res.n_computed == 256
    _, rows = read_rows(out)
    keys = [(r["index"], r["k"]) for r in rows]
    assert len(keys) == len(set(keys)) == 256 and {i for i, _ in keys} == set(range(256))
    assert all(r["certified"] for r in rows)
    assert out.read_text().endswith("\n") and out.read_text().count("\n") == 257
    fresh = sweep(
        scalar_game,
        ["lambda11=10:40:16", "lambda22=10:40:16"],
        tmp_path / "fresh.csv",
        workers=0,
        chunk_size=4,
        progress=False,
        continuation=False,
    )
    assert fresh.complete
    assert rows_of(out) == rows_of(tmp_path / "fresh.csv")


# Set at import, before any pool (or fork server) starts, so that every worker process sees it.
os.environ.setdefault("CCGAME_TEST_KILL_DIR", tempfile.mkdtemp(prefix="ccgame-kill-"))


def dies_once(game, names, points, options):
    """A chunk task whose worker is killed the first time any worker runs it (the marker file says)."""
    marker = os.path.join(os.environ["CCGAME_TEST_KILL_DIR"], "killed-once")
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return run_chunk(game, names, points, options)
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.slow
def test_a_killed_pool_worker_is_replaced_and_its_chunk_sent_again(scalar_game, tmp_path, monkeypatch):
    marker = Path(os.environ["CCGAME_TEST_KILL_DIR"]) / "killed-once"
    marker.unlink(missing_ok=True)
    # The pool is handed this module's function instead (workers import it by name).
    monkeypatch.setattr("nash.sweeps.execution.run_chunk", dies_once)
    res = sweep(scalar_game, GRID, tmp_path / "s.csv", workers=2, chunk_size=4, progress=False)
    assert marker.exists() and res.complete and res.all_certified
    assert len({r["index"] for r in read_rows(tmp_path / "s.csv")[1]}) == 12


def test_ctrl_c_keeps_every_finished_point(scalar_game, tmp_path, monkeypatch):
    """In-process, every point is written as it is solved: Ctrl-C in the middle of a chunk keeps those before it."""
    solved = {"n": 0}

    def interrupts(game, names, points, options):
        for point in iter_chunk(game, names, points, options):
            if solved["n"] == 6:
                raise KeyboardInterrupt
            solved["n"] += 1
            yield point

    monkeypatch.setattr("nash.sweeps.execution.iter_chunk", interrupts)
    with pytest.raises(SweepInterrupted) as exc:
        sweep(scalar_game, GRID, tmp_path / "s.csv", workers=0, chunk_size=4, progress=False)
    r = exc.value.result
    assert r.interrupted and r.n_computed == 6 and "INTERRUPTED" in r.format()
    assert len(read_rows(tmp_path / "s.csv")[1]) == 6


def test_an_unreachable_scheduler_is_one_error_within_the_timeout():
    pytest.importorskip("dask.distributed")
    t0 = time.monotonic()
    with pytest.raises(
        SweepError, match=r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1:9 within 1 s"
    ):
        DaskCluster("tcp://127.0.0.1:9", timeout=1.0)
    assert time.monotonic() - t0 < 15


def test_bad_options_are_one_line_errors(scalar_game, tmp_path):
    with pytest.raises(SweepError, match="not both"):
        sweep(scalar_game, GRID, workers=2, scheduler="tcp://127.0.0.1:9")
    with pytest.raises(SweepError, match="workers must be an integer >= 0"):
        sweep(scalar_game, GRID, workers=-1)
    with pytest.raises(ParameterError, match="grid must name at least one parameter"):
        sweep(scalar_game, {})
    with pytest.raises(SweepFileError, match="not a CSV written by ccgame sweep"):
        read_rows(SCALAR)


def test_continuation_follows_parameters_outside_the_graph(scalar_game):
    """h and A[0,0] rebuild the graphs at each point; the secant predictor still continues."""
    opts = SweepOptions()
    pts = [(i, (v,)) for i, v in enumerate(np.linspace(1.4, 1.6, 5))]
    out = run_chunk(scalar_game, ("A[0,0]",), pts, opts)
    assert [r.start for r in out] == ["cold"] + ["warm"] * 4
    for r in out:
        e = solve(with_parameters(scalar_game, {"A[0,0]": r.values[0]})).equilibria[0]
        np.testing.assert_allclose(r.equilibria[0][:2], (e.p, e.q), atol=1e-9)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is Linux's")
def test_the_pool_forks_only_a_process_without_threads_that_a_fork_can_deadlock(monkeypatch):
    import threading

    main = threading.main_thread()
    monkeypatch.delitem(sys.modules, "jax", raising=False)
    monkeypatch.setattr("nash.sweeps.execution.threading.enumerate", lambda: [main])
    assert start_method() == "fork"
    monkeypatch.setitem(sys.modules, "jax", sys)
    assert start_method() == "forkserver"
    monkeypatch.delitem(sys.modules, "jax")
    other = threading.Thread(target=lambda: None)
    monkeypatch.setattr("nash.sweeps.execution.threading.enumerate", lambda: [main, other])
    assert start_method() == "forkserver"


def test_a_grid_too_large_is_refused_before_any_value_is_made(scalar_game):
    t0 = time.monotonic()
    with pytest.raises(ParameterError, match="100000000 values; at most 10000000 grid points"):
        SweepGrid.from_spec(scalar_game, ["lambda11=5:45:100000000"])
    with pytest.raises(ParameterError, match="lambda22: 10000 values make a grid of 100000000 points"):
        SweepGrid.from_spec(scalar_game, ["lambda11=5:45:10000", "lambda22=1:2:10000"])
    assert time.monotonic() - t0 < 1.0


_TWO_POOLS = """
from model import load_game
from nash.sweeps import sweep
from nash.sweeps.execution import ProcessPool, start_method
game = load_game("examples/scalar.toml")
print(start_method())
sweep(game, {"lambda11": [20.0, 25.0]}, workers=1, progress=False)
print(ProcessPool(2).method)
"""


def test_two_pool_sweeps_in_a_row_both_fork():
    """The first pool is shut down completely, so its threads do not push the second off fork.

    Run in a fresh interpreter: this test process has other threads (JAX, Dask) by now.
    """
    proc = subprocess.run(
        [sys.executable, "-c", _TWO_POOLS],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["fork", "fork"]


@pytest.mark.slow
def test_a_server_that_is_not_a_dask_scheduler_is_one_error_within_the_timeout():
    pytest.importorskip("dask.distributed")
    import socket

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    try:
        t0 = time.monotonic()
        with pytest.raises(
            SweepError, match=f"127.0.0.1:{port} within 1 s .*does not answer as a Dask scheduler"
        ):
            DaskCluster(f"tcp://127.0.0.1:{port}", timeout=1.0)
        # It answers instead of hanging; the bound is loose because the machine may be loaded.
        assert time.monotonic() - t0 < 60
    finally:
        server.close()
    with pytest.raises(SweepError, match="scheduler must be an address such as tcp://host:8786"):
        DaskCluster("garbage", timeout=1.0)


def test_a_damaged_sweep_file_is_one_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "index,k,lambda11,p,q,J1,J2,certified,n_equilibria,start,wall_time_s,rejected,note,error\n"
        "zero,0,1.0,0.5,0.5,1,1,True,1,cold,0.1,0,,\n"
    )
    with pytest.raises(SweepFileError, match="line 2: not a row of ccgame sweep"):
        read_rows(bad)


def _ended(pid: int) -> bool:
    """Whether process ``pid`` has ended (gone, or a zombie not yet reaped)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_a_pool_worker_ends_with_the_sweep_that_started_it():
    """A sweep killed outright (kill -9) takes its pool's workers with it: a forked worker shares the
    pool's pipes with the others, so without the parent-death signal it would compute on, here
    sleep for a minute."""
    script = textwrap.dedent(
        """
        import concurrent.futures as cf, multiprocessing, os, time
        from nash.sweeps.execution import one_process_each
        pool = cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"), initializer=one_process_each)
        print(pool.submit(os.getpid).result(), flush=True)
        pool.submit(time.sleep, 60)
        time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        worker = int(proc.stdout.readline())
        assert not _ended(worker)
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 10.0
    while not _ended(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _ended(worker), "the pool's worker outlived the killed sweep"
