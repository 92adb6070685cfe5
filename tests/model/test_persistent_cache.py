"""The disk cache of built games: a warm load is the build, a bad entry is rebuilt, a bad directory is survived."""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from model import clear_caches, cost_model, discretize, saddle_point, with_parameters
from model.cache import CACHE, disk_cache_info
from model.persistent import ENV_DIR, ENV_MAX_MB, ENV_OFF, SUFFIX, CacheWarning, DiskCache
from nash import solve
from nash.best_response import best_response
from tests.helpers import ROOT, SCALAR
from tests.reference import reference

#: Agreement of numbers read from the cache with freshly built ones (they are the same arithmetic).
WARM_RTOL = 1e-14
#: Versions a test's own DiskCache writes with (no import of CasADi or NumPy needed to name an entry).
TEST_VERSIONS = {"ccgame": "test", "casadi": "test"}


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """An empty cache directory in force for the test, and empty in-memory caches."""
    d = tmp_path / "cache"
    monkeypatch.setenv(ENV_DIR, str(d))
    monkeypatch.delenv(ENV_OFF, raising=False)
    clear_caches()
    yield d
    clear_caches()


def _entries(d) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.endswith(SUFFIX)) if d.exists() else []


def _numbers(game) -> dict[str, np.ndarray]:
    """Everything a solve and an evaluation report, as arrays."""
    result = solve(game)
    eqs = np.array([[e.p, e.q, e.J1, e.J2] for e in result.equilibria])
    ev = cost_model(game).evaluate(0.4, 0.5, derivatives=True)
    br = best_response(game, 1, 0.5)
    return {
        "equilibria": eqs,
        "evaluation": np.concatenate([[ev.J1, ev.J2], ev.Sigma.ravel(), ev.grad_J1, ev.grad_J2]),
        "hessians": np.concatenate([ev.hess_J1.ravel(), ev.hess_J2.ravel()]),
        "best_response": np.array([br.x]),
        "P": saddle_point(game).P,
        "Phi": discretize(game).Phi,
    }


def _fields(obj) -> dict:
    return {k: (type(v), np.asarray(v).shape, np.asarray(v).tolist()) for k, v in obj.__dict__.items()}


def test_a_warm_load_gives_the_numbers_of_a_build(cache_dir, scalar_game):
    with CACHE.disk.disabled():
        built = _numbers(scalar_game)
        models = _fields(saddle_point(scalar_game)), _fields(discretize(scalar_game))
    assert _entries(cache_dir) == []  # switched off: nothing written
    clear_caches()
    cold = _numbers(scalar_game)  # builds and writes
    written = _entries(cache_dir)
    assert len(written) >= 5
    clear_caches()
    warm = _numbers(scalar_game)  # reads
    graphs = cost_model(scalar_game).graphs
    # Read, not built: the symbolic expressions the graphs are built from were never made.
    assert "symbols" not in graphs.__dict__
    assert _entries(cache_dir) == written
    # The saddle point and the error model read back are the built ones, field by field, type by type.
    assert (_fields(saddle_point(scalar_game)), _fields(discretize(scalar_game))) == models
    assert not discretize(scalar_game).Phi.flags.writeable
    for name in built:
        np.testing.assert_allclose(cold[name], built[name], rtol=WARM_RTOL, atol=0, err_msg=name)
        np.testing.assert_allclose(warm[name], built[name], rtol=WARM_RTOL, atol=0, err_msg=name)
    # And the numbers are the model's: the independent reference's costs at the evaluated point.
    np.testing.assert_allclose(warm["evaluation"][:2], reference(scalar_game).costs(0.4, 0.5), rtol=1e-9)


def test_games_differing_only_in_prices_share_the_entries(cache_dir, scalar_game):
    solve(scalar_game)
    written = _entries(cache_dir)
    clear_caches()
    solve(with_parameters(scalar_game, {"lambda11": 30.0}))
    assert _entries(cache_dir) == written


def _spoil(path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "corrupt":
        k = len(data) - 10
        path.write_bytes(data[:k] + bytes([data[k] ^ 0xFF]) + data[k + 1 :])
    else:  # foreign: a whole entry, written by another version, at this entry's name
        foreign = DiskCache(versions={**CACHE.disk.versions, "casadi": "0.0.0"})
        head_end = data.index(b"\n", data.index(b"\n") + 1) + 1
        payload = data[head_end:]
        kind = json.loads(data[data.index(b"\n") + 1 : head_end])["kind"]
        path.write_bytes(foreign.header(kind, payload) + payload)


@pytest.mark.parametrize("how", ["truncated", "corrupt", "foreign"])
def test_a_spoilt_entry_is_discarded_and_rebuilt(cache_dir, scalar_game, how):
    before = solve(scalar_game).equilibria[0]
    names = _entries(cache_dir)
    for name in names:
        _spoil(cache_dir / name, how)
        assert CACHE.disk.load("functions", b"?") is None  # a miss stays a miss
    clear_caches()
    after = solve(scalar_game).equilibria[0]
    assert (after.p, after.q, after.J1) == (before.p, before.q, before.J1)
    # Every spoilt entry was replaced by a whole one of this version.
    assert _entries(cache_dir) == names
    for name in names:
        data = (cache_dir / name).read_bytes()
        kind = json.loads(data[data.index(b"\n") + 1 : data.index(b"\n", data.index(b"\n") + 1)])["kind"]
        assert CACHE.disk.verified(kind, data) is not None


def test_the_checks_refuse_every_spoilt_entry(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_DIR, str(tmp_path))
    disk = DiskCache(versions=TEST_VERSIONS)
    assert disk.store("functions", b"k", b"payload" * 100)
    path = disk.path("functions", b"k")
    assert disk.load("functions", b"k") == b"payload" * 100
    other = disk.path("arrays", b"k")
    other.write_bytes(path.read_bytes())
    assert disk.load("arrays", b"k") is None  # an entry of another kind under this name is not trusted...
    assert not other.exists()  # ... and is deleted
    for spoilt in [b"", b"garbage", disk.header("functions", b"x" * 700) + b"x" * 699]:
        path.write_bytes(spoilt)
        assert disk.load("functions", b"k") is None and not path.exists()
    assert DiskCache(versions={"ccgame": "other"}).path("functions", b"k") != path


def test_an_unwritable_directory_works_without_the_cache_and_warns_once(tmp_path, monkeypatch, scalar_game):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(ENV_DIR, str(blocker / "cache"))  # mkdir fails, even for root
    monkeypatch.setattr(CACHE, "disk", DiskCache())
    clear_caches()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = solve(scalar_game).equilibria[0]
        clear_caches()
        second = solve(with_parameters(scalar_game, {"h": 0.02})).equilibria[0]
    cache_warnings = [w for w in caught if issubclass(w.category, CacheWarning)]
    assert len(cache_warnings) == 1 and "cannot be written" in str(cache_warnings[0].message)
    assert first.certified and second.certified
    clear_caches()


def test_a_full_disk_works_without_the_cache_and_warns_once(tmp_path, monkeypatch):
    import errno
    import tempfile

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setenv(ENV_DIR, str(tmp_path))
    monkeypatch.setattr(tempfile, "mkstemp", full)
    disk = DiskCache(versions=TEST_VERSIONS)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert not disk.store("functions", b"a", b"1") and not disk.store("functions", b"b", b"2")
    assert [str(w.message).count("No space left") for w in caught] == [1]
    assert disk.load("functions", b"a") is None


def test_the_size_bound_deletes_the_least_recently_used_entries(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_DIR, str(tmp_path))
    monkeypatch.setenv(ENV_MAX_MB, "1")
    disk = DiskCache(versions=TEST_VERSIONS)
    payload = b"x" * 300_000
    for k, key in enumerate([b"a", b"b", b"c"]):
        disk.store("functions", key, payload)
        os.utime(disk.path("functions", key), (1000.0 + k, 1000.0 + k))
    assert disk.load("functions", b"a") == payload  # a is now the most recently used
    disk.store("functions", b"d", payload)  # four entries exceed 1 MiB: b, the least recent, goes
    kept = {key for key in [b"a", b"b", b"c", b"d"] if disk.path("functions", key).exists()}
    assert kept == {b"a", b"c", b"d"}
    assert disk.info().size_bytes <= 2**20 and disk.info().entries == 3


def _write_many(directory: str, payload_size: int, rounds: int) -> int:
    os.environ[ENV_DIR] = directory
    disk = DiskCache(versions=TEST_VERSIONS)
    seen_torn = 0
    for k in range(rounds):
        disk.store("functions", b"same", bytes([k % 251]) * payload_size)
        got = disk.load("functions", b"same")
        if got is not None and (len(got) != payload_size or len(set(got)) != 1):
            seen_torn += 1
    return seen_torn


def test_two_processes_writing_the_same_entry_both_succeed_and_leave_one(tmp_path):
    # Forked: the children only write and read files (a spawned child would import this module first).
    ctx = multiprocessing.get_context(
        "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    )
    with ctx.Pool(2) as pool:
        torn = pool.starmap(_write_many, [(str(tmp_path), 2_000_000, 15)] * 2)
    assert torn == [0, 0]  # no reader ever saw half an entry
    assert [p.name for p in tmp_path.iterdir()] == [
        DiskCache(versions=TEST_VERSIONS).path("functions", b"same").name
    ]


def _modules_after_solve(env: dict[str, str]) -> list[str]:
    probe = (
        "import sys\nfrom nash.cli.main import main\ncode = main(['solve', sys.argv[1]])\n"
        "print(code, sorted({m.split('.')[0] for m in sys.modules} & {'control', 'matplotlib'}), file=sys.stderr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe, SCALAR],
        check=False,
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return out.stderr.strip().splitlines()[-1].split(" ", 1)


@pytest.mark.slow
def test_two_commands_building_one_game_at_once_both_answer_and_the_next_imports_no_control(
    tmp_path, monkeypatch, scalar_game
):
    env = {**os.environ, ENV_DIR: str(tmp_path / "both"), "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "ccgame", "solve", SCALAR, "--json"]
    procs = [
        subprocess.Popen(command, env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True) for _ in range(2)
    ]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    eqs = [[(e["p"], e["q"]) for e in json.loads(out)["equilibria"]] for out in outs]
    assert eqs[0] == eqs[1]
    # One set of entries: what one solve alone writes, and no temporary file left.
    monkeypatch.setenv(ENV_DIR, str(tmp_path / "alone"))
    clear_caches()
    solve(scalar_game)
    clear_caches()
    assert len(_entries(tmp_path / "both")) == len(_entries(tmp_path / "alone"))
    assert not [p for p in (tmp_path / "both").iterdir() if p.name.startswith(".tmp")]
    # A process that finds the game in the cache never imports python-control (nor matplotlib with it).
    assert _modules_after_solve(env) == ["0", "[]"]


def test_disk_cache_info_and_clear(cache_dir, scalar_game):
    assert disk_cache_info().entries == 0 and disk_cache_info().directory == str(cache_dir)
    solve(scalar_game)
    info = disk_cache_info()
    assert info.enabled and info.entries == len(_entries(cache_dir)) > 0
    assert info.size_bytes == sum((cache_dir / n).stat().st_size for n in _entries(cache_dir))
    assert f"entries: {info.entries}" in info.format()
    clear_caches()
    assert disk_cache_info().entries == info.entries  # memory only
    clear_caches(disk=True)
    assert disk_cache_info().entries == 0 and _entries(cache_dir) == []


def test_a_graph_too_large_to_be_worth_reading_back_is_not_written(cache_dir, monkeypatch):
    """The truncated series at t_p = 400 serialises to tens of MB per Function, slower to write and read
    than to build: graphs above MAX_PERSISTED_INSTRUCTIONS are rebuilt, and nothing of them is written."""
    import casadi as ca

    from model import serialization

    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.sin(x) * x + x**2])
    assert serialization.encode_functions(f) is not None
    monkeypatch.setattr(serialization, "MAX_PERSISTED_INSTRUCTIONS", f.n_instructions() - 1)
    assert serialization.encode_functions(f) is None
    assert serialization.encode_functions((f, f)) is None


def test_an_mx_truncated_graph_is_written_and_read_back(cache_dir, n3_game):
    """From n = 3 the truncated series is an MX graph: it is kept on disk like an SX one, and the
    Functions read back give the numbers of the built ones."""
    import casadi as ca

    with CACHE.disk.disabled():
        built = cost_model(n3_game, "truncated", 20).evaluate(0.4, 0.5, derivatives=True)
    clear_caches()
    cold = cost_model(n3_game, "truncated", 20)
    assert cold.graphs.symbol is ca.MX and cold.graphs.J1.is_a("MXFunction")
    cold.evaluate(0.4, 0.5, derivatives=True)  # builds and writes the Hessians too
    written = _entries(cache_dir)
    assert written
    clear_caches()
    warm = cost_model(n3_game, "truncated", 20)
    ev = warm.evaluate(0.4, 0.5, derivatives=True)
    assert "symbols" not in warm.graphs.__dict__ and warm.graphs.hess_J1.is_a("MXFunction")
    assert _entries(cache_dir) == written
    for name in ("J1", "J2", "Sigma", "grad_J1", "grad_J2", "hess_J1", "hess_J2"):
        np.testing.assert_allclose(
            getattr(ev, name), getattr(built, name), rtol=WARM_RTOL, atol=0, err_msg=name
        )
