"""Search traces at scale (``relopush traces``): one trace file per instance, resumable, in worker processes.

Each task plans one instance with a PT-graph planner and the trace callback of the search
(:mod:`planner.trace`), and writes ``DIR/<instance>.json`` atomically. A rerun skips the instances whose file is
there (and whose recorded scenario and planner digests match), so an interrupted run resumes; ``DIR/index.csv``
lists every instance with its outcome.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.config import PtGraphConfig
from planner.registry import plan, resolve_planner
from planner.trace import NodeRecord, SearchTrace
from relopush_env.config import config_digest
from relopush_env.errors import RelopushError
from relopush_env.files import prepare_dir
from relopush_env.scenario import Scenario, load_suites
from scripts.batch import Backend
from scripts.tables import Row, Table, open_table

#: Columns of index.csv.
INDEX_COLUMNS = (
    "instance",
    "file",
    "success",
    "reason",
    "nodes",
    "push_length_m",
    "planning_time_s",
    "scenario_digest",
    "planner_digest",
)


@dataclass(frozen=True)
class TraceJob:
    """One instance to trace.

    Attributes:
        scenario: The instance.
        config: The planner configuration (a PT-graph planner).
        path: The trace file to write.
    """

    scenario: Scenario
    config: PtGraphConfig
    path: Path


def trace_file_name(instance: str) -> str:
    """The file of an instance's trace (``#`` and path separators replaced)."""
    return instance.replace("#", "_").replace("/", "_") + ".json"


def _index_row(job: TraceJob, success: bool, reason: str, nodes: int, push: float, seconds: float) -> Row:
    return {
        "instance": job.scenario.name,
        "file": job.path.name,
        "success": "1" if success else "0",
        "reason": reason,
        "nodes": str(nodes),
        "push_length_m": f"{push:.4f}",
        "planning_time_s": f"{seconds:.3f}",
        "scenario_digest": job.scenario.digest(),
        "planner_digest": config_digest(job.config),
    }


def trace_instance(job: TraceJob) -> Row:
    """Plan one instance with the trace callback and write its trace (a worker's task)."""
    records: list[NodeRecord] = []
    result = plan(job.scenario, job.config, trace=records.append)
    push = result.metrics.push_length_m if result.success else 0.0
    SearchTrace(job.scenario.name, job.config.name, result.success, push, result.planning_time_s, records).save(
        job.path
    )
    return _index_row(job, result.success, result.reason or "", len(records), push, result.planning_time_s)


def _failed(job: TraceJob, reason: str) -> Row:
    return _index_row(job, False, reason, 0, 0.0, 0.0)


@dataclass(frozen=True)
class TracesOutcome:
    """What a traces run did.

    Attributes:
        ran: Instances traced in this call.
        skipped: Instances traced before.
        solved: Instances of the folder whose plan succeeded.
        out_dir: The folder.
    """

    ran: int
    skipped: int
    solved: int
    out_dir: Path


def run_traces(
    suites: Sequence[str],
    out_dir: str | Path,
    planner: str = "boss",
    time_limit_s: float | None = None,
    limit: int | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> TracesOutcome:
    """Trace a PT-graph planner on instance suites, one file per instance (see the module docstring).

    Raises:
        RelopushError: Bad suite or planner, a planner that is not a PT-graph planner (no search to trace), an
            empty selection, an output folder that cannot be written, or a folder traced with another planner
            configuration.
    """
    config = resolve_planner(planner, time_limit_s)
    if not isinstance(config, PtGraphConfig):
        raise RelopushError(f"planner {config.name!r} has no search to trace (algorithm: {config.algorithm})")
    if config.needs_scorer:
        raise RelopushError(
            f"planner {config.name!r}: trace the planner a scorer learns from (boss), not a learned one"
        )
    scenarios = [m.scenario for m in load_suites(suites, limit)]
    out = prepare_dir(out_dir)
    index = out / "index.csv"
    table: Table[TraceJob] = Table(
        index,
        INDEX_COLUMNS,
        "trace index",
        key=lambda job: job.scenario.name,
        row_key=lambda row: row["instance"],
        redo=lambda job, _: not job.path.is_file(),
        same_inputs=lambda job, old: (
            (old["scenario_digest"], old["planner_digest"]) == (job.scenario.digest(), config_digest(config))
        ),
        conflict=lambda job: (
            f"{index}: {job.scenario.name} was traced from another scenario or planner "
            "configuration of the same name; use another folder"
        ),
        files=lambda instance: (trace_file_name(str(instance)),),
    )
    jobs_all = [TraceJob(sc, config, out / trace_file_name(sc.name)) for sc in scenarios]
    with open_table(table) as held:
        run = held.run(jobs_all, trace_instance, _failed, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
    solved = sum(1 for r in run.rows.values() if r["success"] == "1")
    return TracesOutcome(run.ran, run.skipped, solved, out)
