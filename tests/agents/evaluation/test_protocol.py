"""The protocol's statistics of a report section: runs, spreads over seeds and groups, paired comparison."""

import math

import pytest

from agents.evaluation.protocol import (
    Section,
    chart_sections,
    protocol_markdown,
    section_stats,
    small_cell,
    write_protocol_report,
)
from agents.evaluation.report import TASK_REPORT
from agents.evaluation.stats import mcnemar_p, wilson_interval
from relopush_env.errors import RelopushError


def _row(room, agent, success, seed="", push="", total="", time="0.5"):
    return {"instance": room, "agent": agent, "seed": seed, "success": success, "push_length_m": push,
            "total_length_m": total, "decision_time_s": time}  # fmt: skip


ROOMS = tuple(f"r#{i}" for i in range(4))
SECTION = Section("four", "four rooms.", ROOMS)
ROWS = [
    # boss solves all four rooms; random (two seeds) some; ppo-a and ppo-b are two trainings.
    *(_row(r, "boss", "1", push="2.0", total="4.0", time="1.0") for r in ROOMS),
    _row("r#0", "random", "1", "0", "3.0", "5.0", "0.1"),
    _row("r#1", "random", "0", "0"),
    _row("r#2", "random", "1", "0", "1.0", "2.0", "0.3"),
    _row("r#3", "random", "0", "0"),
    *(_row(r, "random", "1", "1", "2.0", "4.0", "0.2") for r in ROOMS),
    *(_row(r, "ppo-a", "1" if r != "r#3" else "0", push="2.2", total="4.4") for r in ROOMS),
    *(_row(r, "ppo-b", "0" if r != "r#0" else "1", push="2.0", total="4.0") for r in ROOMS),
    _row("other#0", "boss", "0"),  # a room of another section: left out
    _row("r#0", "crashed", ""),  # a task without an outcome: left out until a rerun makes it
]


@pytest.fixture(scope="module")
def stats():
    return section_stats(ROWS, SECTION, TASK_REPORT, ["boss"], "boss", {"ppo": ["ppo-a", "ppo-b"]})


def test_every_run_has_its_successes_and_wilson_interval(stats):
    runs = [(r.run.agent, r.run.seed, r.n, r.successes) for r in stats.runs]
    assert runs == [("boss", "", 4, 4), ("random", "0", 4, 2), ("random", "1", 4, 4), ("ppo-a", "", 4, 3),
                    ("ppo-b", "", 4, 1)]  # fmt: skip
    assert stats.runs[1].interval == wilson_interval(2, 4)
    assert stats.runs[1].rate == 0.5


def test_seeds_and_groups_are_entries_with_their_spread(stats):
    entries = {e.label: e for e in stats.entries}
    assert list(entries) == ["boss", "random", "ppo"]
    assert entries["random"].spread.mean == 0.75
    assert (entries["random"].spread.low, entries["random"].spread.high) == (0.5, 1.0)
    assert entries["random"].spread.std == pytest.approx(math.sqrt(0.125))
    ppo = entries["ppo"]
    assert ppo.members == ("ppo-a", "ppo-b")
    assert [r.run.agent for r in ppo.runs] == ["ppo-a", "ppo-b"]
    assert ppo.spread.mean == 0.5
    assert math.isnan(entries["boss"].spread.std)


def test_runs_are_paired_with_the_reference_on_the_rooms_both_solved(stats):
    assert stats.reference == "boss"
    paired = {(p.run.agent, p.run.seed): p for p in stats.paired}
    assert set(paired) == {("random", "0"), ("random", "1"), ("ppo-a", ""), ("ppo-b", "")}
    seed0 = paired[("random", "0")]
    assert (seed0.outcomes.both, seed0.outcomes.only_a, seed0.outcomes.only_b, seed0.outcomes.neither) == (2, 0, 2, 0)
    assert seed0.outcomes.p == mcnemar_p(0, 2) == 0.5
    push, total, time = seed0.comparisons
    # Over r#0 and r#2 only, the rooms both solved: the agent's mean against boss's on the same rooms.
    assert (push.value, push.reference, push.ratio) == (2.0, 2.0, 1.0)
    assert (total.value, total.reference) == (3.5, 4.0)
    assert total.ratio == pytest.approx(0.875)
    assert (time.value, time.reference) == (pytest.approx(0.2), 1.0)
    ppo_b = paired[("ppo-b", "")]
    assert (ppo_b.outcomes.only_b, ppo_b.outcomes.p) == (3, 0.25)
    assert ppo_b.comparisons[0].value == 2.0


def test_without_the_reference_there_is_no_pairing_and_a_stochastic_one_is_refused():
    alone = section_stats(ROWS, SECTION, TASK_REPORT, [], None)
    assert (alone.reference, alone.paired) == (None, ())
    assert "No paired comparison" in protocol_markdown(TASK_REPORT, [alone])
    with pytest.raises(RelopushError, match="--reference random: a stochastic agent"):
        section_stats(ROWS, SECTION, TASK_REPORT, [], "random")


def test_the_markdown_has_the_success_spread_and_paired_tables(stats):
    text = protocol_markdown(TASK_REPORT, [stats])
    assert "## four\n\n4 rooms: four rooms.\n" in text
    assert "| random | 0 | 4 | 2 | 50.0 % | [15.0, 85.0] % |\n" in text
    assert "| boss | - | 4 | 4 | 100.0 % | [51.0, 100.0] % |\n" in text
    assert "| random | 2 | 75.0 % | 35.4 | 50.0 % | 100.0 % |\n" in text
    assert "| ppo (ppo-a, ppo-b) | 2 | 50.0 % | 35.4 | 25.0 % | 75.0 % |\n" in text
    assert "| random | 0 | 4 | 2 | 0 | 2 | 0 | 0.500 |\n" in text
    assert "| random | 0 | 2 | 2.00 | 2.00 | 1.000 | 3.50 | 4.00 | 0.875 | 0.200 | 1.000 | 0.200 |\n" in text
    assert "crashed" not in text
    assert "executed ok" not in text


def test_small_values_keep_two_significant_digits():
    assert small_cell(0.5) == "0.500"
    assert small_cell(0.00012) == "1.2e-04"
    assert small_cell(0.0) == "0.000"
    assert small_cell(math.nan) == "-"


def test_the_chart_has_a_bar_per_entry_with_each_runs_interval(stats, tmp_path):
    ((title, bars),) = chart_sections([stats])
    assert title == "four"
    assert [b.label for b in bars] == ["boss", "random", "ppo"]
    low, high = wilson_interval(2, 4).low, wilson_interval(2, 4).high
    assert bars[1].runs[0] == (0.5, low, high)
    write_protocol_report(tmp_path, TASK_REPORT, [stats])
    assert (tmp_path / "report.md").read_text() == protocol_markdown(TASK_REPORT, [stats])
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_executed_outcomes_get_their_column_when_rows_were_executed():
    rows = [_row("r#0", "boss", "1", push="1.0", total="2.0") | {"executed": "1", "executed_success": "1"},
            _row("r#1", "boss", "1", push="1.0", total="2.0") | {"executed": "1", "executed_success": "0"}]  # fmt: skip
    stats = section_stats(rows, SECTION, TASK_REPORT, [], "boss")
    text = protocol_markdown(TASK_REPORT, [stats])
    assert "| agent | seed | rooms | solved | success | Wilson 95 % | executed ok |" in text
    assert "| boss | - | 2 | 2 | 100.0 % | [34.2, 100.0] % | 1/2 |" in text
