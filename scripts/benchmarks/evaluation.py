"""Planners and policies side by side (``relopush evaluate``): the batch, ``evaluation.csv`` and ``report.md``.

The per-instance work is :func:`agents.evaluation.task_level.evaluate_job`; this module runs it for every
(instance, agent) through the batch runner (resumable table keyed by instance and agent, checked by digests), then
writes ``report.md`` (a table per family: success, decision time median and p90, mean pushing and total length over
successes, executed success with ``--physics``) and ``report.png`` (success, median decision time, mean push).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.evaluation.low_level import (
    LOW_LEVEL_COLUMNS,
    LowLevelJob,
    evaluate_low_level,
    failed_row,
    low_level_markdown,
)
from agents.evaluation.task_level import EVALUATION_COLUMNS, Agent, EvalJob, evaluate_job, failure_row
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text, exclusive, prepare_dir
from relopush_env.render import save_bench_picture
from scripts.batch import Backend, Batch, counted, run_batch
from scripts.benchmarks.planners import expand_suites, family_of
from scripts.benchmarks.tables import (
    Row,
    floats,
    fmt,
    instance_order,
    mean,
    median,
    pending,
    read_table,
    write_table,
)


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
    groups: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        groups.setdefault((family_of(r["instance"]), r["agent"]), []).append(r)
    out = []
    for (family, agent), rs in groups.items():
        ok = [r for r in rs if r["success"] == "1"]
        times = floats(ok, "decision_time_s")
        out.append(
            AgentStats(
                family, agent, len(rs), len(ok), median(times),
                float(np.percentile(times, 90)) if times else math.nan,
                mean(floats(ok, "push_length_m")), mean(floats(ok, "total_length_m")),
                median(floats(ok, "wall_time_s")),
                sum(1 for r in rs if r["executed"] == "1"), sum(1 for r in rs if r["executed_success"] == "1"),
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


@dataclass(frozen=True)
class EvaluationOutcome:
    """What an evaluation run did.

    Attributes:
        rows: Every row of evaluation.csv.
        ran: Rows run in this call.
        skipped: Rows kept from an earlier run.
        out_dir: The folder.
    """

    rows: tuple[Row, ...]
    ran: int
    skipped: int
    out_dir: Path


def run_evaluation(
    suites: Sequence[str],
    agents: Sequence[str],
    out_dir: str | Path,
    limit: int | None = None,
    physics: bool = False,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    scorer: str | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> EvaluationOutcome:
    """Evaluate every agent on every instance and write evaluation.csv, report.md and report.png.

    Raises:
        RelopushError: A bad suite or agent, an empty selection, an output folder that cannot be written, or rows
            of another scenario or agent under the same names.
    """
    parsed = [Agent.parse(a) for a in agents]
    scenarios = expand_suites(suites, limit)
    if not scenarios:
        raise RelopushError(f"the suites {' '.join(suites)} name no instance")
    out = prepare_dir(out_dir)
    table = out / "evaluation.csv"
    with exclusive(table):
        rows = {(r["instance"], r["agent"]): r for r in read_table(table, EVALUATION_COLUMNS, "evaluation")}
        todo = pending(
            [EvalJob(sc, agent, physics, scorer) for sc in scenarios for agent in parsed],
            rows,
            key=lambda job: job.key,
            same_inputs=lambda job, old: (old["scenario_digest"], old["agent_digest"]) == job.digests(),
            conflict=lambda job: (
                f"{table}: the row of {' / '.join(job.key)} was made from another scenario or "
                "agent of the same name; use another folder"
            ),
        )

        def record(job: EvalJob, row: Row) -> None:
            rows[job.key] = row
            write_table(table, rows.values(), EVALUATION_COLUMNS)

        run_batch(Batch(todo, evaluate_job, counted(record, len(todo), progress), failure_row), jobs, backend, address)
        all_rows = tuple(sorted(rows.values(), key=instance_order))
        atomic_write_text(out / "report.md", report_markdown(all_rows))
        save_bench_picture(
            [(s.family, s.agent, s.successes / s.n, s.median_time_s, s.mean_push_m) for s in agent_stats(all_rows)],
            out / "report.png",
        )
        return EvaluationOutcome(all_rows, len(todo), len(scenarios) * len(parsed) - len(todo), out)


def run_low_level_evaluation(
    agents: Sequence[str],
    out_dir: str | Path,
    episodes: int,
    first_seed: int,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> EvaluationOutcome:
    """Run every low-level agent on the same PushOne-v0 episodes; write low_level.csv and low_level.md.

    One task and one row per agent (:mod:`agents.evaluation.low_level`); a rerun keeps the rows of the same agent and
    episodes, runs failed rows again and refuses rows made from other inputs under the same agent name.

    Raises:
        RelopushError: A bad agent, an output folder that cannot be written, or rows of other inputs.
    """
    parsed = [LowLevelJob.parse(a, episodes, first_seed) for a in agents]
    out = prepare_dir(out_dir)
    table = out / "low_level.csv"
    with exclusive(table):
        rows = {r["agent"]: r for r in read_table(table, LOW_LEVEL_COLUMNS, "low-level evaluation")}
        todo = pending(
            parsed,
            rows,
            key=lambda job: job.agent,
            redo=lambda _, old: not old["success_rate"],
            same_inputs=lambda job, old: old["agent_digest"] == job.digest(),
            conflict=lambda job: (
                f"{table}: the row of {job.agent} was made from other episodes or another model "
                "of the same name; use another folder"
            ),
        )

        def record(job: LowLevelJob, row: Row) -> None:
            rows[job.agent] = row
            write_table(table, rows.values(), LOW_LEVEL_COLUMNS, order=None)

        run_batch(Batch(todo, evaluate_low_level, counted(record, len(todo), progress), failed_row), jobs, backend,
                  address)  # fmt: skip
        ordered = [rows[a] for a in dict.fromkeys(agents) if a in rows]
        ordered += [r for a, r in rows.items() if a not in agents]
        atomic_write_text(out / "low_level.md", low_level_markdown(ordered))
        return EvaluationOutcome(tuple(ordered), len(todo), len(parsed) - len(todo), out)
