"""planner.cache: least-recently-used tables bounded in estimated bytes."""

import sys
import tracemalloc

import numpy as np
import pytest

from planner.cache import ENTRY_OVERHEAD, ByteCache, estimate_nbytes, unbounded_table


def test_an_array_counts_its_data_once_and_a_view_the_array_it_views():
    a = np.zeros(1000)
    assert estimate_nbytes(a) >= 8000
    assert estimate_nbytes((a, a)) < estimate_nbytes((a, a.copy()))  # the same object once
    view = a[:10]
    assert estimate_nbytes(view) >= 8000  # a view keeps its base alive


def test_containers_and_objects_count_what_they_hold():
    small = estimate_nbytes({"k": (1, 2.0)})
    assert small >= sys.getsizeof({}) + sys.getsizeof("k") + sys.getsizeof((1, 2.0))
    assert estimate_nbytes([b"x" * 5000]) > 5000
    assert estimate_nbytes(int) == 0  # a type is not data


def test_the_least_recently_used_entries_go_first_beyond_the_budget():
    probe = ByteCache(max_bytes=1 << 20)
    probe.table("t")[0] = 0
    one = probe.nbytes  # every entry here has the size of this one (small int keys and values)
    assert one > ENTRY_OVERHEAD
    store = ByteCache(max_bytes=3 * one)
    table = store.table("t")
    for k in range(3):
        table[k] = k
    assert table.get(0) == 0  # 0 is now the most recently used: 1 goes first
    table[3] = 3
    assert [k for k in range(4) if k in table] == [0, 2, 3]
    assert store.nbytes == 3 * one
    assert store.evictions == 1


def test_a_value_larger_than_the_budget_is_not_kept():
    store = ByteCache(max_bytes=10_000)
    table = store.table("t")
    table["big"] = np.zeros(10_000)
    assert "big" not in table
    assert store.nbytes == 0


def test_tables_keep_their_keys_apart():
    store = ByteCache(max_bytes=1 << 20)
    a, b = store.table("a"), store.table("a").child("b")
    a[1] = "in a"
    b[1] = "in b"
    assert (a.get(1), b.get(1)) == ("in a", "in b")
    assert len(store) == 2


def test_an_entry_that_grows_in_place_is_sized_again():
    store = ByteCache(max_bytes=1 << 20)
    table = store.table("t")
    grows: dict[int, bytes] = {}
    table["k"] = grows
    before = store.nbytes
    grows.update({i: b"x" * 1000 + bytes([i]) for i in range(100)})
    table.resize("k")
    assert store.nbytes > before + 100_000
    grows.update({i: b"x" * 100_000 + bytes([i]) for i in range(100, 120)})
    table.resize("k")  # now beyond the whole budget: dropped
    assert "k" not in table
    assert store.nbytes == 0


def test_without_a_budget_nothing_is_dropped_or_sized():
    table = unbounded_table("t")
    for k in range(1000):
        table[k] = np.zeros(100)
    assert all(k in table for k in range(1000))
    assert table.store.nbytes == 0
    with pytest.raises(ValueError, match="max_bytes"):
        ByteCache(max_bytes=-1)


def test_the_memory_held_stays_under_the_budget():
    # What the process really allocates for the entries (tracemalloc) is within the estimate: the budget holds.
    budget = 4 << 20
    rng = np.random.default_rng(0)
    tracemalloc.start()
    try:
        store = ByteCache(max_bytes=budget)
        table = store.table("t")
        base = tracemalloc.get_traced_memory()[0]
        for k in range(5000):
            table[(k, b"key")] = (rng.random(int(rng.integers(1, 400))), {"n": k, "s": "x" * int(rng.integers(50))})
        held = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
    assert store.evictions > 0
    assert store.nbytes <= budget
    assert held <= budget * 1.05  # the estimate errs high; 5 %: the store's own table and the allocator
    assert store.nbytes >= 0.9 * held
