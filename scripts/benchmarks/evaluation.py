"""Planners and policies side by side (``relopush evaluate``): the batches and their resumable tables.

The per-instance work is :func:`agents.evaluation.task_level.evaluate_job`; :func:`run_evaluation` runs it for every
(instance, agent) through the batch runner (resumable table keyed by instance and agent, checked by digests), then
writes the report of :mod:`agents.evaluation.report` (``report.md``, ``report.png``). :func:`run_low_level_evaluation`
does the same for the low-level agents of :mod:`agents.evaluation.low_level` (``low_level.csv``, ``low_level.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.evaluation.low_level import (
    LOW_LEVEL_COLUMNS,
    LowLevelJob,
    evaluate_low_level,
    failed_row,
    low_level_markdown,
)
from agents.evaluation.report import write_report
from agents.evaluation.stats import instance_order
from agents.evaluation.task_level import EVALUATION_COLUMNS, Agent, EvalJob, evaluate_job, failure_row
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text, exclusive, prepare_dir
from scripts.batch import Backend, Batch, counted, run_batch
from scripts.benchmarks.planners import expand_suites
from scripts.benchmarks.tables import Row, pending, read_table, write_table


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
        write_report(out, all_rows)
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
