"""The evaluation report: per (family, agent) aggregates, one table per family, executed success with physics."""

import math

from agents.evaluation.report import agent_stats, report_markdown, write_report


def _row(instance, agent, success, time="", push="", total="", wall="1.0", executed="", executed_success=""):
    return {"instance": instance, "agent": agent, "success": success, "decision_time_s": time,
            "push_length_m": push, "total_length_m": total, "wall_time_s": wall, "executed": executed,
            "executed_success": executed_success}  # fmt: skip


ROWS = [
    _row("gen-eval-6#1", "boss", "1", "2.0", "4.0", "6.0", "3.0"),
    _row("gen-eval-6#0", "boss", "1", "1.0", "2.0", "3.0", "1.0"),
    _row("gen-eval-6#0", "random", "0", "0.5"),
    _row("boss-8#0", "boss", "0", "9.0"),
]


def test_agent_stats_aggregate_the_successes_of_each_family():
    stats = {(s.family, s.agent): s for s in agent_stats(ROWS)}
    boss = stats[("gen-eval-6", "boss")]
    assert (boss.n, boss.successes, boss.median_time_s, boss.mean_push_m, boss.mean_total_m) == (2, 2, 1.5, 3.0, 4.5)
    assert boss.p90_time_s == 1.9
    assert boss.median_wall_s == 2.0
    random = stats[("gen-eval-6", "random")]
    assert (random.n, random.successes) == (1, 0)
    assert math.isnan(random.median_time_s)
    assert math.isnan(random.p90_time_s)
    assert (stats[("boss-8", "boss")].executed, stats[("boss-8", "boss")].successes) == (0, 0)


def test_the_report_has_a_table_per_family_in_instance_order():
    text = report_markdown(ROWS)
    assert text.index("## boss-8") < text.index("## gen-eval-6")
    assert "| boss | 2/2 | 1.50 | 1.90 | 2.00 | 3.0 | 4.5 |\n" in text
    assert "| random | 0/1 | - | - | - | - | - |\n" in text
    assert "executed ok" not in text
    physics = [*ROWS, _row("gen-eval-6#2", "boss", "1", "1.0", "1.0", "1.0", executed="1", executed_success="0")]
    assert "| boss | 3/3 | 1.00 | 1.80 | 1.00 | 2.3 | 3.3 | 0/1 |\n" in report_markdown(physics)


def test_write_report_writes_the_markdown_and_the_picture(tmp_path):
    write_report(tmp_path, ROWS)
    assert (tmp_path / "report.md").read_text() == report_markdown(ROWS)
    assert (tmp_path / "report.png").stat().st_size > 0
