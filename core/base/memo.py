"""A small thread-safe LRU map for results that are expensive and asked for again.

Used where a key is not hashable by :func:`functools.lru_cache` as it is
(arrays, pydantic models) and the caller builds a key of its own: the road
samples of a grid (:mod:`core.simulation.evaluation`), a design's spec-check rows
(:mod:`core.design.spec_check`).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable
from typing import Generic, TypeVar

import numpy as np

__all__ = ["LRU", "digest"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class LRU(Generic[K, V]):
    """The ``maxsize`` most recently used values, computed once each.

    Parameters
    ----------
    maxsize : int
        Entries kept; the least recently used goes first.

    Examples
    --------
    >>> calls = []
    >>> memo: LRU[str, int] = LRU(2)
    >>> memo.get_or_compute("a", lambda: calls.append("a") or 1)
    1
    >>> memo.get_or_compute("a", lambda: calls.append("a") or 1), calls
    (1, ['a'])
    """

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError(f"maxsize must be at least 1, got {maxsize}")
        self.maxsize = maxsize
        self._data: OrderedDict[K, V] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._data)

    def get_or_compute(self, key: K, compute: Callable[[], V]) -> V:
        """The value of ``key``; ``compute()`` it (outside the lock) when not kept.

        Two threads missing the same key at once both compute it; the values
        are equal, so either may stay.
        """
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                return self._data[key]
        value = compute()
        with self._lock:
            self._data[key] = value
            self._data.move_to_end(key)
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every entry."""
        with self._lock:
            self._data.clear()


def digest(parts: Iterable[object]) -> bytes:
    """A 16-byte key of arrays (dtype, shape and bytes) and other values (their ``repr``).

    Examples
    --------
    >>> digest([np.eye(2), "x"]) == digest([np.eye(2), "x"]) != digest([np.eye(2) * 2, "x"])
    True
    """
    h = hashlib.blake2b(digest_size=16)
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(repr(p).encode())
        h.update(b"\x00")
    return h.digest()
