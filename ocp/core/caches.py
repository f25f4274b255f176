"""Every cache of the package, in one place: named, bounded, keyed by content.

What a computation keeps for the next one with the same inputs (a URDF's CasADi functions, a
table file's spline, a signal's values on a grid, a Function's maps) lives in a :class:`Cache`
made here by :func:`cache` (or :func:`memoize` for a function of hashable arguments).  Each one

- has a name and a size: the least recently used entry goes first when it is full (a
  long-lived process, a sweep worker serving many specs, keeps a bounded memory);
- is keyed by content: a file read by the SHA-256 of its bytes (:func:`text_digest`), a
  CasADi Function by the SHA-256 of its serialization (:func:`function_digest`), a spec's
  part by its value; a file touched but unchanged is still a hit, a file changed in place is
  a miss whatever its size and modification time;
- counts its hits and misses (:func:`stats`, for benchmarks), and :func:`clear` empties every
  one of them at once (tests, and a worker between unrelated jobs).

A cached value is what a new computation would give, to the bit: dropping any entry (or all)
changes times, never numbers.
"""
from __future__ import annotations

import functools
import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable

__all__ = ["Cache", "cache", "clear", "forget", "function_digest", "kept_on", "memoize", "names", "stats", "text_digest"]

_MISSING = object()


class Cache:
    """A named least-recently-used mapping of at most ``size`` entries (and ``max_bytes``).

    Parameters
    ----------
    name : str
        Its name in :func:`stats`.
    size : int
        The most entries kept.
    max_bytes : int, optional
        With ``weigh``, the most bytes kept (the most recent entry is kept whatever it weighs).
    weigh : callable, optional
        ``weigh(value) -> int``, the bytes an entry takes.
    """

    def __init__(self, name: str, size: int, max_bytes: int | None = None, weigh: Callable | None = None):
        if size < 1:
            raise ValueError(f"cache {name!r}: expected a size >= 1, got {size}")
        self.name, self.size, self.max_bytes, self.weigh = name, int(size), max_bytes, weigh
        self._data: OrderedDict = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, key) -> bool:
        return key in self._data

    def get(self, key: Hashable, default=None):
        """The value of ``key`` (now the most recent), or ``default``; counts a hit or a miss."""
        with self._lock:
            value = self._data.get(key, _MISSING)
            if value is _MISSING:
                self.misses += 1
                return default
            self.hits += 1
            self._data.move_to_end(key)
            return value

    def put(self, key: Hashable, value) -> None:
        """Keep ``value`` under ``key``, dropping the least recent entries past the bounds."""
        with self._lock:
            if key in self._data:
                self._bytes -= self._weight(self._data.pop(key))
            self._data[key] = value
            self._bytes += self._weight(value)
            while len(self._data) > self.size or (
                    self.max_bytes is not None and len(self._data) > 1 and self._bytes > self.max_bytes):
                _, old = self._data.popitem(last=False)
                self._bytes -= self._weight(old)

    def get_or_make(self, key: Hashable, make: Callable[[], object]):
        """The value of ``key``, made by ``make()`` and kept on a miss."""
        value = self.get(key, _MISSING)
        if value is _MISSING:
            value = make()
            self.put(key, value)
        return value

    def clear(self) -> None:
        """Drop every entry and reset the counts."""
        with self._lock:
            self._data.clear()
            self._bytes = 0
            self.hits = self.misses = 0

    def stats(self) -> dict:
        """``{"hits", "misses", "size", "max_size"}`` of this cache."""
        return {"hits": self.hits, "misses": self.misses, "size": len(self._data), "max_size": self.size}

    def _weight(self, value) -> int:
        return int(self.weigh(value)) if self.weigh is not None else 0


_ALL: dict[str, Cache] = {}  # the registry of the caches (by name), not a cache itself


def cache(name: str, size: int, max_bytes: int | None = None, weigh: Callable | None = None) -> Cache:
    """The cache ``name``, made (and registered for :func:`clear` and :func:`stats`) on first use."""
    hit = _ALL.get(name)
    if hit is None:
        hit = _ALL[name] = Cache(name, size, max_bytes, weigh)
    return hit


def memoize(name: str, size: int):
    """Decorator: the function's results kept in the cache ``name``, keyed by its (hashable) arguments.

    ``fn.cache`` is that cache; an unhashable argument is an error (as with ``functools.lru_cache``).
    """
    def wrap(fn):
        store = cache(name, size)

        @functools.wraps(fn)
        def cached(*args, **kwargs):
            key = (args, tuple(sorted(kwargs.items())))
            return store.get_or_make(key, lambda: fn(*args, **kwargs))

        cached.cache = store
        return cached
    return wrap


def clear() -> None:
    """Empty every cache (and reset its counts)."""
    for c in _ALL.values():
        c.clear()


def stats() -> dict[str, dict]:
    """Per cache name, its hits, misses, size and maximum size."""
    return {name: c.stats() for name, c in sorted(_ALL.items())}


def names() -> tuple[str, ...]:
    """The names of the caches made so far."""
    return tuple(sorted(_ALL))


def kept_on(obj, name: str, key: Hashable, make: Callable[[], object]):
    """``make()``, kept on ``obj`` under ``(name, key)``: made once per object and key.

    The per-key counterpart of :func:`functools.cached_property` (a phase's CasADi Functions
    on its problem, say): what is kept is state of the object and goes with it, so it is
    neither bounded nor emptied by :func:`clear`; :func:`forget` drops it when what it was
    made from changes (a transcription's parameter values).
    """
    kept = obj.__dict__.get(_KEPT)
    if kept is None:
        kept = obj.__dict__[_KEPT] = {}
    store = kept.get(name)
    if store is None:
        store = kept[name] = {}
    if key not in store:
        store[key] = make()
    return store[key]


def forget(obj, name: str) -> None:
    """Drop what :func:`kept_on` keeps on ``obj`` under ``name``."""
    obj.__dict__.get(_KEPT, {}).pop(name, None)


_KEPT = "_kept_results"


def text_digest(text: str | bytes) -> str:
    """SHA-256 (hex) of a file's text or bytes: the key of what is read from it."""
    return hashlib.sha256(text.encode() if isinstance(text, str) else text).hexdigest()


def function_digest(fn) -> str:
    """SHA-256 (hex) of a CasADi Function's serialization: equal digests, equal instructions and constants."""
    return hashlib.sha256(fn.serialize().encode()).hexdigest()
