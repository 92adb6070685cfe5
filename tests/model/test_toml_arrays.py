"""model.toml_arrays.loads against tomllib.loads: the same result for every text, the same error for every bad one.

The fast path is forced (``min_chars=0``) on small generated texts; a wrapper
around ``tomllib.loads`` records which texts tomllib was given, so that a test
can tell the fast path (tomllib sees reduced texts only) from the fallback
(tomllib sees the original).
"""

from __future__ import annotations

import math
import random
import tomllib

import numpy as np
import pytest

from model import Game, load_game
from model.toml_arrays import FAST_PATH_MIN_CHARS, loads

REFERENCE = tomllib.loads


def same(a, b) -> bool:
    """Equal values of equal types; floats bit for bit in sign, nan equal to nan."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        both_nan = math.isnan(a) and math.isnan(b)
        return (a == b or both_nan) and math.copysign(1.0, a) == math.copysign(1.0, b)
    return a == b


@pytest.fixture
def seen(monkeypatch):
    """The texts ``tomllib.loads`` is called with during the test."""
    texts: list[str] = []

    def recording(text, **kwargs):
        texts.append(text)
        return REFERENCE(text, **kwargs)

    monkeypatch.setattr(tomllib, "loads", recording)
    return texts


def outcome(parse, text):
    """``("ok", value)`` or ``("error", message)``."""
    try:
        return "ok", parse(text)
    except tomllib.TOMLDecodeError as exc:
        return "error", str(exc)


def assert_same_outcome(text):
    want, got = outcome(REFERENCE, text), outcome(lambda t: loads(t, min_chars=0), text)
    assert want[0] == got[0] and (same(want[1], got[1]) if want[0] == "ok" else want[1] == got[1]), text


# ----------------------------------------------------------------------------- generated texts


def _digits(rng: random.Random, first: str = "123456789") -> str:
    text = rng.choice(first) + "".join(rng.choice("0123456789") for _ in range(rng.randrange(4)))
    if len(text) > 1 and rng.random() < 0.3:
        cut = rng.randrange(1, len(text))
        text = text[:cut] + "_" + text[cut:]
    return text


def _number(rng: random.Random) -> str:
    sign = rng.choice(["", "", "-", "+"])
    kind = rng.randrange(9)
    if kind == 0:
        return sign + rng.choice(["inf", "nan"])
    if kind == 1:
        return rng.choice(["0x1_f", "0xDEAD_beef", "0o7", "0o1_7", "0b1", "0b1_0", "0x0"])
    if kind == 2:
        return sign + rng.choice(["0", "0.0", "0e0", "0.5", "0E-3"])
    if kind == 3:
        return repr(rng.uniform(-1e3, 1e3) * 10.0 ** rng.randrange(-30, 30))
    whole = sign + _digits(rng)
    if kind < 6:
        return whole
    frac = "." + _digits(rng, "0123456789") if rng.random() < 0.7 else ""
    expo = rng.choice(["e", "E"]) + rng.choice(["", "+", "-"]) + _digits(rng, "0123456789")
    return whole + frac + (expo if not frac or rng.random() < 0.5 else "")


def _space(rng: random.Random, comments: bool) -> str:
    pieces = [rng.choice(["", "", " ", "  ", "\t", "\n", "\n    ", " \n\t"])]
    if comments and rng.random() < 0.1:
        pieces.append(" # a comment [1, 2]\n")
    return "".join(pieces)


def _array(rng: random.Random, depth: int, comments: bool) -> str:
    items = []
    for _ in range(rng.randrange(5)):
        nested = depth > 0 and rng.random() < (0.8 if depth > 1 else 0.3)
        items.append(_array(rng, depth - 1, comments) if nested else _number(rng))
    body = ("," + _space(rng, comments)).join(_space(rng, comments) + item for item in items)
    trailing = "," if items and rng.random() < 0.3 else ""
    return "[" + body + trailing + _space(rng, comments) + "]"


def _document(rng: random.Random) -> str:
    """A valid document with numeric arrays in every place TOML allows a value."""
    comments = rng.random() < 0.3

    def arr() -> str:
        return _array(rng, rng.randrange(1, 4), comments)

    lines = [
        f"top = {arr()}",
        's = "v = [1, 2], w = [3]"',
        "l = 'x = [5]'",
        "[system]",
        f"A = {arr()}  # after the array",
        f'"quoted key" = {arr()}',
        f"'literal key'= {arr()}",
        f"dotted . key = {arr()}",
        f"inline = {{ x = {_array(rng, 1, False)}, y.z = {_array(rng, 2, False)} }}",
        "[weights]",
        f"A = {arr()}",
        "mixed = [[1, 2], 3, [4.5, [6]]]",
        "[[runs]]",
        f"x = {arr()}",
        "[[runs]]",
        f"x = {arr()}",
        "[runs.sub]",
        f"A = {arr()}",
    ]
    if rng.random() < 0.3:
        lines += ['m = """', f"x = {_array(rng, 1, False)}", '"""']
    return "\n".join(lines) + "\n"


def test_generated_documents_read_as_tomllib_reads_them():
    rng = random.Random(20240611)
    for _ in range(150):
        text = _document(rng)
        assert same(loads(text, min_chars=0), REFERENCE(text)), text


def test_generated_documents_take_the_fast_path(seen):
    """Without an array inside a multi-line string, tomllib never sees the original text."""
    rng = random.Random(7)
    fast = 0
    for _ in range(60):
        text = _document(rng)
        seen.clear()
        loads(text, min_chars=0)
        if '"""' not in text:
            assert text not in seen, text
            fast += 1
    assert fast > 30


def test_every_number_token_is_read_or_refused_as_tomllib_does(seen):
    """Random strings of number characters: the same value, or the same error; a valid token never falls back."""
    rng = random.Random(3)
    alphabet = "0123456789_+-.eExobinfaA"
    for _ in range(3000):
        token = "".join(rng.choice(alphabet) for _ in range(rng.randrange(1, 7)))
        for text in (f"k = [{token}]\n", f"k = [[1, {token},], {token} ]\n", f"k = [{token}, nan]\n"):
            seen.clear()
            assert_same_outcome(text)
            if outcome(REFERENCE, text)[0] == "ok":
                assert seen[-1] != text, token


BAD_ARRAYS = [
    "[01]",
    "[1__0]",
    "[.5]",
    "[1.]",
    "[1e]",
    "[+-1]",
    "[1, 2",
    "[[1, 2], [3, 4]",
    "[1 2]",
    "[[1] [2]]",
    "[,]",
    "[1,,2]",
    "[0x]",
    "[+0x1]",
    "[_1]",
    "[1_]",
    "[1e_5]",
    "[infinity]",
    "[-nan1]",
    "[1.5e+]",
    "[00.5]",
    "[00.5, inf]",
    "[0_1.5, nan]",
    "[0xg]",
    "[0_1]",
    "[1\r2]",
    "[1, 2]]",
    "[1979-05-32]",
]


@pytest.mark.parametrize("array", BAD_ARRAYS)
def test_a_bad_array_is_refused_with_tomllib_s_message(array):
    good = "[" + ", ".join(f"[{i}.5, {i}]" for i in range(50)) + "]"
    text = f"[system]\nA = {good}\n\nB = {array}\nC = {good}\n"
    with pytest.raises(tomllib.TOMLDecodeError) as want:
        REFERENCE(text)
    with pytest.raises(tomllib.TOMLDecodeError) as got:
        loads(text, min_chars=0)
    assert str(got.value) == str(want.value)


def test_an_error_after_a_large_array_keeps_its_line_and_column():
    rows = ",\n".join("  [" + ", ".join(["0.25"] * 30) + "]" for _ in range(40))
    text = f"[system]\nA = [\n{rows}\n]\nB1 = [[1.0]]\nbad = = 1\n"
    line = text[: text.index("bad")].count("\n") + 1
    with pytest.raises(tomllib.TOMLDecodeError, match=rf"^Invalid value \(at line {line}, column 7\)$"):
        loads(text, min_chars=0)
    assert_same_outcome(text)


@pytest.mark.parametrize(
    "text",
    [
        # A string equal to a placeholder, in both spellings and escaped.
        's = "toml-arrays-p-0"\nA = [1, 2]\n',
        's = "toml-arrays-p-0"\nt = "toml-arrays-q-0"\nA = [1, 2]\n',
        's = "\\u0074oml-arrays-p-0"\nA = [[1.5]]\n',
        's = "toml-arrays-p-0"\nm = """\nA = [1, 2]\n"""\n',
        "s = \"\\u0074oml-arrays-p-0\"\n# A = [1, 2]\nm = '''\nA = [1, 2]\n'''\n",
        # Arrays the fast path finds inside strings and comments.
        'm = """\nA = [1, 2]\n"""\nB = [3]\n',
        "m = '''\nA = [1, 2]\n'''\n",
        's = "a, b = [1]"\nB = [2]\n',
        "# A = [1, 2]\nB = [3]\n",
        # The same key in two tables, redefinitions, arrays of tables.
        "[a]\nx = [1]\n[b]\nx = [2]\n",
        "x = [1]\nx = [2]\n",
        "x = [1]\n[x]\n",
        "x = [1]\n[[x]]\n",
        "x = [1]\nx.y = [2]\n",
        "[[t]]\nx = [1]\n[[t]]\nx = [2]\n[t.x]\n",
        "t = {x = [1], x.y = 2}\n",
        "[t]\nx = [1]\n[t.x.y]\n",
        # Dates are made of digits and "-" too.
        "A = [1979-05-27, 1]\nB = [[1, 2]]\n",
        # Line endings.
        "A = [\r\n  1,\r\n  2,\r\n]\r\n",
        "A = [1,\r2]\n",
        "A = [1, 2]\rB = 1\n",
    ],
)
def test_texts_that_could_fool_the_placeholders(text):
    assert_same_outcome(text)


@pytest.mark.parametrize(
    "text",
    [
        'm = """\nA = [1, 2]\n"""\nB = [3]\n',
        "# A = [1, 2]\nB = [3]\n",
        's = "a, b = [1]"\nB = [2]\n',
    ],
)
def test_an_array_inside_a_string_or_comment_leaves_the_others_on_the_fast_path(text, seen):
    assert same(loads(text, min_chars=0), REFERENCE(text))
    assert text not in seen


@pytest.mark.parametrize("depth", [40, 3000])
def test_deeply_nested_arrays_behave_as_in_tomllib(depth):
    """A depth tomllib reads gives the same lists; one its recursion cannot read, the same RecursionError."""
    text = "A = " + "[" * depth + "1" + "]" * depth + "\nB = [[2.5]]\n"
    try:
        want = REFERENCE(text)
    except RecursionError:
        with pytest.raises(RecursionError):
            loads(text, min_chars=0)
        assert depth > 1000
    else:
        assert same(loads(text, min_chars=0), want)
        assert depth < 1000


def test_small_texts_go_straight_to_tomllib(seen):
    text = "A = [[1.0, 2.0]]\n"
    assert len(text) < FAST_PATH_MIN_CHARS
    assert loads(text) == {"A": [[1.0, 2.0]]}
    assert seen == [text]


def test_a_game_file_round_trips_through_the_fast_path(tmp_path, seen):
    rng = np.random.default_rng(60)
    n = 60
    M = rng.normal(size=(n, n))
    game = Game(
        A=rng.normal(size=(n, n)),
        B1=np.eye(n)[:, ::2],
        B2=0.5 * np.eye(n)[:, ::3],
        G=rng.normal(size=(n, n)) * 1e-7,
        Q=0.5 * (M @ M.T + (M @ M.T).T),
        R1=np.eye(n // 2),
        R2=4.0 * np.eye(20),
        lambda11=25.0,
        lambda12=-17.0,
        lambda21=25.0,
        lambda22=15.0,
        h=0.01,
    )
    text = game.to_toml()
    assert len(text) > FAST_PATH_MIN_CHARS
    path = tmp_path / "game.toml"
    path.write_text(text)
    loaded = load_game(path)
    assert text not in seen
    assert loaded == game
    for name in ("A", "G", "Q"):
        np.testing.assert_array_equal(
            getattr(loaded, name), REFERENCE(text)["system" if name != "Q" else "weights"][name]
        )
