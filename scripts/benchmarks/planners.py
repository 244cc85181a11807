"""Planner benchmarks over instance families (``relopush bench``), with the results contract of DESIGN section 3.

``DIR/results.csv`` holds one row per (instance, planner): the columns of DESIGN section 3 plus ``valid`` (the
independent validator's verdict on the returned plan: 1 valid, 0 invalid, empty for failures). Rows are written
as instances finish (each write atomic), so an interrupted run loses nothing and a rerun skips the rows already
there (resume). Instances run in parallel worker processes, one instance per process; a failure or an exception
in one instance becomes a row with its reason, never the end of the run. Every plan is kept as
``DIR/plans/<instance>__<planner>.json``. A failed row names the class of its failure (``failure``: time limit,
dead end, unsolvable instance, invalid scenario, or ``error`` when the task itself failed) beside its reason and
its search counts. ``DIR/summary.md`` tabulates each family (success rate, median and mean planning time, mean
lengths over successes) beside the authors' reference figures where they exist
(``relopush_env/data/benchmarks/reference``), and counts its failures by class; ``DIR/summary.png`` draws the
successes.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from agents.evaluation.stats import count, family_of, floats, fmt, groups, median
from agents.learning.scorer import checked_scorer, scorer_for
from planner.config import PlannerConfig, PtGraphConfig
from planner.plans import FAILURE_KINDS, Plan, save_plan
from planner.registry import plan, resolve_planner
from planner.validate import validate_plan
from relopush_env.config import config_digest
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text, prepare_dir
from relopush_env.scenario import Scenario, benchmarks_dir, load_suites
from scripts.batch import Backend
from scripts.tables import Row, Table, instance_table, open_table, read_table, sorted_rows

#: The failure class of a row whose task raised or whose worker died (beside the planners' own classes).
ERROR = "error"

#: Columns of results.csv: DESIGN section 3 (with the failure class after the reason), then the validator's verdict
#: and the identity of the inputs (digests of the scenario's content and of the planner configuration, so that a
#: rerun resumes only identical runs).
RESULT_COLUMNS = (
    "instance",
    "planner",
    "success",
    "reason",
    "failure",
    "planning_time_s",
    "push_length_m",
    "transit_length_m",
    "total_length_m",
    "n_prerelocations",
    "n_relocations",
    "n_backtracks",
    "n_expanded",
    "valid",
    "scenario_digest",
    "planner_digest",
)


@dataclass(frozen=True)
class BenchJob:
    """One (instance, planner) run.

    Attributes:
        scenario: The instance.
        planner: Planner name or YAML file.
        time_limit_s: Planning budget, seconds (``None``: the planner's own).
        plans_dir: Where the plan JSON goes (``None``: not kept).
        scorer: The learned scorer of a ``lazy: learned`` planner (a model folder; ``None``: the shipped one).
        scorer_digest: The digest of that scorer's files (:func:`agents.learning.scorer.checked_scorer`; ``""``
            for a planner without one).
    """

    scenario: Scenario
    planner: str
    time_limit_s: float | None
    plans_dir: Path | None
    scorer: str | None = None
    scorer_digest: str = ""

    @property
    def config(self) -> PlannerConfig:
        """The planner configuration with the budget applied."""
        return resolve_planner(self.planner, self.time_limit_s)

    @property
    def key(self) -> tuple[str, str]:
        """The (instance, planner) key of the job's row."""
        return self.scenario.name, self.config.name

    def digests(self) -> tuple[str, str]:
        """Digests of the scenario's content and of the planner configuration (with the scorer's content, if any)."""
        config = self.config
        learned = isinstance(config, PtGraphConfig) and config.needs_scorer
        return self.scenario.digest(), config_digest(config) + (f":{self.scorer_digest}" if learned else "")


def plan_file_name(instance: str, planner: str) -> str:
    """File name of a kept plan (``#`` and path separators replaced)."""
    safe = instance.replace("#", "_").replace("/", "_")
    return f"{safe}__{Path(planner).stem}.json"


def _plan_files(key: Hashable) -> tuple[str, ...]:
    """The plan file of the row of an (instance, planner) key, relative to the bench folder."""
    instance, planner = cast(tuple[str, str], key)
    return (f"plans/{plan_file_name(instance, planner)}",)


def row_of(plan_: Plan, valid: bool | None) -> Row:
    """A results.csv row of a plan (every value as text)."""
    m = plan_.metrics
    return {
        "instance": plan_.scenario,
        "planner": plan_.planner,
        "success": "1" if plan_.success else "0",
        "reason": plan_.reason or "",
        "failure": plan_.failure or "",
        "planning_time_s": f"{plan_.planning_time_s:.3f}",
        "push_length_m": f"{m.push_length_m:.4f}",
        "transit_length_m": f"{m.transit_length_m:.4f}",
        "total_length_m": f"{m.total_length_m:.4f}",
        "n_prerelocations": str(m.n_prerelocations),
        "n_relocations": str(m.n_relocations),
        "n_backtracks": str(m.n_backtracks),
        "n_expanded": str(m.n_expanded),
        "valid": "" if valid is None else ("1" if valid else "0"),
    }


def run_job(job: BenchJob) -> Row:
    """Plan, validate and keep one instance (a worker's task)."""
    config = job.config
    scorer = scorer_for(config, job.scorer)
    result = plan(job.scenario, config, scorer=scorer)
    valid = validate_plan(job.scenario, result).ok if result.success else None
    if job.plans_dir is not None:
        save_plan(result, job.plans_dir / plan_file_name(job.scenario.name, config.name))
    return _with_digests(row_of(result, valid), job)


def _with_digests(row: Row, job: BenchJob) -> Row:
    row["scenario_digest"], row["planner_digest"] = job.digests()
    return row


def failure_row(job: BenchJob, reason: str) -> Row:
    """The row of a job that raised or whose worker died."""
    row = dict.fromkeys(RESULT_COLUMNS, "")
    instance, planner = job.key
    row.update(instance=instance, planner=planner, success="0", reason=reason, failure=ERROR)
    return _with_digests(row, job)


def read_results(path: Path) -> list[Row]:
    """Rows of an existing results.csv (empty if there is none).

    Raises:
        RelopushError: The file exists but its header is not the results header.
    """
    return read_table(path, RESULT_COLUMNS, "results")


@dataclass(frozen=True)
class BenchOutcome:
    """What a benchmark run did.

    Attributes:
        rows: Every row of results.csv after the run.
        ran: Rows run in this call.
        skipped: (instance, planner) pairs already in results.csv.
        out_dir: The output folder.
    """

    rows: tuple[Row, ...]
    ran: int
    skipped: int
    out_dir: Path


def run_bench(
    suites: Sequence[str],
    planners: Sequence[str],
    out_dir: str | Path,
    limit: int | None = None,
    time_limit_s: float | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    scorer: str | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> BenchOutcome:
    """Run planners on instance suites and write results.csv, summary.md and summary.png.

    Rows are keyed by (instance, planner) and carry the digests of the scenario's content and of the planner
    configuration (with the learned scorer's files): a rerun skips a row only when both are the same, and refuses a
    folder whose rows came from other inputs under the same names (an edited planner YAML, another file with the
    same scenario name, another scorer).

    Args:
        suites: Scenario targets (families, slices, files).
        planners: Planner names or YAML files.
        out_dir: Output folder (created).
        limit: First instances of each suite.
        time_limit_s: Planning budget per instance, seconds (default: each planner's own).
        jobs: Tasks at a time (one instance each).
        progress: Called after each row with (rows done in this call, rows to run in this call).
        scorer: Model folder of the learned scorer for ``lazy: learned`` planners (default: the shipped model).
        backend: ``process`` (local worker processes) or ``ray``.
        address: Ray cluster address (``ray`` backend).

    Raises:
        RelopushError: Bad suite, planner, scorer, output folder or mismatched inputs (before anything runs).
    """
    configs = [resolve_planner(p, time_limit_s) for p in planners]
    scenarios = [m.scenario for m in load_suites(suites, limit)]
    names = [c.name for c in configs]
    if len(set(names)) != len(names):
        raise RelopushError(f"two planners share a name: {', '.join(names)}")
    scorer_digest = checked_scorer(configs, scorer)
    out = prepare_dir(out_dir)
    results = out / "results.csv"
    table: Table[BenchJob] = instance_table(
        results, RESULT_COLUMNS, "results", "planner", "planner configuration",
        files=_plan_files, summaries=("summary.md", "summary.png"),
    )  # fmt: skip
    jobs_all = [
        BenchJob(sc, p, time_limit_s, out / "plans", scorer, scorer_digest) for sc in scenarios for p in planners
    ]
    with open_table(table) as held:
        run = held.run(jobs_all, run_job, failure_row, n_jobs=jobs, backend=backend, address=address, progress=progress)
        rows = sorted_rows(run.rows.values())
        write_summary(out, rows)
    return BenchOutcome(rows, run.ran, run.skipped, out)


# --------------------------------------------------------------------------------------------------- summary


@dataclass(frozen=True)
class FamilyStats:
    """Aggregates of one (family, planner) over its instances.

    Attributes:
        family: Family name.
        planner: Planner name.
        n: Instances.
        successes: Instances solved.
        valid: Solved instances whose plan passed the validator.
        median_time_s: Median planning time over successes (NaN if none).
        mean_time_s: Mean planning time over successes.
        mean_push_m: Mean pushing length over successes.
        mean_transit_m: Mean transit length over successes.
        mean_total_m: Mean total length over successes.
        mean_prerelocations: Mean prerelocations over successes.
        mean_relocations: Mean relocations over successes.
    """

    family: str
    planner: str
    n: int
    successes: int
    valid: int
    median_time_s: float
    mean_time_s: float
    mean_push_m: float
    mean_transit_m: float
    mean_total_m: float
    mean_prerelocations: float
    mean_relocations: float


def family_stats(rows: Iterable[Row]) -> list[FamilyStats]:
    """Per (family, planner) aggregates, in order of first appearance."""
    return [
        FamilyStats(
            g.family,
            g.who,
            g.n,
            g.successes,
            count(g.ok, "valid"),
            g.median("planning_time_s"),
            g.mean("planning_time_s"),
            g.mean("push_length_m"),
            g.mean("transit_length_m"),
            g.mean("total_length_m"),
            g.mean("n_prerelocations"),
            g.mean("n_relocations"),
        )
        for g in groups(rows, "planner")
    ]


def reference_rows() -> list[Row]:
    """The authors' C++ results on the published instances (shipped; see its README)."""
    path = benchmarks_dir() / "reference" / "results.csv"
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def summary_markdown(rows: Sequence[Row]) -> str:
    """summary.md: one table per family, our planners and the reference on the same instances."""
    ours = family_stats(rows)
    instances = {r["instance"] for r in rows}
    ref_rows = [dict(r, valid="") for r in reference_rows() if r["instance"] in instances]
    ref = {(s.family, s.planner): s for s in family_stats(ref_rows)}
    lines = ["# Benchmark summary", ""]
    header = (
        "| planner | solved | valid | median time [s] | mean time [s] | push [m] | transit [m] | total [m] |"
        " prereloc. | reloc. |"
    )
    sep = "|---|---|---|---|---|---|---|---|---|---|"
    for fam in dict.fromkeys(s.family for s in ours):
        lines += [f"## {fam}", "", header, sep]
        for s in (x for x in ours if x.family == fam):
            lines.append(
                f"| {s.planner} | {s.successes}/{s.n} | {s.valid}/{s.successes} | {fmt(s.median_time_s, 2)} |"
                f" {fmt(s.mean_time_s, 2)} | {fmt(s.mean_push_m)} | {fmt(s.mean_transit_m)} |"
                f" {fmt(s.mean_total_m)} | {fmt(s.mean_prerelocations)} | {fmt(s.mean_relocations)} |"
            )
        for (rfam, rplanner), s in ref.items():
            if rfam == fam:
                lines.append(
                    f"| reference C++ {rplanner} | {s.successes}/{s.n} | - | {fmt(s.median_time_s, 2)} |"
                    f" {fmt(s.mean_time_s, 2)} | {fmt(s.mean_push_m)} | - | {fmt(s.mean_total_m)} |"
                    f" {fmt(s.mean_prerelocations)} | {fmt(s.mean_relocations)} |"
                )
        lines.append("")
        lines += failure_lines([r for r in rows if family_of(r["instance"]) == fam])
    lines += [
        "Times are planning times of successful instances; lengths are means over successes. The reference rows",
        "are the authors' C++ planner on the same instances (its total length omits transits inside multi-edge",
        "chains; see relopush_env/data/benchmarks/reference/README.md).",
        "",
    ]
    return "\n".join(lines)


def failure_lines(rows: Sequence[Row]) -> list[str]:
    """The failures of one family's rows by class and planner (nothing when every row succeeded).

    A class per failed row: ``time_limit``, ``dead_end`` (the search ran out of options), ``unsolvable`` (a
    certificate proves that no planner can solve the instance), ``invalid`` (the scenario violates the model), or
    ``error`` (the task raised or its worker died); with the median search nodes and backtracks of the failures.
    """
    failed = [r for r in rows if r["success"] != "1"]
    if not failed:
        return []
    classes = (*FAILURE_KINDS, ERROR)
    lines = [
        "| planner | failed | "
        + " | ".join(c.replace("_", " ") for c in classes)
        + " | median nodes | median backtracks |",
        "|---|---|" + "---|" * (len(classes) + 2),
    ]
    for planner in dict.fromkeys(r["planner"] for r in failed):
        mine = [r for r in failed if r["planner"] == planner]
        counts = [sum(1 for r in mine if r["failure"] == c) for c in classes]
        lines.append(
            f"| {planner} | {len(mine)} | "
            + " | ".join(str(n) for n in counts)
            + f" | {fmt(median(floats(mine, 'n_expanded')), 0)} | {fmt(median(floats(mine, 'n_backtracks')), 0)} |"
        )
    return ["Failures:", "", *lines, ""]


def write_summary(out_dir: Path, rows: Sequence[Row]) -> None:
    """Write summary.md and summary.png of the rows."""
    from relopush_env.render import save_bench_picture

    atomic_write_text(out_dir / "summary.md", summary_markdown(rows))
    stats = family_stats(rows)
    save_bench_picture(
        [(s.family, s.planner, s.successes / s.n if s.n else 0.0, s.median_time_s, s.mean_push_m) for s in stats],
        out_dir / "summary.png",
    )
