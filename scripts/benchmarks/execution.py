"""Executed success of kept plans (``relopush execute-bench DIR``): every plan of a planner benchmark, in physics.

A planner benchmark folder (``relopush bench --out DIR``, :mod:`scripts.benchmarks.planners`) holds
``DIR/results.csv`` and every plan as ``DIR/plans/<instance>__<planner>.json``. :func:`run_execution_bench` executes
each successful plan with the expert (:func:`agents.control.expert.execute_plan`) and writes one row per (instance,
planner) to ``DIR/execution.csv`` as it finishes (atomically; a rerun skips the rows made from the same plan file,
expert settings, seed and box slots, runs the rows whose task failed again, and refuses rows of other inputs), then
``DIR/execution.md``: per family, how many plans reached every goal in physics, the final box errors, how often
replanning was needed, contact losses and nudged boxes. With replanning disabled the files are
``execution-open-loop.csv`` and ``execution-open-loop.md``, so both modes can sit side by side.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.control.expert import ExecutionReport, ExpertConfig, execute_plan, load_expert_config
from agents.evaluation.stats import family_of, floats, fmt, instance_order, mean
from planner.plans import load_plan
from relopush_env.config import config_digest
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text
from relopush_env.scenario import Scenario, load_scenario, load_suites
from scripts.batch import Backend
from scripts.benchmarks.planners import plan_file_name, read_results
from scripts.tables import Row, Table, open_table, sorted_rows

#: Columns of execution.csv.
EXECUTION_COLUMNS = (
    "instance",
    "planner",
    "success",
    "reason",
    "end",
    "n_boxes",
    "n_at_goal",
    "mean_error_xy_m",
    "max_error_xy_m",
    "mean_error_yaw_rad",
    "max_error_yaw_rad",
    "max_step_error_xy_m",
    "n_replans",
    "contact_losses",
    "n_nudges",
    "n_actions",
    "sim_time_s",
    "wall_time_s",
    "inputs_digest",
)


def execution_files(out_dir: str | Path, replan: bool) -> tuple[Path, Path]:
    """The CSV and Markdown files of an execution benchmark in ``out_dir`` (closed or open loop)."""
    out = Path(out_dir)
    stem = "execution" if replan else "execution-open-loop"
    return out / f"{stem}.csv", out / f"{stem}.md"


def row_of(instance: str, planner: str, report: ExecutionReport) -> Row:
    """An execution.csv row of a report (every value as text)."""
    return {
        "instance": instance,
        "planner": planner,
        "success": "1" if report.success else "0",
        "reason": report.reason,
        "end": report.end,
        "n_boxes": str(len(report.boxes)),
        "n_at_goal": str(sum(b.at_goal for b in report.boxes)),
        "mean_error_xy_m": f"{report.mean_error_xy:.5f}",
        "max_error_xy_m": f"{report.max_error_xy:.5f}",
        "mean_error_yaw_rad": f"{report.mean_error_yaw:.5f}",
        "max_error_yaw_rad": f"{report.max_error_yaw:.5f}",
        "max_step_error_xy_m": f"{report.max_step_error_xy:.5f}",
        "n_replans": str(report.n_replans),
        "contact_losses": str(report.contact_losses),
        "n_nudges": str(report.n_nudges),
        "n_actions": str(report.n_actions),
        "sim_time_s": f"{report.sim_time_s:.1f}",
        "wall_time_s": f"{report.wall_time_s:.2f}",
    }


def _failed(job: ExecutionJob, reason: str) -> Row:
    row = dict.fromkeys(EXECUTION_COLUMNS, "")
    row.update(instance=job.instance, planner=job.planner, success="0", reason=reason, end="error",
               inputs_digest=job.digest())  # fmt: skip
    return row


@dataclass(frozen=True)
class ExecutionBenchOutcome:
    """What an execution benchmark run did.

    Attributes:
        rows: Every row of the execution CSV after the run.
        ran: Plans executed in this call.
        skipped: Plans already in the CSV.
        not_planned: Instances of results.csv without a successful plan (not executed).
        csv_path: The execution CSV.
        summary_path: The Markdown summary.
    """

    rows: tuple[Row, ...]
    ran: int
    skipped: int
    not_planned: int
    csv_path: Path
    summary_path: Path


@dataclass(frozen=True)
class ExecutionJob:
    """One kept plan to execute.

    Attributes:
        instance: The instance's name.
        planner: The planner's name.
        plan_file: The plan JSON.
        scenario: The scenario (found by the suites), or ``None`` to load it by name.
        config: Expert settings.
        seed: Seed of the episode's reset.
        max_boxes: Box slots of the environment (``None``: sized for the scenario).
    """

    instance: str
    planner: str
    plan_file: Path
    scenario: Scenario | None
    config: ExpertConfig
    seed: int
    max_boxes: int | None

    def digest(self) -> str:
        """Digest of what makes the row: the plan file's bytes, the expert settings, the seed and the box slots."""
        try:
            plan_bytes = self.plan_file.read_bytes()
        except OSError:
            plan_bytes = b""  # a missing plan: its row is an error row, made again once the file is there
        h = hashlib.sha256(plan_bytes)
        h.update(f"|{config_digest(self.config)}|{self.seed}|{self.max_boxes}".encode())
        return h.hexdigest()[:16]


def execute_job(job: ExecutionJob) -> Row:
    """Execute one kept plan in physics (a worker's task)."""
    plan_ = load_plan(job.plan_file)
    scenario = job.scenario if job.scenario is not None else load_scenario(job.instance)
    env_kwargs = {"max_boxes": job.max_boxes} if job.max_boxes is not None else {}
    report = execute_plan(scenario, plan_, job.config, seed=job.seed, env_kwargs=env_kwargs)
    return row_of(job.instance, job.planner, report) | {"inputs_digest": job.digest()}


def run_execution_bench(
    out_dir: str | Path,
    config: ExpertConfig | None = None,
    seed: int = 0,
    limit: int | None = None,
    progress: Callable[[int, int], object] | None = None,
    suites: Sequence[str] | None = None,
    max_boxes: int | None = None,
    jobs: int = 1,
    backend: Backend = "process",
    address: str | None = None,
) -> ExecutionBenchOutcome:
    """Execute every successful plan of a planner benchmark folder and write the execution CSV and summary.

    Args:
        out_dir: A ``relopush bench --out`` folder (``results.csv`` and ``plans/``).
        config: Expert settings (default: ``configs/agents/expert.yaml``); ``replan: false`` writes the
            open-loop files.
        seed: Seed of every episode's reset.
        limit: Only the first ``limit`` instances of each family (in results order).
        progress: Called after each plan with (plans done in this call, plans to run in this call).
        suites: The scenario targets the benchmark ran on, to find instances by name; default: each instance
            name as a target (``boss-8#3``: the published families).
        max_boxes: Box slots of every episode's environment (default: sized for each scenario, at least 16); a
            plan whose scenario has more boxes gets an error row.
        jobs: Executions at a time (worker processes, or the CPUs of a local Ray).
        backend: ``process`` or ``ray`` (see :mod:`scripts.batch`).
        address: Ray cluster address (``ray`` backend).

    Raises:
        RelopushError: No results.csv in the folder, an execution CSV of another version, or a bad suite.
    """
    out = Path(out_dir)
    known = {m.scenario.name: m.scenario for m in load_suites(suites)} if suites else {}
    results = out / "results.csv"
    if not results.is_file():
        raise RelopushError(f"{out}: no results.csv (run 'relopush bench --out {out}' first)")
    cfg = config if config is not None else load_expert_config()
    csv_path, md_path = execution_files(out, cfg.replan)
    planned = read_results(results)
    if limit is not None:
        kept: list[Row] = []
        per_family: dict[str, int] = {}
        for r in sorted(planned, key=instance_order):
            fam = family_of(r["instance"])
            if per_family.get(fam, 0) < limit:
                kept.append(r)
                per_family[fam] = per_family.get(fam, 0) + 1
        planned = kept
    jobs_all = [
        ExecutionJob(
            r["instance"],
            r["planner"],
            out / "plans" / plan_file_name(r["instance"], r["planner"]),
            known.get(r["instance"]),
            cfg,
            seed,
            max_boxes,
        )
        for r in sorted(planned, key=instance_order)
        if r["success"] == "1"
    ]
    table: Table[ExecutionJob] = Table(
        csv_path,
        EXECUTION_COLUMNS,
        "execution",
        key=lambda job: (job.instance, job.planner),
        row_key=lambda row: (row["instance"], row["planner"]),
        same_inputs=lambda job, old: old["inputs_digest"] == job.digest(),
        # A row whose task failed (a plan file missing or unreadable) is made again once the cause is gone.
        redo=lambda _, old: old["end"] == "error",
        conflict=lambda job: (
            f"{csv_path}: the row of {job.instance} / {job.planner} was made from another plan or other expert "
            "settings; use another folder (or delete the row)"
        ),
        summaries=(md_path.name,),
    )
    with open_table(table) as held:
        run = held.run(jobs_all, execute_job, _failed, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
        all_rows = sorted_rows(run.rows.values())
        atomic_write_text(md_path, execution_markdown(all_rows, planned, cfg))
    return ExecutionBenchOutcome(all_rows, run.ran, run.skipped, len(planned) - len(jobs_all), csv_path, md_path)


@dataclass(frozen=True)
class ExecutionStats:
    """Aggregates of one (family, planner) over its executed plans.

    Attributes:
        family: Family name.
        planner: Planner name.
        n_instances: Instances of the family in results.csv.
        n_planned: Instances with a successful plan.
        n_executed: Plans executed.
        n_success: Executions that ended with every box at its goal.
        mean_error_xy_m: Mean over successful executions of their mean final box centre error, metres.
        max_error_xy_m: Largest final box centre error of a successful execution, metres.
        mean_error_yaw_rad: Mean over successful executions of their mean final orientation error, radians.
        max_step_error_xy_m: Largest distance of the robot from the final pose of a completed step, metres.
        n_replanned: Executions that replanned at least once.
        mean_replans: Mean replans per execution.
        contact_losses: Contact losses over all executions.
        nudges: Boxes nudged over all executions.
        mean_sim_time_s: Mean simulated time per execution, seconds.
        mean_wall_time_s: Mean wall-clock time per execution (replanning included), seconds.
    """

    family: str
    planner: str
    n_instances: int
    n_planned: int
    n_executed: int
    n_success: int
    mean_error_xy_m: float
    max_error_xy_m: float
    mean_error_yaw_rad: float
    max_step_error_xy_m: float
    n_replanned: int
    mean_replans: float
    contact_losses: int
    nudges: int
    mean_sim_time_s: float
    mean_wall_time_s: float


def _ints(rows: Sequence[Row], key: str) -> list[int]:
    return [int(r[key]) for r in rows if r.get(key, "") != ""]


def execution_stats(rows: Sequence[Row], planned: Sequence[Row], family: str | None = None) -> ExecutionStats:
    """Aggregates of the rows of one family (all rows when ``family`` is None) and planner."""
    rs = [r for r in rows if family is None or family_of(r["instance"]) == family]
    ps = [r for r in planned if family is None or family_of(r["instance"]) == family]
    planner = ",".join(sorted({r["planner"] for r in ps})) or "-"
    ok = [r for r in rs if r["success"] == "1"]
    return ExecutionStats(
        family=family or "all",
        planner=planner,
        n_instances=len(ps),
        n_planned=sum(1 for r in ps if r["success"] == "1"),
        n_executed=len(rs),
        n_success=sum(1 for r in rs if r["success"] == "1"),
        mean_error_xy_m=mean(floats(ok, "mean_error_xy_m")),
        max_error_xy_m=max(floats(ok, "max_error_xy_m"), default=math.nan),
        mean_error_yaw_rad=mean(floats(ok, "mean_error_yaw_rad")),
        max_step_error_xy_m=max(floats(rs, "max_step_error_xy_m"), default=math.nan),
        n_replanned=sum(1 for n in _ints(rs, "n_replans") if n > 0),
        mean_replans=mean([float(n) for n in _ints(rs, "n_replans")]),
        contact_losses=sum(_ints(rs, "contact_losses")),
        nudges=sum(_ints(rs, "n_nudges")),
        mean_sim_time_s=mean(floats(rs, "sim_time_s")),
        mean_wall_time_s=mean(floats(rs, "wall_time_s")),
    )


def execution_markdown(rows: Sequence[Row], planned: Sequence[Row], config: ExpertConfig) -> str:
    """execution.md: one line per family and an overall line, then the failed executions with their reasons."""
    mode = f"closed loop (at most {config.max_replans} replans)" if config.replan else "open loop (no replanning)"
    lines = [
        "# Plans executed in physics",
        "",
        f"Expert: {mode}. Success: the environment ended the episode with every box within 0.03 m and 0.10 rad of"
        " its goal (the expert stops at that step).",
        "",
        "| family | planner | planned | executed ok | rate | mean err [mm] | max err [mm] | mean err [deg] |"
        " max stop err [mm] | replanned | mean replans | contact losses | nudged boxes | mean sim time [s] |"
        " mean wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    families = list(dict.fromkeys(family_of(r["instance"]) for r in sorted(planned, key=instance_order)))
    for fam in [*families, None]:
        s = execution_stats(rows, planned, fam)
        rate = s.n_success / s.n_executed if s.n_executed else math.nan
        name = f"**{s.family}**" if fam is None else s.family
        lines.append(
            f"| {name} | {s.planner} | {s.n_planned}/{s.n_instances} | {s.n_success}/{s.n_executed} |"
            f" {fmt(rate, 0, 100.0)}% | {fmt(s.mean_error_xy_m, 1, 1000.0)} | {fmt(s.max_error_xy_m, 1, 1000.0)} |"
            f" {fmt(s.mean_error_yaw_rad, 2, 180.0 / math.pi)} | {fmt(s.max_step_error_xy_m, 1, 1000.0)} |"
            f" {s.n_replanned}/{s.n_executed} |"
            f" {fmt(s.mean_replans, 2, 1.0)} | {s.contact_losses} | {s.nudges} | {fmt(s.mean_sim_time_s)} |"
            f" {fmt(s.mean_wall_time_s)} |"
        )
    failed = [r for r in rows if r["success"] != "1"]
    lines += [
        "",
        "Errors are final box errors of the successful executions, at the step that ended the episode (mean over",
        "the boxes of an execution, then over executions; the last pushed box is still on the bumper then, inside",
        "the tolerance; failed ones leave boxes metres from their goals and are listed below); *max stop err* is",
        "the largest distance of the robot from the final pose of a step (tracking); *nudged boxes* counts boxes",
        "moved more than 1 mm in a step that did not push them.",
        "",
        f"Failed executions: {len(failed)}",
        "",
    ]
    lines += [f"* {r['instance']} ({r['planner']}): {r['reason']}" for r in failed]
    lines.append("")
    return "\n".join(lines)
