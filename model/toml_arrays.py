"""TOML whose bulk is numeric arrays, read fast: what ``tomllib.loads`` returns, sooner.

A game of a few hundred states written by :meth:`model.Game.to_toml` is tens of
megabytes of ``key = [[...], ...]`` lines, and ``tomllib`` reads it one
character at a time.  :func:`loads` parses those arrays itself and leaves the
rest of the document to ``tomllib``:

1. Each array value of a ``key = [`` assignment (at the start of a line, or
   after ``{`` or ``,`` in an inline table) whose text holds only the
   characters of numbers, commas, brackets and whitespace is parsed here.  A
   span that is JSON (the common case: decimal numbers, no trailing comma) is
   read by ``json.loads``: on these characters JSON's grammar is a subset
   of TOML's, and its numbers are read by the same ``int`` and ``float``.  Any
   other span must match a regular expression of TOML's grammar of arrays and
   numbers (signs, underscores between digits, exponents, ``inf`` and ``nan``,
   hexadecimal, octal and binary integers, trailing commas); it is then read
   by ``json.loads`` once its underscores, ``+`` signs and trailing commas
   are gone, or token by token when it holds ``inf``, ``nan`` or a
   non-decimal integer, each number converted as ``tomllib`` converts it.
   A span with anything else (a comment, a string, an inline table, a date, a
   malformed number), or nested more deeply than a matrix ever is, is left
   in the text.
2. Each parsed span is replaced by a short string value, the placeholder, and
   the reduced text is parsed by ``tomllib.loads``.  It is parsed twice,
   with two different placeholder spellings; a placeholder counts only where
   both parses hold it, as a whole string, at the same key path.  Such a string
   is the placeholder's own literal (a string of the original text reads the
   same in both parses, so it cannot imitate both spellings), and
   ``tomllib`` read it as a value where the original text has the array:
   the array is put back at that path.  A span that is not found (it was inside
   a multi-line string or a comment) is dropped and the others tried again;
   when the reduced text does not parse, the spans after ``{`` or ``,`` (which
   may be inside a string) are dropped.
3. When that leaves nothing, the original text goes to ``tomllib.loads``
   whole: its result, or its error with its message and line, is the answer.

So the result equals ``tomllib.loads``'s for every text, and every text
``tomllib`` rejects is rejected with ``tomllib``'s own error.
"""

from __future__ import annotations

import json
import re
import tomllib
from typing import Any, NamedTuple

__all__ = ["FAST_PATH_MIN_CHARS", "loads"]

#: Texts shorter than this (in characters) go straight to ``tomllib.loads``.
FAST_PATH_MIN_CHARS = 64 * 1024

_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"[^"\\\n]*+"|'[^'\n]*+')"""
# ``key = [`` where a key/value pair may start: a line's start, or after ``{`` or ``,``.
_ASSIGNMENT = re.compile(
    rf"(?:^|(?<=[{{,]))[ \t]*+{_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART})*+[ \t]*+=[ \t]*+\[",
    re.MULTILINE,
)
# Deeper arrays are left to tomllib, whose recursion decides what it can read.
_MAX_DEPTH = 32
# Every character a numeric array may hold; a run of them bounds the array's text.
_ARRAY_CHARS = re.compile(r"[0-9A-Za-z+\-._,\[\] \t\n]*+")
_BRACKETS = re.compile(r"[\[\]]")
_JSON = json.JSONDecoder()
# A character JSON's numbers and arrays cannot hold, or holds with another meaning than TOML.
_NOT_JSON = re.compile(r"[^0-9.eE\-,\[\] \t\n]")

# TOML's number grammar (tomllib's, with inf and nan), every repetition possessive.
_DIGITS = r"[0-9](?:_?[0-9])*+"
_NUMBER = (
    r"(?:0(?:x[0-9A-Fa-f](?:_?[0-9A-Fa-f])*+|o[0-7](?:_?[0-7])*+|b[01](?:_?[01])*+)"
    rf"|[+-]?(?:0|[1-9](?:_?[0-9])*+)(?:\.{_DIGITS})?+(?:[eE][+-]?{_DIGITS})?+"
    r"|[+-]?(?:inf|nan))"
)
_WS = r"[ \t\n]*+"
# From an opening bracket or a comma to the end of an item: nested openings, a
# number or a closing bracket (an empty array, a trailing comma), then closings.
_ITEM = rf"(?:\[{_WS})*+(?:{_NUMBER}|\]){_WS}(?:\]{_WS})*+"
# With balanced brackets (the span ends where its depth returns to 0), exactly TOML's arrays of numbers.
_TOML_ARRAY = re.compile(rf"\[{_WS}{_ITEM}(?:,{_WS}{_ITEM})*+")
_TOKENS = re.compile(r"[\[\],]|[^\[\], \t\n]+")
# Letters of inf, nan and of hexadecimal, octal and binary integers (JSON has none of them).
_NOT_DECIMAL = re.compile(r"[A-DF-Za-df-z]")
_LEADING_PLUS = re.compile(r"(?<![eE])\+")
_TRAILING_COMMA = re.compile(r",(?=[ \t\n]*+\])")

# Two spellings that only differ in a letter with no meaning in any TOML context.
_PLACEHOLDER_TAGS = ("toml-arrays-p-", "toml-arrays-q-")
# Reduced texts tried (each with fewer spans) before the original goes to tomllib whole.
_ATTEMPTS = 4


def loads(text: str, *, min_chars: int = FAST_PATH_MIN_CHARS) -> dict[str, Any]:
    """Parse TOML text; the same result as ``tomllib.loads``, numeric arrays read fast.

    Parameters
    ----------
    text : str
        The TOML document.
    min_chars : int, optional
        Texts shorter than this go straight to ``tomllib.loads``
        (default :data:`FAST_PATH_MIN_CHARS`; ``0`` takes the fast path for
        every text).

    Returns
    -------
    dict
        The document's tables, exactly as ``tomllib.loads`` returns them.

    Raises
    ------
    tomllib.TOMLDecodeError
        For every text ``tomllib.loads`` rejects, with its message.

    Examples
    --------
    >>> loads("[system]\\nA = [[1.5, -2], [3e2, 4_0]]\\n", min_chars=0)
    {'system': {'A': [[1.5, -2], [300.0, 40]]}}
    """
    if not isinstance(text, str) or len(text) < min_chars:
        return tomllib.loads(text)
    src = text.replace("\r\n", "\n")  # as tomllib does first
    spans = _numeric_arrays(src)
    data = _put_back(src, spans) if spans else None
    return tomllib.loads(text) if data is None else data


class _Span(NamedTuple):
    """An array value parsed here: its text is ``src[start:end]``."""

    start: int
    end: int
    value: list
    #: The assignment starts a line (not ``{`` or ``,`` of what may be an inline table).
    line_start: bool


def _numeric_arrays(src: str) -> list[_Span]:
    """Every array value this module parses itself, in order."""
    spans = []
    pos = 0
    while match := _ASSIGNMENT.search(src, pos):
        start = match.end() - 1
        value, end = _json_array(src, start)
        if value is None:
            end = _array_end(src, start)
            if end is None:
                pos = match.end()
                continue
            value = _toml_array(src[start:end])
        if value is not None and _depth(value) <= _MAX_DEPTH:
            line_start = match.start() == 0 or src[match.start() - 1] == "\n"
            spans.append(_Span(start, end, value, line_start))
        # The span holds no "=", so no assignment starts inside it.
        pos = end
    return spans


def _depth(value: list) -> int:
    """How deeply lists nest in ``value`` (1 for a list of numbers)."""
    depth = 0
    level = [value]
    while level:
        depth += 1
        inner: list[list] = []
        for items in level:
            if list in set(map(type, items)):  # one pass in C over a row of numbers
                inner += [item for item in items if type(item) is list]
        level = inner
    return depth


def _json_array(src: str, start: int) -> tuple[list | None, int]:
    """The array at ``start`` and the index after it, when its text is JSON made of numbers only.

    On these characters JSON's arrays and numbers are a subset of TOML's, and
    its numbers are read by the same ``int`` and ``float`` as ``tomllib``'s.
    """
    try:
        value, end = _JSON.raw_decode(src, start)
    except (ValueError, RecursionError):
        return None, start
    if _NOT_JSON.search(src, start, end) is not None:
        return None, start
    return value, end


def _array_end(src: str, start: int) -> int | None:
    """The index after the bracket closing the one at ``start``, if only array characters come between."""
    stop = _ARRAY_CHARS.match(src, start).end()
    depth = 0
    for bracket in _BRACKETS.finditer(src, start, stop):
        depth += 1 if bracket.group() == "[" else -1
        if depth == 0:
            return bracket.end()
    return None


def _toml_array(span: str) -> list | None:
    """The array ``span`` (its brackets balanced) as ``tomllib`` reads it, or None when unsure."""
    if _TOML_ARRAY.fullmatch(span) is None:
        return None
    try:
        if _NOT_DECIMAL.search(span) is None:
            return json.loads(_as_json(span))
        return _read_tokens(span)
    except (ValueError, RecursionError):
        return None


def _as_json(span: str) -> str:
    """A span of TOML decimal numbers (it matched the grammar) as JSON of the same numbers.

    The underscores (all between digits), the ``+`` signs in front of numbers
    and the trailing commas go; ``int`` and ``float`` read what is left as they
    read the TOML token.
    """
    return _TRAILING_COMMA.sub("", _LEADING_PLUS.sub("", span.replace("_", "")))


def _read_tokens(span: str) -> list:
    """A span that matched the TOML array grammar, as nested lists of numbers."""
    stack: list[list] = [[]]
    for token in _TOKENS.findall(span):
        if token == "[":
            inner: list = []
            stack[-1].append(inner)
            stack.append(inner)
        elif token == "]":
            stack.pop()
        elif token != ",":
            stack[-1].append(_number(token))
    return stack[0][0]


def _number(token: str) -> int | float:
    """A number token, converted as tomllib converts it (Python's int and float read the underscores)."""
    if token[-3:] in ("inf", "nan"):
        return float(token)
    if token[:2] in ("0x", "0o", "0b"):
        return int(token, 0)
    if "." in token or "e" in token or "E" in token:
        return float(token)
    return int(token, 0)


def _reduced(src: str, spans: list[_Span], tag: str) -> str:
    pieces = []
    pos = 0
    for index, span in enumerate(spans):
        pieces += [src[pos : span.start], f'"{tag}{index}"']
        pos = span.end
    pieces.append(src[pos:])
    return "".join(pieces)


def _put_back(src: str, spans: list[_Span]) -> dict[str, Any] | None:
    """The document with the parsed arrays put back, or None when the original must go to tomllib.

    A span that turns out not to be a value (it was inside a multi-line string
    or a comment) is dropped and the others are tried again; when the reduced
    text does not parse, the spans after ``{`` or ``,`` (perhaps inside a
    string) are dropped.
    """
    for _ in range(_ATTEMPTS):
        found = _certified(src, spans)
        if found is None:
            kept = [span for span in spans if span.line_start]
        else:
            data, paths = found
            if len(paths) == len(spans):
                for index, path in paths.items():
                    container: Any = data
                    for key in path[:-1]:
                        container = container[key]
                    container[path[-1]] = spans[index].value
                return data
            kept = [spans[index] for index in sorted(paths)]
        if not kept or len(kept) == len(spans):
            return None
        spans = kept
    return None


def _certified(src: str, spans: list[_Span]) -> tuple[dict[str, Any], dict[int, tuple]] | None:
    """The reduced document (first spelling) and the key path of each placeholder both parses hold there.

    None when the reduced text does not parse.
    """
    parses = []
    for tag in _PLACEHOLDER_TAGS:
        try:
            data = tomllib.loads(_reduced(src, spans, tag))
        except (ValueError, RecursionError):
            return None
        parses.append((data, _placeholder_paths(data, tag, len(spans))))
    (data, paths), (_, other) = parses
    return data, {index: path for index, path in paths.items() if other.get(index) == path}


def _placeholder_paths(data: dict[str, Any], tag: str, count: int) -> dict[int, tuple]:
    """Key path of each placeholder string found once in the parsed document."""
    found: dict[int, tuple] = {}
    twice: set[int] = set()
    stack: list[tuple[tuple, Any]] = [((), data)]
    while stack:
        path, node = stack.pop()
        for key, value in node.items() if isinstance(node, dict) else enumerate(node):
            if isinstance(value, str):
                index = _placeholder_index(value, tag, count)
                if index in found:
                    twice.add(index)
                elif index is not None:
                    found[index] = (*path, key)
            elif isinstance(value, (dict, list)):
                stack.append(((*path, key), value))
    return {index: path for index, path in found.items() if index not in twice}


def _placeholder_index(value: str, tag: str, count: int) -> int | None:
    if not value.startswith(tag):
        return None
    digits = value[len(tag) :]
    if not digits.isdecimal() or not digits.isascii() or str(int(digits)) != digits:
        return None
    index = int(digits)
    return index if index < count else None
