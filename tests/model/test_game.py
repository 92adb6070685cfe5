"""Validation of game input, TOML loading and the to_toml round trip."""

from __future__ import annotations

import numpy as np
import pytest

from model import Game, GameError, load_game
from tests.helpers import EXAMPLES, scalar_kwargs


def test_scalar_example_file_is_the_paper_game(scalar_game):
    assert scalar_game == Game(**scalar_kwargs())
    assert scalar_game.cost_per == "step" and scalar_game.discretization == "exact"


def test_scalars_lists_and_arrays_are_equivalent():
    a = Game(**scalar_kwargs())
    b = Game(**scalar_kwargs(A=[[1.5]], B1=np.array([[1.0]]), G=[[4]]))
    assert a == b and hash(a) == hash(b)
    assert a.A.shape == (1, 1) and not a.A.flags.writeable


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_to_toml_round_trips(path, tmp_path):
    game = load_game(path)
    out = tmp_path / "g.toml"
    out.write_text(game.to_toml())
    again = load_game(out)
    assert again == game
    for name in ("A", "B1", "B2", "G", "Q", "R1", "R2"):
        np.testing.assert_array_equal(getattr(again, name), getattr(game, name))


def test_round_trip_keeps_options_and_awkward_floats(tmp_path):
    game = Game(
        **scalar_kwargs(A=0.1 + 0.2, lambda12=-1e-17, h=1 / 3, cost_per="time", discretization="euler")
    )
    out = tmp_path / "g.toml"
    out.write_text(game.to_toml())
    again = load_game(out)
    assert again == game and again.h == 1 / 3 and again.cost_per == "time"


SHAPE_CASES = [
    ("A", [[1.0, 0.0]], "A must be square"),
    ("B1", [[1.0], [2.0]], "B1 must be 1x"),
    ("B2", [[1.0], [2.0]], "B2 must be 1x"),
    ("G", [[1.0], [1.0]], "G must be 1x"),
    ("Q", [[1.0, 0.0], [0.0, 1.0]], "Q must be 1x1"),
    ("R1", [[1.0, 0.0], [0.0, 1.0]], "R1 must be 1x1"),
    ("R2", [[1.0, 0.0], [0.0, 1.0]], "R2 must be 1x1"),
    ("A", [1.0, 2.0, 3.0], "A must be a 2-D matrix"),
    ("A", [[[1.0]]], "A must be a 2-D matrix"),
    ("B1", [[1.0], [1.0, 2.0]], "B1 must be a real matrix"),
]


@pytest.mark.parametrize("field,value,match", SHAPE_CASES)
def test_wrong_shapes_are_rejected(field, value, match):
    with pytest.raises(GameError, match=match):
        Game(**scalar_kwargs(**{field: value}))


@pytest.mark.parametrize("field", ["Q", "R1", "R2"])
def test_non_symmetric_weights_are_rejected(field):
    two = {
        "A": np.eye(2),
        "B1": np.eye(2),
        "B2": np.eye(2),
        "G": np.eye(2),
        "Q": np.eye(2),
        "R1": np.eye(2),
        "R2": np.eye(2),
    }
    two[field] = np.array([[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(GameError, match=f"{field} must be symmetric"):
        Game(**scalar_kwargs(**two))


def test_indefinite_Q_is_rejected():
    with pytest.raises(GameError, match="Q must be positive semidefinite, got smallest eigenvalue -1"):
        Game(**scalar_kwargs(Q=-1.0))


@pytest.mark.parametrize("field,value", [("R1", 0.0), ("R1", -2.0), ("R2", 0.0), ("R2", -0.5)])
def test_non_definite_R_is_rejected(field, value):
    with pytest.raises(GameError, match=f"{field} must be positive definite"):
        Game(**scalar_kwargs(**{field: value}))


@pytest.mark.parametrize("field", ["A", "B1", "B2", "G", "Q", "R1", "R2"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_matrix_entries_are_rejected(field, bad):
    with pytest.raises(GameError, match=f"{field} must have finite entries, found (nan|inf)"):
        Game(**scalar_kwargs(**{field: [[bad]]}))


@pytest.mark.parametrize("field", ["lambda11", "lambda12", "lambda21", "lambda22", "h"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_scalars_are_rejected(field, bad):
    with pytest.raises(GameError, match=f"{field} must be finite"):
        Game(**scalar_kwargs(**{field: bad}))


@pytest.mark.parametrize(
    "field,value", [("lambda11", 0.0), ("lambda11", -3.0), ("lambda22", 0.0), ("lambda22", -1.0)]
)
def test_own_transmission_cost_must_be_positive(field, value):
    with pytest.raises(GameError, match=f"{field} must be > 0"):
        Game(**scalar_kwargs(**{field: value}))


def test_negative_cross_costs_are_allowed():
    game = Game(**scalar_kwargs(lambda12=-5.0, lambda21=-7.0))
    assert game.lambda12 == -5.0


@pytest.mark.parametrize("h", [0.0, -0.01])
def test_step_must_be_positive(h):
    with pytest.raises(GameError, match="h must be > 0"):
        Game(**scalar_kwargs(h=h))


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("A", "1.5", "A must be a real matrix or scalar, got str"),
        ("Q", True, "Q must be a real matrix or scalar, got bool"),
        ("B1", [["x"]], "B1 must"),
        ("lambda11", "25", "lambda11 must be a real number, got str"),
        ("h", None, "h must be a real number, got NoneType"),
        ("lambda12", True, "lambda12 must be a real number, got bool"),
        ("cost_per", "day", r"cost_per must be one of \['step', 'time'\], got 'day'"),
        ("discretization", "rk4", r"discretization must be one of \['exact', 'euler'\], got 'rk4'"),
    ],
)
def test_non_numeric_and_unknown_options_are_rejected(field, value, match):
    with pytest.raises(GameError, match=match):
        Game(**scalar_kwargs(**{field: value}))


@pytest.mark.parametrize("entry", [True, np.bool_(False), "0.5", np.str_("0.5")])
def test_a_bool_or_str_anywhere_in_a_large_matrix_is_refused(entry):
    """The last entry of a 300x300 matrix, in a row that is a tuple: np.array(..., dtype=float) would accept it."""
    rows = [[0.0] * 300 for _ in range(299)] + [tuple([0.0] * 299 + [entry])]
    assert np.array(rows, dtype=float).shape == (300, 300)
    with pytest.raises(GameError, match=r"^A must contain only real numbers, got list \[\[0\.0, "):
        Game(**scalar_kwargs(A=rows))


def _write(tmp_path, text):
    path = tmp_path / "game.toml"
    path.write_text(text)
    return path


BASE_TOML = (EXAMPLES / "scalar.toml").read_text()


@pytest.mark.parametrize(
    "edit,match",
    [
        (
            lambda t: t.replace("lambda22 = 15.0", "lambda22 = 15.0\nlambda23 = 1.0"),
            r"unknown key 'lambda23' in \[communication\]",
        ),
        (lambda t: t + "\n[solver]\nmethod = 'x'\n", r"unknown table \[solver\]"),
        (
            lambda t: "h = 0.02\n" + t,
            r"key h belongs in the table \[discretization\], found at the top level",
        ),
        (lambda t: t.replace("B2 = [[0.5]]\n", ""), r"missing key 'B2' in \[system\]"),
        (lambda t: t.replace("h = 0.01", "step = 0.01"), r"unknown key 'step' in \[discretization\]"),
        (lambda t: t[: t.index("[weights]")], r"missing table \[weights\]"),
        (
            lambda t: t.replace("lambda11 = 25.0", 'lambda11 = "25"'),
            "lambda11 must be a real number, got str",
        ),
        (lambda t: t.replace('# cost_per = "step"', "cost_per = 3"), "cost_per must be a string"),
    ],
)
def test_toml_schema_errors(tmp_path, edit, match):
    path = _write(tmp_path, edit(BASE_TOML))
    with pytest.raises(GameError, match=match):
        load_game(path)


def test_toml_scalar_stands_for_a_one_by_one_matrix(tmp_path):
    text = BASE_TOML.replace("A = [[1.5]]", "A = 1.5")
    assert text != BASE_TOML
    path = _write(tmp_path, text)
    game = load_game(path)
    assert game.A.shape == (1, 1) and game == load_game(EXAMPLES / "scalar.toml")


def test_file_that_is_not_toml(tmp_path):
    path = _write(tmp_path, "this is [not toml\n")
    with pytest.raises(GameError, match="is not valid TOML"):
        load_game(path)


def test_file_that_does_not_exist(tmp_path):
    with pytest.raises(GameError, match="does not exist"):
        load_game(tmp_path / "missing.toml")


def test_binary_file(tmp_path):
    path = tmp_path / "g.toml"
    path.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(GameError, match="not text"):
        load_game(path)


def test_game_error_is_value_error():
    assert issubclass(GameError, ValueError)


def test_replace_validates_again():
    game = Game(**scalar_kwargs())
    with pytest.raises(GameError, match="h must be > 0"):
        game.replace(h=-1.0)
    with pytest.raises(GameError, match="unknown Game field"):
        game.replace(hh=1.0)
