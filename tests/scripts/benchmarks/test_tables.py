import pytest

from relopush_env.errors import RelopushError
from scripts.benchmarks.tables import instance_order, read_table, write_table


def test_rows_sort_by_family_number_then_index_then_planner():
    names = ["boss-10#2", "boss-8#10", "icra-3#0", "boss-8#2", "boss-13#0", "boss-8#2", "plain.json"]
    rows = [{"instance": n, "planner": p} for n, p in zip(names, "abcdbaa", strict=True)]
    ordered = [(r["instance"], r["planner"]) for r in sorted(rows, key=instance_order)]
    assert ordered == [
        ("boss-8#2", "a"),
        ("boss-8#2", "d"),
        ("boss-8#10", "b"),
        ("boss-10#2", "a"),
        ("boss-13#0", "b"),
        ("icra-3#0", "c"),
        ("plain.json", "a"),
    ]


def test_table_round_trip_and_foreign_header(tmp_path):
    path = tmp_path / "t.csv"
    assert read_table(path, ("instance", "x"), "results") == []
    write_table(path, [{"instance": "boss-10#0", "x": "1"}, {"instance": "boss-8#0"}], ("instance", "x"))
    assert read_table(path, ("instance", "x"), "results") == [
        {"instance": "boss-8#0", "x": ""},
        {"instance": "boss-10#0", "x": "1"},
    ]
    with pytest.raises(RelopushError, match="not a results file"):
        read_table(path, ("instance", "y"), "results")
