"""The payloads of the disk cache (:mod:`model.persistent`) as bytes: numeric arrays, and CasADi Functions.

* Arrays, numbers and strings by name (:func:`encode_arrays`): a JSON header
  line naming each array's dtype and shape, then the raw bytes — no pickle,
  nothing executed on reading.
* CasADi Functions, IPOPT ``nlpsol`` solvers included, alone or in a tuple or
  dict (:func:`encode_functions`): CasADi's own serialisation
  (``Function.serialize`` / ``Function.deserialize``), compressed.  A graph
  that holds a Python ``Callback`` (the structured Σ∞ backend) cannot be
  serialised, and one above :data:`MAX_PERSISTED_INSTRUCTIONS` is not worth
  it: both are rebuilt in every process.

The entry around a payload (its header, checksum and file) is
:class:`model.persistent.DiskCache`'s.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from typing import Any

__all__ = [
    "MAX_PERSISTED_INSTRUCTIONS",
    "decode_arrays",
    "decode_functions",
    "encode_arrays",
    "encode_functions",
]

#: Functions with more instructions than this are not written to disk (rebuilding them is cheaper).
MAX_PERSISTED_INSTRUCTIONS = 50_000


def _pack(header: Any, blobs: list[bytes]) -> bytes:
    """A JSON header line (with each blob's length) and the blobs after it."""
    head = json.dumps({"header": header, "lengths": [len(b) for b in blobs]}).encode()
    return b"".join([head, b"\n", *blobs])


def _unpack(data: bytes) -> tuple[Any, list[bytes]]:
    end = data.index(b"\n")
    doc = json.loads(data[:end])
    blobs, at = [], end + 1
    for n in doc["lengths"]:
        blobs.append(data[at : at + n])
        at += n
    if at != len(data):
        raise ValueError(f"payload of {len(data)} bytes, its header accounts for {at}")
    return doc["header"], blobs


def encode_arrays(values: Mapping[str, Any]) -> bytes:
    """Numeric arrays, numbers and strings by name, as bytes: a JSON header, then the raw arrays.

    Parameters
    ----------
    values : mapping of str to array_like or str
        Numeric arrays and numbers (stored with their dtype and shape) or strings.

    Returns
    -------
    bytes
    """
    import numpy as np

    header, blobs = [], []
    for name, value in values.items():
        if isinstance(value, str) or (isinstance(value, np.ndarray) and value.dtype.kind == "U"):
            header.append([name, "str", str(value)])
            continue
        arr = np.array(value, order="C")
        if arr.dtype.kind not in "biuf":
            raise TypeError(f"{name}: only numeric arrays and strings are kept, got dtype {arr.dtype}")
        header.append([name, arr.dtype.str, list(arr.shape)])
        blobs.append(arr.tobytes())
    return _pack(header, blobs)


def decode_arrays(data: bytes) -> dict[str, Any]:
    """The values of :func:`encode_arrays`: numeric arrays (new, writable) and strings.

    Parameters
    ----------
    data : bytes
        The payload.

    Returns
    -------
    dict
        ``numpy.ndarray`` (0-d for numbers) or ``str`` by name.

    Raises
    ------
    ValueError
        The payload is not one :func:`encode_arrays` wrote.
    """
    import numpy as np

    header, blobs = _unpack(data)
    out: dict[str, Any] = {}
    it = iter(blobs)
    for name, dtype, shape in header:
        if dtype == "str":
            out[name] = shape
        else:
            out[name] = np.frombuffer(next(it), dtype=np.dtype(dtype)).reshape(shape).copy()
    return out


def encode_functions(obj: Any) -> bytes | None:
    """A CasADi Function, or a tuple or dict of them, serialised; ``None`` if one cannot be.

    Parameters
    ----------
    obj : casadi.Function or tuple or dict of casadi.Function
        What to keep.  A Function holding a Python ``Callback`` cannot be serialised.

    Returns
    -------
    bytes or None
        The Functions' names and ``serialize()`` texts, compressed with zlib.
    """
    import casadi as ca

    if isinstance(obj, ca.Function):
        shape, items = "one", [("", obj)]
    elif isinstance(obj, tuple) and all(isinstance(f, ca.Function) for f in obj):
        shape, items = "tuple", [(str(i), f) for i, f in enumerate(obj)]
    elif isinstance(obj, dict) and all(isinstance(f, ca.Function) for f in obj.values()):
        shape, items = "dict", [(str(k), f) for k, f in obj.items()]
    else:
        return None
    if any(_instructions(f) > MAX_PERSISTED_INSTRUCTIONS for _, f in items):
        # A graph this large (the truncated series at t_p = 400 has about 4e5 instructions at n = 3) takes
        # longer to serialise, compress, write and read back than to build: it is rebuilt instead.
        return None
    try:
        texts = [f.serialize().encode() for _, f in items]
    except RuntimeError:  # a Callback (or another node without serialisation) in the graph
        return None
    # CasADi's text form spends a letter per half byte: compressed, it shrinks about six times.
    return zlib.compress(_pack({"shape": shape, "names": [name for name, _ in items]}, texts), 1)


def _instructions(f: Any) -> int:
    """Instructions of an expression graph (SX or MX); 0 for other Functions (solvers, whose own size is small)."""
    return f.n_instructions() if f.is_a("SXFunction") or f.is_a("MXFunction") else 0


def decode_functions(data: bytes) -> Any:
    """The object of :func:`encode_functions`.

    Parameters
    ----------
    data : bytes
        The payload.

    Returns
    -------
    casadi.Function or tuple or dict of casadi.Function

    Raises
    ------
    ValueError
        The payload is not one :func:`encode_functions` wrote.
    """
    import casadi as ca

    try:
        header, texts = _unpack(zlib.decompress(data))
        shape = header["shape"]
        functions = [(name, ca.Function.deserialize(t.decode())) for name, t in zip(header["names"], texts)]
    except (KeyError, TypeError, RuntimeError, UnicodeDecodeError, zlib.error) as exc:
        raise ValueError(f"not a serialised Function bundle: {exc}") from None
    if shape == "one" and len(functions) == 1:
        return functions[0][1]
    if shape == "tuple":
        return tuple(f for _, f in functions)
    if shape == "dict":
        return dict(functions)
    raise ValueError(f"not a serialised Function bundle: shape {shape!r}")
