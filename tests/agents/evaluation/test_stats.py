"""Per-group statistics of result rows: families, sort order, successes, medians and means over successes."""

import math

from agents.evaluation.stats import count, family_of, floats, fmt, groups, instance_order, mean, median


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


def test_family_of_cuts_the_instance_index():
    assert family_of("boss-8#3") == "boss-8"
    assert family_of("plain.json") == "plain.json"


def test_rows_group_by_family_and_planner_in_order_of_first_appearance():
    rows = [
        {"instance": "boss-8#0", "planner": "b", "success": "1", "t": "3", "valid": "1"},
        {"instance": "boss-8#1", "planner": "a", "success": "0", "t": "", "valid": ""},
        {"instance": "boss-8#1", "planner": "b", "success": "1", "t": "1", "valid": "0"},
        {"instance": "icra-3#0", "planner": "b", "success": "1", "t": "2", "valid": "1"},
        {"instance": "boss-8#2", "planner": "b", "success": "0", "t": "9", "valid": ""},
        {"instance": "boss-8#3", "planner": "b", "success": "1", "t": "8", "valid": "1"},
    ]
    found = groups(rows, "planner")
    assert [(g.family, g.who, g.n, g.successes) for g in found] == [
        ("boss-8", "b", 4, 3),
        ("boss-8", "a", 1, 0),
        ("icra-3", "b", 1, 1),
    ]
    b8 = found[0]
    assert b8.values("t") == [3.0, 1.0, 8.0]  # successes only: the failure's 9 is left out
    assert b8.median("t") == 3.0
    assert b8.mean("t") == 4.0
    assert count(b8.ok, "valid") == 2
    assert math.isnan(found[1].median("t"))
    assert math.isnan(found[1].mean("t"))
    assert [g.who for g in groups(rows[1:2], "planner")] == ["a"]


def test_aggregates_of_no_values_are_nan_and_print_as_a_dash():
    assert floats([{"x": "1.5"}, {"x": ""}, {}], "x") == [1.5]
    assert math.isnan(mean([]))
    assert math.isnan(median([]))
    assert median([1.0, 2.0, 10.0, 20.0]) == 6.0
    assert fmt(math.nan) == "-"
    assert fmt(0.123, 0, 100.0) == "12"
    assert fmt(1.25, 2) == "1.25"
