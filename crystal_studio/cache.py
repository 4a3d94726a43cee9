"""A small thread-safe least-recently-used cache, shared by every load and compile stage."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class LRUCache(Generic[V]):
    """Keeps the ``size`` most recently used values.

    ``get(key, build)`` returns the cached value or builds, stores and returns
    it. ``build`` runs outside the lock, so a slow load does not block other
    threads' hits; two threads missing the same key both build, the last wins.
    """

    def __init__(self, size: int):
        self.size = size
        self._d: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, build: Callable[[], V]) -> V:
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                return self._d[key]
        value = build()
        with self._lock:
            self._d[key] = value
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return value

    def put(self, key: Hashable, value: V) -> None:
        """Cache ``value`` for ``key`` (replacing what was there)."""
        with self._lock:
            self._d[key] = value
            self._d.move_to_end(key)
            while len(self._d) > self.size:
                self._d.popitem(last=False)

    def peek(self, key: Hashable) -> V | None:
        """The value cached for ``key``, or None (nothing is built)."""
        with self._lock:
            return self._d.get(key)

    def clear(self) -> None:
        with self._lock:
            self._d.clear()

    def __len__(self) -> int:
        return len(self._d)
