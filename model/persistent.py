"""The on-disk half of the cache owner: what a game structure needs, kept between processes.

A new process pays for its imports and for building what a game structure
needs: the saddle point (python-control's Riccati solver, whose import alone
takes seconds), the discretised error model, and the CasADi cost graphs and
IPOPT solvers.  :class:`DiskCache` keeps them in files, so that the next
process that meets the same structure reads them instead:

* the saddle point and the error model as arrays (raw bytes behind a JSON
  header naming each array's dtype and shape: no pickle, nothing executed);
* CasADi Functions, IPOPT ``nlpsol`` solvers included, by CasADi's own
  serialisation (``Function.serialize`` / ``Function.deserialize``).  A
  graph that holds a Python ``Callback`` (the structured Σ∞ backend) cannot
  be serialised; it is rebuilt in every process.

Those payloads are written and read by :mod:`model.serialization`; this
module keeps them in files.

Where: ``$CCGAME_CACHE_DIR`` if set, else the user's cache directory
(``$XDG_CACHE_HOME/ccgame``, ``~/.cache/ccgame``; ``~/Library/Caches/ccgame``
on macOS, ``%LOCALAPPDATA%\\ccgame\\Cache`` on Windows).  Switched off by
``CCGAME_NO_CACHE=1`` (or ``ccgame --no-cache``); its size is bounded by
``$CCGAME_CACHE_MAX_MB`` (default :data:`DEFAULT_MAX_MB`), the least recently
used entries going first.

An entry is one file: a header line (the format, the kind of entry, the
versions of ccgame, of its source files, of CasADi, NumPy and Python, the
payload's length and SHA-256) and the payload.  Its name is a hash of the same
versions and of the key (the game's structure, the Σ∞ backend, the object's
name), so that installations of different versions sharing one directory do
not meet.  An entry whose header or checksum does not match (truncated,
corrupt, written by another version) is deleted and rebuilt, never trusted.
Writes go to a temporary file in the same directory and are moved into place
with ``os.replace``: a reader sees a whole entry or none, and two processes
that build the same entry at once both succeed, leaving one.  A directory
that cannot be written (read-only, full) is not an error: the package works
without it and says so once, with a :class:`CacheWarning`.

The one instance lives in :data:`model.cache.CACHE`;
:func:`model.cache.disk_cache_info` and ``clear_caches(disk=True)`` are its
public face.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .serialization import (
    MAX_PERSISTED_INSTRUCTIONS,
    decode_arrays,
    decode_functions,
    encode_arrays,
    encode_functions,
)

__all__ = [
    "DEFAULT_MAX_MB",
    "ENV_DIR",
    "ENV_MAX_MB",
    "ENV_OFF",
    "FORMAT",
    "MAX_PERSISTED_INSTRUCTIONS",
    "CacheWarning",
    "DiskCache",
    "DiskCacheInfo",
    "decode_arrays",
    "decode_functions",
    "default_directory",
    "encode_arrays",
    "encode_functions",
]

#: Environment variable naming the cache directory.
ENV_DIR = "CCGAME_CACHE_DIR"
#: Environment variable that switches the cache off (``1``, ``true``, ``yes``).
ENV_OFF = "CCGAME_NO_CACHE"
#: Environment variable with the size bound in MiB.
ENV_MAX_MB = "CCGAME_CACHE_MAX_MB"
#: Size bound of the cache directory, MiB, when :data:`ENV_MAX_MB` is not set.
DEFAULT_MAX_MB = 512
#: Version of the entry layout (the header and the payloads).
FORMAT = 1
MAGIC = b"ccgame-cache\n"
SUFFIX = ".ccgc"
TEMP_PREFIX = ".tmp-"
#: A temporary file older than this (seconds) was left by a process that died; eviction removes it.
STALE_TEMP_S = 3600.0


class CacheWarning(UserWarning):
    """The cache directory cannot be used (unwritable, full): the package works without it."""


def default_directory() -> Path:
    """Where the cache lives when :data:`ENV_DIR` is not set: the platform's user cache directory.

    Returns
    -------
    pathlib.Path
        ``$XDG_CACHE_HOME/ccgame`` or ``~/.cache/ccgame`` (Linux and other POSIX),
        ``~/Library/Caches/ccgame`` (macOS), ``%LOCALAPPDATA%\\ccgame\\Cache`` (Windows).
    """
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "ccgame" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "ccgame"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache") / "ccgame"


@dataclass(frozen=True)
class DiskCacheInfo:
    """What the cache directory holds.

    Attributes
    ----------
    directory : str
        Its location.
    enabled : bool
        Whether the package reads and writes it (``False`` with ``CCGAME_NO_CACHE``).
    entries : int
        Files of entries.
    size_bytes : int
        Their total size.
    max_bytes : int
        The size bound; beyond it the least recently used entries are deleted.
    """

    directory: str
    enabled: bool
    entries: int
    size_bytes: int
    max_bytes: int

    def format(self) -> str:
        """The location, the state, the entries and the sizes, one per line.

        Returns
        -------
        str
        """
        mib = 2**20
        return "\n".join(
            [
                f"location: {self.directory}",
                f"enabled: {'yes' if self.enabled else f'no ({ENV_OFF} or --no-cache)'}",
                f"entries: {self.entries}",
                (
                    f"size: {self.size_bytes / mib:.2f} MiB of {self.max_bytes / mib:.0f} MiB "
                    f"(bound: {ENV_MAX_MB}, least recently used first)"
                ),
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        """The fields by name.

        Returns
        -------
        dict
        """
        return dict(self.__dict__)


def _truthy(text: str | None) -> bool:
    return (text or "").strip().lower() in ("1", "true", "yes", "on")


def _source_fingerprint() -> str:
    """Names, sizes and modification times of the package's source files, hashed.

    A development checkout changes its code without changing its version; any
    edit changes this, so entries built by other code are not met.
    """
    root = Path(__file__).resolve().parents[1]
    parts: list[str] = []
    stack = [str(root / "model"), str(root / "nash")]
    while stack:
        folder = stack.pop()
        try:
            entries = sorted(os.scandir(folder), key=lambda e: e.name)
        except OSError:
            continue
        for e in entries:
            if e.name.endswith(".py"):
                st = e.stat()
                parts.append(f"{e.path}:{st.st_size}:{st.st_mtime_ns}")
            elif e.name != "__pycache__" and e.is_dir():
                stack.append(e.path)
    return hashlib.sha256(";".join(parts).encode()).hexdigest()[:16]


def _versions() -> dict[str, str]:
    import casadi
    import numpy

    from .version import __version__

    return {
        "ccgame": __version__,
        "source": _source_fingerprint(),
        "casadi": casadi.__version__,
        "numpy": numpy.__version__,
        "python": f"{sys.implementation.name}-{sys.version_info[0]}.{sys.version_info[1]}.{sys.version_info[2]}",
    }


class DiskCache:
    """Entries in files under one directory: checked on reading, written atomically, bounded in size.

    The settings are read from the environment at each use (:data:`ENV_DIR`,
    :data:`ENV_OFF`, :data:`ENV_MAX_MB`), so a test or a command can change
    them for a while; :meth:`disabled` switches the cache off within a block.

    Parameters
    ----------
    versions : mapping of str to str, optional
        What an entry must have been written by (default: this ccgame, its
        source files, CasADi, NumPy and Python).  Tests pass others to make
        foreign entries.
    """

    def __init__(self, versions: Mapping[str, str] | None = None) -> None:
        self._versions = dict(versions) if versions is not None else None
        self._off = 0
        self._warned = False
        self._unusable: str | None = None  # the directory that failed, while it stays the one in use

    @property
    def versions(self) -> dict[str, str]:
        """The versions every entry is written with and checked against."""
        if self._versions is None:
            self._versions = _versions()
        return self._versions

    @property
    def directory(self) -> Path:
        """The cache directory now in force."""
        given = os.environ.get(ENV_DIR)
        return Path(given).expanduser() if given else default_directory()

    @property
    def enabled(self) -> bool:
        """Whether entries are read and written now."""
        return not self._off and not _truthy(os.environ.get(ENV_OFF))

    @property
    def max_bytes(self) -> int:
        """The size bound, bytes (:data:`ENV_MAX_MB` MiB; raises :class:`~model.errors.OptionError` for a value that is not a number >= 0)."""
        text = os.environ.get(ENV_MAX_MB)
        if not text:
            return DEFAULT_MAX_MB * 2**20
        try:
            mb = float(text)
        except ValueError:
            mb = math.nan
        if not (math.isfinite(mb) and mb >= 0):
            from .errors import OptionError

            raise OptionError(f"{ENV_MAX_MB} must be a number of MiB >= 0, got {text!r}")
        return int(mb * 2**20)

    @contextlib.contextmanager
    def disabled(self) -> Iterator[None]:
        """Within the block, nothing is read or written (child processes inherit :data:`ENV_OFF`).

        Yields
        ------
        None
        """
        self._off += 1
        before = os.environ.get(ENV_OFF)
        os.environ[ENV_OFF] = "1"
        try:
            yield
        finally:
            self._off -= 1
            if before is None:
                os.environ.pop(ENV_OFF, None)
            else:
                os.environ[ENV_OFF] = before

    def path(self, kind: str, key: bytes) -> Path:
        """The file of the entry ``(kind, key)`` in the current directory.

        Parameters
        ----------
        kind : str
            What the entry holds (``"arrays"``, ``"functions"``).
        key : bytes
            Names the entry.

        Returns
        -------
        pathlib.Path
        """
        h = hashlib.sha256()
        h.update(json.dumps(self.versions, sort_keys=True).encode())
        h.update(b"\0" + kind.encode() + b"\0" + key)
        return self.directory / f"{h.hexdigest()[:40]}{SUFFIX}"

    def header(self, kind: str, payload: bytes) -> bytes:
        """The header line of an entry holding ``payload``.

        Parameters
        ----------
        kind : str
            What the entry holds.
        payload : bytes
            Its content.

        Returns
        -------
        bytes
            The magic line and the JSON header line.
        """
        head = {
            "format": FORMAT,
            "kind": kind,
            "versions": self.versions,
            "length": len(payload),
            "sha256": hashlib.sha256(payload).hexdigest(),
        }
        return MAGIC + json.dumps(head, sort_keys=True).encode() + b"\n"

    def load(self, kind: str, key: bytes) -> bytes | None:
        """The payload of an entry, or ``None`` when there is none that can be trusted.

        An entry whose header, length or checksum does not match is deleted.

        Parameters
        ----------
        kind : str
            What the entry holds.
        key : bytes
            Names the entry.

        Returns
        -------
        bytes or None
        """
        if not self.enabled:
            return None
        path = self.path(kind, key)
        try:
            data = path.read_bytes()
        except OSError:
            return None
        payload = self.verified(kind, data)
        if payload is None:
            self.discard(path)
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # the recency that eviction reads
        return payload

    def verified(self, kind: str, data: bytes) -> bytes | None:
        """The payload of the bytes of an entry, or ``None`` unless its header and checksum match.

        Parameters
        ----------
        kind : str
            What the entry must hold.
        data : bytes
            The file's content.

        Returns
        -------
        bytes or None
        """
        if not data.startswith(MAGIC):
            return None
        end = data.find(b"\n", len(MAGIC))
        if end < 0:
            return None
        try:
            head = json.loads(data[len(MAGIC) : end])
        except ValueError:
            return None
        payload = data[end + 1 :]
        ok = (
            isinstance(head, dict)
            and head.get("format") == FORMAT
            and head.get("kind") == kind
            and head.get("versions") == self.versions
            and head.get("length") == len(payload)
            and head.get("sha256") == hashlib.sha256(payload).hexdigest()
        )
        return payload if ok else None

    def discard(self, path: Path) -> None:
        """Delete one entry's file (a missing one is no error).

        Parameters
        ----------
        path : pathlib.Path
            The file.
        """
        with contextlib.suppress(OSError):
            path.unlink()

    def store(self, kind: str, key: bytes, payload: bytes) -> bool:
        """Write an entry atomically; on a directory that cannot be written, warn once and go on without.

        Parameters
        ----------
        kind : str
            What the entry holds.
        key : bytes
            Names the entry.
        payload : bytes
            Its content.

        Returns
        -------
        bool
            Whether the entry was written.
        """
        if not self.enabled:
            return False
        directory = self.directory
        if self._unusable == str(directory):
            return False
        import tempfile

        path = self.path(kind, key)
        tmp = None
        try:
            directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=SUFFIX, dir=directory)
            with os.fdopen(fd, "wb") as f:
                f.write(self.header(kind, payload))
                f.write(payload)
            os.replace(tmp, path)
            tmp = None
        except OSError as exc:
            self._unusable = str(directory)
            self._warn(directory, exc)
            return False
        finally:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
        self.evict()
        return True

    def _warn(self, directory: Path, exc: OSError) -> None:
        if self._warned:
            return
        self._warned = True
        reason = exc.strerror or type(exc).__name__
        warnings.warn(
            f"ccgame: the cache directory {directory} cannot be written ({reason}); working without it "
            f"(set {ENV_DIR} to another directory, or {ENV_OFF}=1)",
            CacheWarning,
            stacklevel=2,
        )

    def _entries(self) -> list[tuple[float, int, Path]]:
        """``(mtime, size, path)`` of every entry; stale temporary files are removed on the way."""
        out = []
        now = time.time()
        try:
            scan = list(os.scandir(self.directory))
        except OSError:
            return []
        for e in scan:
            try:
                if e.name.endswith(SUFFIX) and e.is_file():
                    st = e.stat()
                    if e.name.startswith(TEMP_PREFIX):
                        if now - st.st_mtime > STALE_TEMP_S:
                            self.discard(Path(e.path))
                        continue
                    out.append((st.st_mtime, st.st_size, Path(e.path)))
            except OSError:
                continue
        return out

    def evict(self) -> int:
        """Delete the least recently used entries until the directory is within :attr:`max_bytes`.

        Returns
        -------
        int
            Entries deleted.
        """
        entries = sorted(self._entries())
        total = sum(size for _, size, _ in entries)
        bound = self.max_bytes
        deleted = 0
        for _, size, path in entries:
            if total <= bound:
                break
            self.discard(path)
            total -= size
            deleted += 1
        return deleted

    def clear(self) -> int:
        """Delete every entry (and temporary file) in the directory; nothing else is touched.

        Returns
        -------
        int
            Entries deleted.
        """
        entries = self._entries()
        for _, _, path in entries:
            self.discard(path)
        with contextlib.suppress(OSError):
            for e in os.scandir(self.directory):
                if e.name.startswith(TEMP_PREFIX) and e.name.endswith(SUFFIX):
                    self.discard(Path(e.path))
        return len(entries)

    def info(self) -> DiskCacheInfo:
        """What the directory holds.

        Returns
        -------
        DiskCacheInfo
        """
        entries = self._entries()
        return DiskCacheInfo(
            directory=str(self.directory),
            enabled=self.enabled,
            entries=len(entries),
            size_bytes=sum(size for _, size, _ in entries),
            max_bytes=self.max_bytes,
        )
