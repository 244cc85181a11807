"""Planners and policies side by side (``relopush evaluate``): the batches and their resumable tables.

The per-instance work is :func:`agents.evaluation.task_level.evaluate_job`; :func:`run_evaluation` runs it for every
(instance, agent) through the batch runner (resumable table keyed by instance and agent, checked by digests), then
writes the report of :mod:`agents.evaluation.report` (``report.md``, ``report.png``). :func:`run_low_level_evaluation`
does the same for the low-level agents of :mod:`agents.evaluation.low_level` (``low_level.csv``, ``low_level.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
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
from agents.evaluation.task_level import EVALUATION_COLUMNS, Agent, EvalJob, evaluate_job, failure_row
from relopush_env.files import atomic_write_text, prepare_dir
from relopush_env.scenario import load_suites
from scripts.batch import Backend
from scripts.tables import Row, Table, instance_table, open_table, sorted_rows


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
    scenarios = [m.scenario for m in load_suites(suites, limit)]
    out = prepare_dir(out_dir)
    path = out / "evaluation.csv"
    table: Table[EvalJob] = instance_table(path, EVALUATION_COLUMNS, "evaluation", "agent", "agent")
    jobs_all = [EvalJob(sc, agent, physics, scorer) for sc in scenarios for agent in parsed]
    with open_table(table) as held:
        run = held.run(jobs_all, evaluate_job, failure_row, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
        rows = sorted_rows(run.rows.values())
        write_report(out, rows)
    return EvaluationOutcome(rows, run.ran, run.skipped, out)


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
    path = out / "low_level.csv"
    table: Table[LowLevelJob] = Table(
        path,
        LOW_LEVEL_COLUMNS,
        "low-level evaluation",
        key=lambda job: job.agent,
        row_key=lambda row: row["agent"],
        redo=lambda _, old: not old["success_rate"],
        same_inputs=lambda job, old: old["agent_digest"] == job.digest(),
        conflict=lambda job: (
            f"{path}: the row of {job.agent} was made from other episodes or another model "
            "of the same name; use another folder"
        ),
        order=None,
    )

    def in_order(rows: Mapping[Hashable, Row]) -> tuple[Row, ...]:
        """The agents as asked for, then those of earlier runs."""
        asked = [rows[a] for a in dict.fromkeys(agents) if a in rows]
        return tuple(asked + [r for a, r in rows.items() if a not in agents])

    with open_table(table) as held:
        run = held.run(parsed, evaluate_low_level, failed_row, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
        rows = in_order(run.rows)
        atomic_write_text(out / "low_level.md", low_level_markdown(rows))
    return EvaluationOutcome(rows, run.ran, run.skipped, out)
