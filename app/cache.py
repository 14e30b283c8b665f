"""Thread-safe least-recently-used caches, bounded by entry count or by bytes (no viser)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable

import numpy as np


def nbytes_of(value: object) -> int:
    """Bytes held by the numpy arrays of a record (its attributes, one level deep), at least 1."""
    if isinstance(value, np.ndarray):
        return max(1, int(value.nbytes))
    fields = getattr(value, "__dict__", None) or {}
    if hasattr(value, "__dataclass_fields__"):
        fields = {name: getattr(value, name) for name in value.__dataclass_fields__}  # type: ignore[attr-defined]
    total = sum(int(v.nbytes) for v in fields.values() if isinstance(v, np.ndarray))
    return max(1, total)


class LRU:
    """Least-recently-used cache of at most ``size`` entries, or ``max_bytes`` bytes.

    Args:
        size: the most entries kept.
        max_bytes: the most bytes kept (as ``weigh`` counts them); None for no byte bound.
            An entry larger than the bound on its own is not kept at all.
        weigh: bytes of one value (default: its numpy arrays).
    """

    def __init__(
        self, size: int = 1 << 30, max_bytes: int | None = None, weigh: Callable[[object], int] = nbytes_of
    ) -> None:
        if size < 1:
            raise ValueError(f"LRU size: expected at least 1, got {size}")
        self._items: OrderedDict[Hashable, tuple[object, int]] = OrderedDict()
        self._size = size
        self._max_bytes = max_bytes
        self._weigh = weigh
        self._bytes = 0
        self._lock = threading.Lock()

    @property
    def nbytes(self) -> int:
        """Bytes currently held."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: Hashable) -> object | None:
        with self._lock:
            if key not in self._items:
                return None
            self._items.move_to_end(key)
            return self._items[key][0]

    def put(self, key: Hashable, value: object) -> None:
        weight = self._weigh(value) if self._max_bytes is not None else 0
        with self._lock:
            if key in self._items:
                self._bytes -= self._items.pop(key)[1]
            if self._max_bytes is not None and weight > self._max_bytes:
                return
            self._items[key] = (value, weight)
            self._bytes += weight
            while len(self._items) > self._size or (self._max_bytes is not None and self._bytes > self._max_bytes):
                _, (_, dropped) = self._items.popitem(last=False)
                self._bytes -= dropped
