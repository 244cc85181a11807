"""The report of a task-level evaluation (``relopush evaluate``): ``report.md`` and ``report.png`` (docs/design.md 6b).

The rows of ``evaluation.csv`` (:mod:`agents.evaluation.task_level`) are aggregated per (family, agent): success,
decision time median and p90, median wall time, mean pushing and total length over successes, and executed success
with ``--physics``. ``report.md`` has a table per family; ``report.png`` draws success, median decision time and
mean push.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.evaluation.stats import Row, count, fmt, groups, instance_order
from relopush_env.files import atomic_write_text


@dataclass(frozen=True)
class AgentStats:
    """Aggregates of one agent on one family.

    Attributes:
        family: Family name.
        agent: Agent name.
        n: Instances.
        successes: Instances solved.
        median_time_s: Median decision time over successes.
        p90_time_s: 90th percentile of the decision time over successes.
        mean_push_m: Mean pushing length over successes.
        mean_total_m: Mean total length over successes.
        median_wall_s: Median wall-clock time of the whole instance over successes (for a task-level policy,
            the planner's realisation of every choice included).
        executed: Instances executed in physics.
        executed_successes: Executions that left every box at its goal.
    """

    family: str
    agent: str
    n: int
    successes: int
    median_time_s: float
    p90_time_s: float
    mean_push_m: float
    mean_total_m: float
    median_wall_s: float
    executed: int
    executed_successes: int


def agent_stats(rows: Sequence[Row]) -> list[AgentStats]:
    """Per (family, agent) aggregates, in order of first appearance."""
    out = []
    for g in groups(rows, "agent"):
        times = g.values("decision_time_s")
        out.append(
            AgentStats(
                g.family, g.who, g.n, g.successes, g.median("decision_time_s"),
                float(np.percentile(times, 90)) if times else math.nan,
                g.mean("push_length_m"), g.mean("total_length_m"), g.median("wall_time_s"),
                count(g.rows, "executed"), count(g.rows, "executed_success"),
            )
        )  # fmt: skip
    return out


def report_markdown(rows: Sequence[Row]) -> str:
    """report.md: a table per family, one line per agent."""
    stats = agent_stats(sorted(rows, key=instance_order))
    physics = any(s.executed for s in stats)
    lines = ["# Evaluation", ""]
    head = "| agent | solved | median time [s] | p90 time [s] | median wall [s] | push [m] | total [m] |"
    sep = "|---|---|---|---|---|---|---|"
    if physics:
        head += " executed ok |"
        sep += "---|"
    for family in dict.fromkeys(s.family for s in stats):
        lines += [f"## {family}", "", head, sep]
        for s in (x for x in stats if x.family == family):
            line = (
                f"| {s.agent} | {s.successes}/{s.n} | {fmt(s.median_time_s, 2)} | {fmt(s.p90_time_s, 2)} |"
                f" {fmt(s.median_wall_s, 2)} | {fmt(s.mean_push_m)} | {fmt(s.mean_total_m)} |"
            )
            if physics:
                line += f" {s.executed_successes}/{s.executed} |"
            lines.append(line)
        lines.append("")
    lines += [
        "Time: the planning time of a planner, the time a task-level policy took to choose (learned, random) or the",
        "planner took to make its choices (planner-choice); wall: everything, the planner's realisation of every",
        "choice included. Lengths: means over successes.",
        "",
    ]
    return "\n".join(lines)


def write_report(out_dir: Path, rows: Sequence[Row]) -> None:
    """Write report.md and report.png of the rows of evaluation.csv (atomically)."""
    from relopush_env.render import save_bench_picture

    atomic_write_text(out_dir / "report.md", report_markdown(rows))
    save_bench_picture(
        [(s.family, s.agent, s.successes / s.n, s.median_time_s, s.mean_push_m) for s in agent_stats(rows)],
        out_dir / "report.png",
    )
