"""The one owner of what the package builds and keeps between calls.

Everything that outlives a call hangs off :data:`CACHE`, in a tree whose
every level is bounded::

    CACHE
    ├── saddle points and error models, one per game structure
    ├── memoised index tables (pure functions of a size, see memoized)
    └── CostGraphs, one per game structure and Σ∞ backend
        ├── what later steps build from the graphs (Derived.derived):
        │   KKT Functions, the MCP and Fischer–Burmeister solvers, each
        │   player's graphs and IPOPT solvers, mapped Functions, numeric buffers
        └── one CostModel per game (the graphs bound to its theta)
            └── what is built for that game (Derived.derived):
                its KKT system, each player's best-response problem

A game *structure* is everything but the communication costs and
``cost_per`` (:attr:`model.Game.structure_key`): games of one structure share
their graphs, so a sweep over the prices builds once.  Dropping a structure
(least recently used first, beyond :data:`MAX_STRUCTURES`) drops everything
built on it; :func:`clear_caches` drops everything.  Nothing else in the
package keeps state between calls.

Between processes
-----------------
What a structure needs is also kept on disk (:mod:`model.persistent`, the
directory of :func:`disk_cache_info`): the saddle point and the error model
as arrays, and the CasADi Functions and IPOPT solvers that the graphs and the
objects built on them make through :meth:`Derived.persistent`, so that a new
process that meets a known structure reads them instead of building them (and
never imports python-control).  A graph that cannot be serialised (a Python
``Callback``) is built as before.  ``clear_caches(disk=True)`` empties the
directory too; ``CCGAME_NO_CACHE=1`` switches it off.
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:  # the disk half is imported on first use: ``ccgame --help`` needs none of it
    from .persistent import DiskCache, DiskCacheInfo

__all__ = [
    "CACHE",
    "MAX_DERIVED",
    "MAX_GAMES",
    "MAX_STRUCTURES",
    "BoundedMemo",
    "CacheInfo",
    "Derived",
    "ModelCache",
    "cache_info",
    "clear_caches",
    "disk_cache_info",
    "memoized",
]

T = TypeVar("T")

#: Game structures (× Σ∞ backends, for the graphs) kept: saddle points, error models, cost graphs.
MAX_STRUCTURES = 16
#: Games kept per cost graphs (their cost models and what is built for each).
MAX_GAMES = 64
#: Objects kept per owner of derived objects (solvers, mapped Functions, per-player problems).
MAX_DERIVED = 256


class BoundedMemo:
    """A least-recently-used map from keys to built objects, at most ``size`` of them.

    Parameters
    ----------
    size : int
        Largest number of entries; the least recently used goes first.
    """

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._items: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, key: Hashable, build: Callable[[], T]) -> T:
        """The object under ``key``, built by ``build()`` on first use.

        Parameters
        ----------
        key : hashable
            Names the object.
        build : callable
            Called with no argument when ``key`` is missing; an exception it
            raises propagates and nothing is stored.

        Returns
        -------
        object
            The stored (or newly built) object.
        """
        items = self._items
        try:
            value = items[key]
        except KeyError:
            value = build()
            items[key] = value
            while len(items) > self.size:
                items.popitem(last=False)
            return value
        items.move_to_end(key)
        return value

    def clear(self) -> None:
        """Drop every entry."""
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    def values(self) -> list[Any]:
        """The stored objects, least recently used first.

        Returns
        -------
        list
            The values, without touching their recency.
        """
        return list(self._items.values())


class Derived:
    """Mixin: objects a later step of the pipeline builds from this one, kept with it.

    The graphs of a structure and the cost model of a game are such owners:
    :mod:`nash` builds its solvers and problems through :meth:`derived`, so
    that they live exactly as long as what they were built from, and the
    package never imports upwards to do so.
    """

    _derived: BoundedMemo

    def derived(self, key: Hashable, build: Callable[[], T]) -> T:
        """The object under ``key`` built from this one, built by ``build()`` on first use.

        Parameters
        ----------
        key : hashable
            Names the object, e.g. ``"mcp_solver"`` or ``("player", 1)``.
        build : callable
            Builds it (no arguments).

        Returns
        -------
        object
        """
        memo = self.__dict__.get("_derived")
        if memo is None:
            memo = self.__dict__["_derived"] = BoundedMemo(MAX_DERIVED)
        return memo.get(key, build)

    def persistent(self, key: Hashable, build: Callable[[], T]) -> T:
        """Like :meth:`derived`, for CasADi Functions that are also kept on disk between processes.

        The owner's ``disk_scope`` (bytes naming its structure, set by the
        owner when its graphs can be serialised) and ``key`` name the entry;
        without a scope this is :meth:`derived`.

        Parameters
        ----------
        key : hashable
            Names the object; its ``repr`` must be the same in every process.
        build : callable
            Builds it (no arguments): a ``casadi.Function``, or a tuple or dict of them.

        Returns
        -------
        object
            The stored, loaded or newly built object.
        """
        scope = self.__dict__.get("disk_scope")
        if scope is None:
            return self.derived(key, build)
        return self.derived(key, lambda: CACHE.functions(scope + b"\0" + repr(key).encode(), build))

    def derived_count(self) -> int:
        """How many derived objects are kept.

        Returns
        -------
        int
            Entries of this object's table of derived objects (0 before the first).
        """
        memo = self.__dict__.get("_derived")
        return 0 if memo is None else len(memo)


@dataclass(frozen=True)
class CacheInfo:
    """What :data:`CACHE` holds.

    Attributes
    ----------
    saddle_points, error_models, graphs : int
        Entries of each per-structure table.
    games : int
        Cost models of single games, over all graphs.
    derived : int
        Objects built from the graphs and the cost models.
    tables : int
        Memoised index tables.
    """

    saddle_points: int
    error_models: int
    graphs: int
    games: int
    derived: int
    tables: int

    def format(self) -> str:
        """One line per table.

        Returns
        -------
        str
            ``name: count`` lines, in the order of the fields.
        """
        return "\n".join(f"{name.replace('_', ' ')}: {value}" for name, value in self.__dict__.items())


class ModelCache:
    """The owner of every object the package keeps between calls (see the module docstring).

    Parameters
    ----------
    max_structures : int
        Entries of each per-structure table.
    """

    def __init__(self, max_structures: int = MAX_STRUCTURES) -> None:
        self._saddle = BoundedMemo(max_structures)
        self._error_models = BoundedMemo(max_structures)
        self._graphs = BoundedMemo(max_structures)
        self._tables: list[Any] = []
        self._disk: DiskCache | None = None

    @property
    def disk(self) -> DiskCache:
        """The entries kept between processes (:class:`model.persistent.DiskCache`), made on first use."""
        if self._disk is None:
            from .persistent import DiskCache

            self._disk = DiskCache()
        return self._disk

    @disk.setter
    def disk(self, value: DiskCache) -> None:
        self._disk = value

    def persisted(
        self,
        kind: str,
        key: bytes,
        build: Callable[[], T],
        encode: Callable[[T], bytes | None],
        decode: Callable[[bytes], T],
    ) -> T:
        """The object of the disk entry ``(kind, key)``, else built by ``build()`` and written there.

        An entry that does not decode is deleted and the object rebuilt; an
        object that does not encode (``encode`` returns ``None``) is returned
        without being written.

        Parameters
        ----------
        kind : str
            What the entry holds (``"arrays"``, ``"functions"``).
        key : bytes
            Names the entry.
        build : callable
            Builds the object (no arguments); an exception it raises propagates and nothing is written.
        encode, decode : callable
            Object to payload bytes and back.

        Returns
        -------
        object
        """
        disk = self.disk
        data = disk.load(kind, key)
        if data is not None:
            try:
                return decode(data)
            except Exception:  # noqa: BLE001 - an entry that does not decode is never trusted: rebuild
                disk.discard(disk.path(kind, key))
        obj = build()
        if disk.enabled:
            payload = encode(obj)
            if payload is not None:
                disk.store(kind, key, payload)
        return obj

    def functions(self, key: bytes, build: Callable[[], T]) -> T:
        """CasADi Functions kept on disk under ``key`` (see :meth:`Derived.persistent`).

        Parameters
        ----------
        key : bytes
            Names the entry.
        build : callable
            Builds a ``casadi.Function`` or a tuple or dict of them.

        Returns
        -------
        object
        """
        from .serialization import decode_functions, encode_functions

        return self.persisted("functions", key, build, encode_functions, decode_functions)

    def arrays(
        self, name: str, key: bytes, build: Callable[[], T], decode: Callable[[dict[str, Any]], T]
    ) -> T:
        """An object of arrays kept on disk: ``build()``'s result has ``to_arrays()``, ``decode`` reads it back.

        Parameters
        ----------
        name : str
            What the object is (``"saddle_point"``), part of the entry's key.
        key : bytes
            The game's structure key.
        build : callable
            Builds the object (no arguments).
        decode : callable
            Mapping of arrays (as written by ``to_arrays()``) to the object.

        Returns
        -------
        object
        """
        from .serialization import decode_arrays, encode_arrays

        return self.persisted(
            "arrays",
            name.encode() + b"\0" + key,
            build,
            lambda obj: encode_arrays(obj.to_arrays()),
            lambda data: decode(decode_arrays(data)),
        )

    def saddle_point(self, key: Hashable, build: Callable[[], T]) -> T:
        """The saddle point of a structure, built by ``build()`` on first use.

        Parameters
        ----------
        key : hashable
            Names it: the game's structure key.
        build : callable
            Builds it (no arguments); an exception it raises propagates and nothing is stored.

        Returns
        -------
        object
            The stored (or newly built) object.
        """
        return self._saddle.get(key, build)

    def error_model(self, key: Hashable, build: Callable[[], T]) -> T:
        """The error model of a structure, built by ``build()`` on first use.

        Parameters
        ----------
        key : hashable
            Names it: the game's structure key.
        build : callable
            Builds it (no arguments); an exception it raises propagates and nothing is stored.

        Returns
        -------
        object
            The stored (or newly built) object.
        """
        return self._error_models.get(key, build)

    def graphs(self, key: Hashable, build: Callable[[], T]) -> T:
        """The cost graphs of a structure and backend, built by ``build()`` on first use.

        Parameters
        ----------
        key : hashable
            Names it: the structure key, the backend's name and its truncation.
        build : callable
            Builds it (no arguments); an exception it raises propagates and nothing is stored.

        Returns
        -------
        object
            The stored (or newly built) object.
        """
        return self._graphs.get(key, build)

    def register_table(self, memo: Any) -> None:
        """Keep a memoised function (``functools.lru_cache``) so that :meth:`clear` empties it.

        Parameters
        ----------
        memo : functools._lru_cache_wrapper
            The memoised function (anything with ``cache_clear`` and ``cache_info``).
        """
        self._tables.append(memo)

    def clear(self) -> None:
        """Drop everything: structures, what was built on them, and the memoised tables."""
        self._saddle.clear()
        self._error_models.clear()
        self._graphs.clear()
        for memo in self._tables:
            memo.cache_clear()

    def info(self) -> CacheInfo:
        """Counts of what is kept.

        Returns
        -------
        CacheInfo
        """
        graphs = self._graphs.values()
        games = [cm for g in graphs for cm in _games_of(g)]
        return CacheInfo(
            saddle_points=len(self._saddle),
            error_models=len(self._error_models),
            graphs=len(graphs),
            games=len(games),
            derived=sum(o.derived_count() for o in [*graphs, *games]),
            tables=sum(m.cache_info().currsize for m in self._tables),
        )


def _games_of(graphs: Any) -> list[Any]:
    memo = getattr(graphs, "games", None)
    return [] if memo is None else memo.values()


#: The one owner.
CACHE = ModelCache()


def memoized(maxsize: int) -> Callable[[Callable[..., T]], Callable[..., T]]:
    """Decorator: ``functools.lru_cache(maxsize)`` for a pure function of sizes, emptied by :func:`clear_caches`.

    Parameters
    ----------
    maxsize : int
        Entries kept.

    Returns
    -------
    callable
        The decorator.
    """

    def wrap(f: Callable[..., T]) -> Callable[..., T]:
        cached = functools.lru_cache(maxsize=maxsize)(f)
        CACHE.register_table(cached)
        return cached

    return wrap


def clear_caches(disk: bool = False) -> None:
    """Drop every built graph, solver, problem and table the package keeps.

    The next call that needs one builds it again (or reads it from the disk
    cache).  Objects a caller still holds (a :class:`~model.CostModel`, say)
    keep working.

    Parameters
    ----------
    disk : bool
        Also delete every entry of the disk cache (:func:`disk_cache_info`).

    Examples
    --------
    >>> from model import clear_caches, cache_info
    >>> clear_caches()
    >>> cache_info().graphs
    0
    """
    CACHE.clear()
    if disk:
        CACHE.disk.clear()


def disk_cache_info() -> DiskCacheInfo:
    """Where the disk cache is, whether it is on, and what it holds (:class:`~model.persistent.DiskCacheInfo`).

    Returns
    -------
    DiskCacheInfo
    """
    return CACHE.disk.info()


def cache_info() -> CacheInfo:
    """What the package keeps between calls (see :class:`CacheInfo`).

    Returns
    -------
    CacheInfo
    """
    return CACHE.info()
