"""Per-group statistics of result rows, and the protocol's intervals and tests against closed forms and scipy."""

import math

import pytest
from scipy.stats import binomtest

from agents.evaluation.stats import (
    Z95,
    PairedOutcomes,
    count,
    family_of,
    floats,
    fmt,
    groups,
    instance_order,
    mcnemar_p,
    mean,
    median,
    paired_outcomes,
    spread,
    wilson_interval,
)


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


def test_the_seeds_of_an_agent_sort_after_its_unseeded_row_by_number():
    rows = [{"instance": "boss-8#0", "agent": "random", "seed": s} for s in ("10", "2", "")]
    rows.append({"instance": "boss-8#0", "agent": "boss", "seed": ""})
    ordered = [(r["agent"], r["seed"]) for r in sorted(rows, key=instance_order)]
    assert ordered == [("boss", ""), ("random", ""), ("random", "2"), ("random", "10")]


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


def test_z95_is_the_normal_quantile():
    from scipy.stats import norm

    assert norm.ppf(0.975) == pytest.approx(Z95, abs=1e-15)


@pytest.mark.parametrize("n", [1, 5, 20, 100, 1000])
def test_wilson_intervals_at_none_and_all_successes_are_the_closed_forms(n):
    z2 = Z95**2
    none, every = wilson_interval(0, n), wilson_interval(n, n)
    assert none.low == 0.0
    assert none.high == pytest.approx(z2 / (n + z2), rel=1e-12)
    assert every.low == pytest.approx(n / (n + z2), rel=1e-12)
    assert every.high == 1.0


def test_wilson_interval_of_18_of_20_and_symmetry():
    i = wilson_interval(18, 20)
    assert (round(i.low, 2), round(i.high, 2)) == (0.70, 0.97)  # the figure quoted in the issue of the protocol
    # The interval of the failures is the mirror image of that of the successes.
    for k, n in [(3, 10), (0, 7), (41, 100)]:
        a, b = wilson_interval(k, n), wilson_interval(n - k, n)
        assert (a.low, a.high) == pytest.approx((1 - b.high, 1 - b.low), abs=1e-12)
    # The closed form: the roots in p of (k/n - p)^2 = z^2 p (1 - p) / n.
    for k, n in [(7, 13), (50, 100)]:
        for p in (i := wilson_interval(k, n)).low, i.high:
            assert (k / n - p) ** 2 == pytest.approx(Z95**2 * p * (1 - p) / n, rel=1e-9)


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (3, 10), (18, 20), (0, 100), (57, 100), (499, 500)])
def test_wilson_intervals_match_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    i = wilson_interval(k, n)
    assert (i.low, i.high) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_interval_of_nothing_is_nan_and_bad_counts_are_refused():
    assert math.isnan(wilson_interval(0, 0).low)
    with pytest.raises(ValueError, match=r"successes must be in 0\.\.3, got 4"):
        wilson_interval(4, 3)


def test_mcnemar_closed_forms():
    assert mcnemar_p(0, 0) == 1.0  # no discordant pair: no evidence either way
    for n in (1, 5, 10, 30):
        assert mcnemar_p(0, n) == mcnemar_p(n, 0) == min(1.0, 2.0 ** (1 - n))  # all discordant pairs one way
    assert mcnemar_p(1, 9) == 2 * (1 + 10) / 2**10  # 2 P(X <= 1), X ~ binomial(10, 1/2)
    for k in (1, 4, 50):
        assert mcnemar_p(k, k) == 1.0
    assert mcnemar_p(2, 7) == mcnemar_p(7, 2)
    with pytest.raises(ValueError, match=">= 0"):
        mcnemar_p(-1, 2)


@pytest.mark.parametrize(("a", "b"), [(0, 1), (1, 2), (3, 10), (10, 3), (9, 11), (0, 25), (40, 60), (300, 350)])
def test_mcnemar_matches_scipys_exact_binomial_test(a, b):
    assert mcnemar_p(a, b) == pytest.approx(binomtest(a, a + b, 0.5).pvalue, rel=1e-9)


def test_paired_outcomes_count_the_rooms_both_ran():
    a = {"r0": True, "r1": True, "r2": False, "r3": False, "r4": True}
    b = {"r0": True, "r1": False, "r2": True, "r3": False, "r9": False}
    paired = paired_outcomes(a, b)
    assert paired == PairedOutcomes(both=1, only_a=1, only_b=1, neither=1)
    assert paired.n == 4  # r4 and r9 were run by one agent only
    assert paired.p == 1.0
    assert paired_outcomes({"x": True}, {"y": True}).n == 0


def test_spread_of_rates_over_seeds():
    s = spread([0.6, 0.8, 0.7])
    assert (s.n, s.mean, s.low, s.high) == (3, pytest.approx(0.7), 0.6, 0.8)
    assert s.std == pytest.approx(0.1)  # the sample standard deviation (n - 1)
    one = spread([0.5])
    assert (one.mean, one.low, one.high) == (0.5, 0.5, 0.5)
    assert math.isnan(one.std)
    assert math.isnan(spread([]).mean)
