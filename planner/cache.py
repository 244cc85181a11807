"""Caches bounded in bytes: one least-recently-used store shared by named tables (docs/design.md, Resources).

A planning call keeps what it computes (swept checks, clearing estimates, approachable sides) so that it asks no
question twice; within one call that memory is small. An environment that plans a new world state at every step
(``relopush/Rearrange-v0``) keeps these caches from state to state, since their entries are pure functions of
their keys (a push and an obstacle pose, the box poses of a state), and would grow without bound. So such a cache
is a :class:`CacheTable`: a named view of one :class:`ByteCache`, which keeps the total estimated size of all its
entries under a budget in bytes and drops the least recently used entries beyond it. Without a budget (one
planning call) nothing is dropped, nothing is sized and a lookup costs about what a ``dict`` lookup does.

Sizes are estimated by :func:`estimate_nbytes`: the memory of the objects an entry holds (numpy arrays with the
arrays they are views of, containers, dataclasses, bytes, numbers), each object once per entry, plus the key and
the store's own bookkeeping. An object shared by several entries is counted in each, so the estimate errs high.
Dropping an entry only means computing it again.
"""

from __future__ import annotations

import dataclasses
import sys
import types
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

#: Bytes the store spends per entry besides the key and the value: its ordered-dict slot and link, and the
#: ``(value, size)`` pair (measured on CPython 3.11, ``tests/planner/test_cache.py``).
ENTRY_OVERHEAD = 200

#: Objects that are code or types, not data: never counted (a value may refer to its class or a function).
_NOT_DATA = (type, types.ModuleType, types.FunctionType, types.BuiltinFunctionType, types.MethodType)

#: Estimates the bytes a value holds.
Sizer = Callable[[Any], int]


def estimate_nbytes(value: Any) -> int:
    """Estimated bytes held by ``value`` and everything it refers to (each object counted once).

    Counts numpy arrays (a view with the array it views), bytes and strings, numbers, tuples, lists, sets, dicts,
    dataclasses (their fields) and other objects (their ``__slots__`` or ``__dict__``); code, types and caches
    (a :class:`CacheTable` or :class:`ByteCache` a value refers to) count nothing.
    """
    seen: set[int] = set()
    stack = [value]
    total = 0
    while stack:
        obj = stack.pop()
        if id(obj) in seen or obj is None or isinstance(obj, (*_NOT_DATA, ByteCache, CacheTable)):
            continue
        seen.add(id(obj))
        total += sys.getsizeof(obj)  # an array that owns its data includes it
        if isinstance(obj, np.ndarray):
            if obj.base is not None:
                stack.append(obj.base)
        elif isinstance(obj, (str, bytes, bytearray, int, float, complex, bool, np.generic, memoryview)):
            continue
        elif isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
        elif isinstance(obj, (tuple, list, set, frozenset)):
            stack.extend(obj)
        elif dataclasses.is_dataclass(obj):
            stack.extend(getattr(obj, f.name) for f in dataclasses.fields(obj))
        else:
            slots = [s for cls in type(obj).__mro__ for s in getattr(cls, "__slots__", ())]
            stack.extend(getattr(obj, s) for s in slots if hasattr(obj, s))
            if hasattr(obj, "__dict__"):
                stack.append(obj.__dict__)
    return total


class ByteCache:
    """Least-recently-used entries whose estimated sizes stay within ``max_bytes`` (``None``: no limit).

    Attributes:
        max_bytes: The budget, bytes (``None``: entries are never dropped).
        nbytes: Estimated bytes of the entries held now (0 without a budget: entries are not sized then).
        hits: Lookups that found their entry.
        misses: Lookups that did not.
        evictions: Entries dropped to stay within the budget.
    """

    def __init__(self, max_bytes: int | None = None) -> None:
        """An empty store with a budget of ``max_bytes`` (``None``: unlimited)."""
        if max_bytes is not None and max_bytes < 0:
            raise ValueError(f"max_bytes must be >= 0 or None, got {max_bytes!r}")
        self.max_bytes = max_bytes
        self.nbytes = 0
        self.hits = 0
        self.misses = 0
        self.evictions = 0
        self._entries: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()

    def __len__(self) -> int:
        """Entries held now."""
        return len(self._entries)

    def table(self, *name: Hashable, sizer: Sizer = estimate_nbytes) -> CacheTable:
        """A named view of the store: its keys are kept apart from every other table's.

        Args:
            *name: The table's name (several parts: a scenario, then a cache of its planning context).
            sizer: Estimates the bytes of one value (default :func:`estimate_nbytes`).
        """
        return CacheTable(self, tuple(name), sizer)

    def get(self, key: Hashable) -> Any | None:
        """The value stored under ``key`` (now the most recently used), or ``None``."""
        found = self._entries.get(key)
        if found is None:
            self.misses += 1
            return None
        self.hits += 1
        if self.max_bytes is not None:  # without a budget the order is never used
            self._entries.move_to_end(key)
        return found[0]

    def contains(self, key: Hashable) -> bool:
        """Whether ``key`` is stored (not counted as a use)."""
        return key in self._entries

    def get_quietly(self, key: Hashable) -> Any | None:
        """The value under ``key``, or ``None``, neither counted nor made the most recently used."""
        found = self._entries.get(key)
        return None if found is None else found[0]

    def put(self, key: Hashable, value: Any, nbytes: int) -> None:
        """Store ``value`` of ``nbytes`` bytes (key and bookkeeping included), then trim to the budget.

        The least recently used entries beyond the budget are dropped; a value larger than the whole budget is
        not stored.
        """
        old = self._entries.pop(key, None)
        if old is not None:
            self.nbytes -= old[1]
        if self.max_bytes is not None and nbytes > self.max_bytes:
            return
        self._entries[key] = (value, nbytes)
        self.nbytes += nbytes
        self._trim()

    def resize(self, key: Hashable, nbytes: int) -> None:
        """Record that the value under ``key`` now holds ``nbytes`` bytes (it grew in place), then trim."""
        found = self._entries.get(key)
        if found is None:
            return
        self._entries[key] = (found[0], nbytes)
        self.nbytes += nbytes - found[1]
        if self.max_bytes is not None and nbytes > self.max_bytes:
            self._entries.pop(key)
            self.nbytes -= nbytes
        self._trim()

    def clear(self) -> None:
        """Drop every entry."""
        self._entries.clear()
        self.nbytes = 0

    def _trim(self) -> None:
        if self.max_bytes is None:
            return
        while self.nbytes > self.max_bytes and self._entries:
            _, (_, size) = self._entries.popitem(last=False)
            self.nbytes -= size
            self.evictions += 1


class CacheTable:
    """One named cache in a :class:`ByteCache`, with the dict operations the planner's caches use.

    Attributes:
        store: The shared store.
        name: The table's name (the first part of each of its keys in the store).
    """

    def __init__(self, store: ByteCache, name: tuple[Hashable, ...], sizer: Sizer) -> None:
        """A view of ``store`` whose keys are prefixed with ``name``, values sized by ``sizer``."""
        self.store = store
        self.name = name
        self._sizer = sizer

    def child(self, *name: Hashable, sizer: Sizer = estimate_nbytes) -> CacheTable:
        """A table named after this one (``self.name + name``) in the same store."""
        return CacheTable(self.store, self.name + tuple(name), sizer)

    def get(self, key: Hashable) -> Any | None:
        """The value under ``key``, or ``None``."""
        return self.store.get((self.name, key))

    def __contains__(self, key: Hashable) -> bool:
        """Whether ``key`` is stored in this table (not counted as a use)."""
        return self.store.contains((self.name, key))

    def __setitem__(self, key: Hashable, value: Any) -> None:
        # Without a budget nothing is dropped, so nothing is sized (one planning call pays no estimate).
        nbytes = 0 if self.store.max_bytes is None else self._entry_bytes(key, value)
        self.store.put((self.name, key), value, nbytes)

    def resize(self, key: Hashable) -> None:
        """Estimate the value under ``key`` again (call after it grew in place, e.g. a per-push hit table)."""
        if self.store.max_bytes is None:
            return
        full = (self.name, key)
        found = self.store.get_quietly(full)
        if found is not None:
            self.store.resize(full, self._entry_bytes(key, found))

    def _entry_bytes(self, key: Hashable, value: Any) -> int:
        # The full key is a new 2-tuple around the caller's key; the table's name is shared by all its entries.
        return ENTRY_OVERHEAD + sys.getsizeof((self.name, key)) + estimate_nbytes(key) + self._sizer(value)


def unbounded_table(*name: Hashable, sizer: Sizer = estimate_nbytes) -> CacheTable:
    """A table of a store of its own without a budget (the caches of one planning call)."""
    return ByteCache().table(*name, sizer=sizer)
