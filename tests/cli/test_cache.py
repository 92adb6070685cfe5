"""``ccgame cache info|clear``, ``--no-cache`` and ``CCGAME_NO_CACHE``: the cache of built games from the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from model import clear_caches
from model.persistent import ENV_DIR, ENV_OFF, SUFFIX
from tests.helpers import ROOT, SCALAR, one_error_line, run_cli


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv(ENV_DIR, str(d))
    monkeypatch.delenv(ENV_OFF, raising=False)
    clear_caches()
    yield d
    clear_caches()


def _count(d) -> int:
    return len([p for p in d.iterdir() if p.name.endswith(SUFFIX)]) if d.exists() else 0


def test_cache_info_shows_the_location_and_the_entries_and_clear_empties_it(capsys, cache_dir):
    code, out, _ = run_cli(capsys, "cache", "info")
    assert code == 0 and f"location: {cache_dir}" in out and "entries: 0" in out and "enabled: yes" in out
    assert run_cli(capsys, "solve", SCALAR)[0] == 0
    n = _count(cache_dir)
    code, out, _ = run_cli(capsys, "cache", "info", "--json")
    info = json.loads(out)
    assert code == 0 and n > 0 and info["entries"] == n and info["directory"] == str(cache_dir)
    assert info["size_bytes"] == sum(p.stat().st_size for p in cache_dir.iterdir())
    code, out, _ = run_cli(capsys, "cache", "clear")
    assert code == 0 and out.strip() == f"deleted {n} entries from {cache_dir}" and _count(cache_dir) == 0


def test_no_cache_neither_reads_nor_writes(capsys, cache_dir):
    code, with_cache, _ = run_cli(capsys, "solve", SCALAR, "--json")
    n = _count(cache_dir)
    assert code == 0 and n > 0
    for p in cache_dir.iterdir():  # an entry that were read would fail its checks and be deleted
        p.write_bytes(b"spoilt")
    clear_caches()
    code, without, _ = run_cli(capsys, "--no-cache", "solve", SCALAR, "--json")
    assert code == 0 and all(p.read_bytes() == b"spoilt" for p in cache_dir.iterdir())
    assert json.loads(without)["equilibria"][0]["p"] == json.loads(with_cache)["equilibria"][0]["p"]
    assert ENV_OFF not in os.environ  # switched off for the command only
    code, out, _ = run_cli(capsys, "--no-cache", "cache", "info")
    assert code == 0 and "enabled: no" in out


def test_the_environment_variable_switches_the_cache_off(capsys, cache_dir, monkeypatch):
    monkeypatch.setenv(ENV_OFF, "1")
    assert run_cli(capsys, "solve", SCALAR)[0] == 0
    assert _count(cache_dir) == 0


def test_an_unknown_action_is_one_line_and_exit_2(capsys):
    code, _, err = run_cli(capsys, "cache", "purge")
    assert code == 2 and "action must be one of ['info', 'clear'], got 'purge'" in one_error_line(err)


@pytest.mark.slow
def test_an_unwritable_cache_directory_is_one_warning_line_and_the_answer(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    env = {**os.environ, ENV_DIR: str(blocker / "cache"), "PYTHONPATH": str(ROOT)}
    env.pop(ENV_OFF, None)
    out = subprocess.run(
        [sys.executable, "-m", "ccgame", "solve", SCALAR],
        check=False,
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0 and "CERTIFIED" in out.stdout
    line = one_error_line(out.stderr)
    assert "cache directory" in line and "cannot be written" in line and "working without it" in line


@pytest.mark.parametrize("value", ["many", "-1", "nan"])
def test_a_size_bound_that_is_not_a_size_is_one_line_and_exit_2(capsys, cache_dir, monkeypatch, value):
    monkeypatch.setenv("CCGAME_CACHE_MAX_MB", value)
    code, _, err = run_cli(capsys, "cache", "info")
    line = one_error_line(err)
    assert code == 2 and f"CCGAME_CACHE_MAX_MB must be a number of MiB >= 0, got {value!r}" in line
