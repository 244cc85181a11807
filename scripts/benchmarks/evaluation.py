"""Planners and policies side by side (``relopush evaluate``): the batches and their resumable tables.

The per-room work is :func:`agents.evaluation.task_level.evaluate_job`; :func:`run_evaluation` runs it for every
(room, agent, seed) of the splits or suites through the batch runner (resumable table keyed by room, agent and seed,
checked by digests), then writes the protocol's report (:mod:`agents.evaluation.protocol`, ``report.md`` and
``report.png``), a section per split or suite target. :func:`run_low_level_evaluation` does the same per
(agent, seed, episode) for the low-level agents of :mod:`agents.evaluation.low_level` (``low_level.csv``,
``low_level.md``, ``low_level.png``). A report covers every row of the folder on its sections' rooms or episodes:
agents of earlier runs on the same rooms are reported beside this run's.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.evaluation.low_level import (
    LOW_LEVEL_COLUMNS,
    LOW_LEVEL_ENV,
    LOW_LEVEL_REPORT,
    LowLevelAgent,
    LowLevelJob,
    evaluate_low_level,
    failed_row,
    low_level_jobs,
    row_order,
)
from agents.evaluation.protocol import ReportKind, Section, section_stats, write_protocol_report
from agents.evaluation.report import TASK_REPORT
from agents.evaluation.splits import HELD_OUT_SEEDS_FROM, load_split
from agents.evaluation.task_level import (
    EVALUATION_COLUMNS,
    Agent,
    EvalJob,
    agent_inputs,
    evaluate_job,
    failure_row,
)
from agents.learning.scorer import checked_scorer
from planner.registry import resolve_planner
from relopush_env.errors import RelopushError
from relopush_env.files import prepare_dir
from relopush_env.scenario import Scenario, load_suites
from scripts.batch import Backend
from scripts.tables import Row, Table, instance_table, open_table, sorted_rows

#: Seeds of the stochastic agents unless told otherwise.
DEFAULT_SEEDS = (0, 1, 2)


@dataclass(frozen=True)
class EvaluationOutcome:
    """What an evaluation run did.

    Attributes:
        rows: Every row of the table.
        ran: Rows run in this call.
        skipped: Rows kept from an earlier run.
        out_dir: The folder.
        reference: The reference agent of the paired comparison (``None``: none had rows).
    """

    rows: tuple[Row, ...]
    ran: int
    skipped: int
    out_dir: Path
    reference: str | None


def check_protocol(agents: Sequence[str], stochastic: Sequence[str], reference: str | None,
                   groups: Mapping[str, Sequence[str]], seeds: Sequence[int]) -> None:  # fmt: skip
    """Refuse a reference or groups the report could not use, before anything runs.

    Raises:
        RelopushError: A reference that is not among the agents or is stochastic; a group member that is not
            among the agents or is in two groups; a group without members or labelled with another agent's name; no
            seeds, or a seed given twice.
    """
    if not seeds or len(set(seeds)) != len(seeds):
        raise RelopushError(f"--seeds {','.join(map(str, seeds))}: give at least one seed, each once")
    if reference is not None:
        if reference not in agents:
            raise RelopushError(f"--reference {reference}: not one of the agents ({', '.join(agents)})")
        if reference in stochastic:
            raise RelopushError(f"--reference {reference}: a stochastic agent (one run per seed) cannot be the "
                                "reference; choose a deterministic one")  # fmt: skip
    seen: dict[str, str] = {}
    for label, members in groups.items():
        if not members:
            raise RelopushError(f"--group {label}: no members")
        if label in agents and label not in members:
            raise RelopushError(f"--group {label}: the label names another agent; choose another")
        for m in members:
            if m not in agents:
                raise RelopushError(f"--group {label}: {m} is not one of the agents")
            if m in seen:
                raise RelopushError(f"--group {label}: {m} is already in the group {seen[m]}")
            seen[m] = label


def _reference(rows: Sequence[Row], reference: str | None, default: str) -> str | None:
    """The reference: the one asked for, else ``default`` when it has rows, else none."""
    if reference is not None:
        return reference
    return default if any(r["agent"] == default for r in rows) else None


def report_files(kind: ReportKind) -> tuple[str, ...]:
    """The files of a report (``report.md`` and ``report.png``), checked with the table before any work."""
    return f"{kind.stem}.md", f"{kind.stem}.png"


def _report(out: Path, kind: ReportKind, rows: Sequence[Row], sections: Sequence[Section], agents: Sequence[str],
            reference: str | None, groups: Mapping[str, Sequence[str]]) -> None:  # fmt: skip
    stats = [section_stats(rows, s, kind, agents, reference, groups) for s in sections]
    write_protocol_report(out, kind, stats)


def task_sections(suites: Sequence[str], splits: Sequence[str],
                  limit: int | None) -> tuple[list[Section], list[Scenario]]:  # fmt: skip
    """The report's sections (each split, then each suite target) and their rooms, each once.

    Raises:
        RelopushError: A split that is not task-level, a bad target, no room at all, or two different rooms of
            the same name.
    """
    sections: list[Section] = []
    rooms: dict[str, Scenario] = {}

    def add(section: Section, found: Sequence[Scenario]) -> None:
        sections.append(section)
        for sc in found:
            # Rows are keyed by the room's name: two sections may share a room, never a name for two rooms.
            if rooms.setdefault(sc.name, sc).digest() != sc.digest():
                raise RelopushError(f"{section.name}: another room is also named {sc.name!r}; rename one")

    for name in dict.fromkeys(splits):
        split = load_split(name)
        if split.level != "task":
            raise RelopushError(f"--split {name}: a low-level split (use it with --env {split.env})")
        found = split.instances(limit)
        what = f"the first {limit} rooms of each target; " if limit is not None else ""
        add(Section(split.name, what + split.description, tuple(sc.name for sc in found)), found)
    what = f"the first {limit} rooms of " if limit is not None else ""
    for target in dict.fromkeys(suites):
        mine = [m.scenario for m in load_suites([target], limit)]
        add(Section(target, f"{what}the suite target {target}.", tuple(sc.name for sc in mine)), mine)
    if not rooms:
        raise RelopushError("no rooms: give --split or --suite")
    return sections, list(rooms.values())


def run_evaluation(
    suites: Sequence[str],
    agents: Sequence[str],
    out_dir: str | Path,
    *,
    splits: Sequence[str] = (),
    limit: int | None = None,
    physics: bool = False,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    reference: str | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    scorer: str | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> EvaluationOutcome:
    """Evaluate every agent on every room of the splits and suites; write evaluation.csv, report.md, report.png.

    A stochastic agent runs once per seed of ``seeds``, the others once. The report has a section per split,
    then per suite target, each with every agent that has rows on its rooms.

    Args:
        suites: Suite targets (each its own section).
        agents: Agent names (:mod:`agents.evaluation.task_level`).
        out_dir: Output folder (created; reused to resume).
        splits: Task-level split names or files (:mod:`agents.evaluation.splits`).
        limit: Only the first ``limit`` rooms of each target.
        physics: Also execute plans and macro steps in physics.
        seeds: Seeds of the stochastic agents.
        reference: The agent the others are paired with (default ``boss`` when it has rows).
        groups: Group labels and their members (several trainings of one method), reported as one entry.
        jobs: Tasks at a time.
        progress: Called after every row with (rows made, rows to make).
        scorer: The learned scorer of ``boss-learned``.
        backend: ``process`` or ``ray``.
        address: Ray cluster address.

    Rows are keyed by (room, agent, seed) and carry the digests of the scenario and of everything that makes the
    agent's row (its planner configuration or model, the learned scorer of a ``lazy: learned`` planner, the task
    environment's settings, the expert's with ``physics``: :func:`agents.evaluation.task_level.agent_inputs`).

    Raises:
        RelopushError: A bad split, suite, agent, scorer, reference or group, an empty selection, an output folder
            that cannot be written, or rows of another scenario or agent under the same names.
    """
    parsed = [Agent.parse(a) for a in agents]
    groups = dict(groups or {})
    check_protocol(agents, [a.name for a in parsed if a.stochastic], reference, groups, seeds)
    sections, rooms = task_sections(suites, splits, limit)
    scorer_digest = checked_scorer([resolve_planner(a.path) for a in parsed if a.kind == "planner"], scorer)
    out = prepare_dir(out_dir)
    path = out / "evaluation.csv"
    table: Table[EvalJob] = instance_table(path, EVALUATION_COLUMNS, "evaluation", "agent", "agent", ("seed",),
                                           summaries=report_files(TASK_REPORT))  # fmt: skip
    inputs = {a.name: agent_inputs(a, physics, scorer_digest) for a in parsed}
    todo = [EvalJob(sc, a, physics, scorer, s, inputs[a.name]) for sc in rooms for a in parsed
            for s in (seeds if a.stochastic else [None])]  # fmt: skip
    with open_table(table) as held:
        run = held.run(todo, evaluate_job, failure_row, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
        rows = sorted_rows(run.rows.values())
        ref = _reference(rows, reference, "boss")
        _report(out, TASK_REPORT, rows, sections, agents, ref, groups)
    return EvaluationOutcome(rows, run.ran, run.skipped, out, ref)


def low_level_section(split: str | None, episodes: int | None, first_seed: int) -> tuple[Section, tuple[int, ...]]:
    """The section and episode seeds of a low-level evaluation: a split's, or ``episodes`` from ``first_seed``.

    Raises:
        RelopushError: A task-level split, both a split and ``episodes`` or neither, or seeds below the held-out
            ones.
    """
    if (split is None) == (episodes is None):
        raise RelopushError("the low level needs --split or --episodes (not both)")
    if split is not None:
        config = load_split(split)
        if config.level != "low":
            raise RelopushError(f"--split {split}: a task-level split (use it without --env)")
        seeds = config.episode_seeds()
        return Section(config.name, config.description, tuple(map(str, seeds))), seeds
    assert episodes is not None
    if first_seed < HELD_OUT_SEEDS_FROM:
        raise RelopushError(f"--first-seed {first_seed}: seeds below {HELD_OUT_SEEDS_FROM:,} are seeds of the "
                            "demonstrations or of training curves")  # fmt: skip
    seeds = tuple(range(first_seed, first_seed + episodes))
    name = f"seeds {seeds[0]}-{seeds[-1]}"
    return Section(name, f"{LOW_LEVEL_ENV} episodes of {name}.", tuple(map(str, seeds))), seeds


def run_low_level_evaluation(
    agents: Sequence[str],
    out_dir: str | Path,
    *,
    split: str | None = None,
    episodes: int | None = None,
    first_seed: int = HELD_OUT_SEEDS_FROM,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    reference: str | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> EvaluationOutcome:
    """Run every low-level agent on the same PushOne-v0 episodes; write low_level.csv, low_level.md and .png.

    One task and one row per (agent, seed, episode) (:mod:`agents.evaluation.low_level`); a rerun keeps the rows
    of the same agent, runs failed rows again and refuses rows made from other inputs under the same agent name.

    Args:
        agents: Agent names.
        out_dir: Output folder (created; reused to resume).
        split: A low-level split name or file (its seeds), or ``None`` with ``episodes``.
        episodes: Episodes from ``first_seed`` on (without a split).
        first_seed: The first episode seed (without a split).
        seeds: Seeds of the stochastic agents.
        reference: The agent the others are paired with (default ``expert`` when it has rows).
        groups: Group labels and their members.
        jobs: Tasks at a time.
        progress: Called after every row with (rows made, rows to make).
        backend: ``process`` or ``ray``.
        address: Ray cluster address.

    Raises:
        RelopushError: A bad agent, split, reference or group, an output folder that cannot be written, or rows
            of other inputs.
    """
    parsed = [LowLevelAgent.parse(a) for a in agents]
    groups = dict(groups or {})
    check_protocol(agents, [a.name for a in parsed if a.stochastic], reference, groups, seeds)
    section, episode_seeds = low_level_section(split, episodes, first_seed)
    out = prepare_dir(out_dir)
    path = out / "low_level.csv"
    table: Table[LowLevelJob] = Table(
        path,
        LOW_LEVEL_COLUMNS,
        "low-level evaluation",
        key=lambda job: job.key,
        row_key=lambda row: (row["agent"], row["seed"], row["episode_seed"]),
        redo=lambda _, old: not old["success"],
        same_inputs=lambda job, old: old["agent_digest"] == job.agent.digest,
        conflict=lambda job: (
            f"{path}: the rows of {job.agent.name} were made from another model or other settings of the same "
            "name; use another folder"
        ),
        order=row_order,
        summaries=report_files(LOW_LEVEL_REPORT),
    )
    with open_table(table) as held:
        run = held.run(low_level_jobs(parsed, episode_seeds, seeds), evaluate_low_level, failed_row, n_jobs=jobs,
                       backend=backend, address=address, progress=progress)  # fmt: skip
        rows = tuple(sorted(run.rows.values(), key=row_order))
        ref = _reference(rows, reference, "expert")
        _report(out, LOW_LEVEL_REPORT, rows, [section], agents, ref, groups)
    return EvaluationOutcome(rows, run.ran, run.skipped, out, ref)
