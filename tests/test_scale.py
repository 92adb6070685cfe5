"""Issue 11 end to end: the shipped n = 30 formation game is what its script writes, and
``ccgame solve`` certifies an equilibrium of it with the backend it chose by size."""

from __future__ import annotations

import importlib.util

from model import load_game
from tests.helpers import EXAMPLES, ROOT, run_cli


def _make_formation():
    spec = importlib.util.spec_from_file_location("make_formation", ROOT / "examples" / "make_formation.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_formation_30_file_is_what_its_script_generates():
    game = _make_formation().formation_game(30)
    assert (EXAMPLES / "formation_30.toml").read_text() == game.to_toml()
    assert load_game(EXAMPLES / "formation_30.toml").n == 30


def test_cli_certifies_the_n30_formation_game_and_names_the_backend(capsys):
    # A 5x5 screening grid (default 11x11): one start suffices here, and the certificate is the same.
    code, out, err = run_cli(capsys, "solve", str(EXAMPLES / "formation_30.toml"), "--screen", "5", "--starts", "1")
    assert code == 0, err
    assert "Sigma backend: structured (auto for n = 30)" in out
    assert "1 distinct equilibrium (certified)" in out and "CERTIFIED" in out
