"""A checkpoint's evaluation: recorded from the protocol's tables and measured again (docs/design.md 6b, 6d).

:func:`record_evaluation` reads the rows ``relopush evaluate`` wrote for a shipped checkpoint (the agent named by
the checkpoint's name, with the digest of its weights) on every unit of a split, and writes what the protocol
reports of it into its ``checkpoint.json`` and ``README.md``: the command, the success with its Wilson 95 % interval,
the paired comparison with the reference (McNemar's table and exact p, the level's metrics over the units both
solved), the means of those metrics over its units, every other run of the split in the same table, and the outcomes
of its first units as the rows hold them. :func:`remeasure` runs the checkpoint again on those units, one row each,
with the functions ``relopush evaluate`` runs, so that a test compares the outcomes exactly.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from agents.evaluation.low_level import LOW_LEVEL_REPORT, LowLevelAgent, LowLevelJob, evaluate_low_level
from agents.evaluation.protocol import ReportKind, RunSuccess, Section, section_stats
from agents.evaluation.report import TASK_REPORT
from agents.evaluation.splits import load_split
from agents.evaluation.stats import Row
from agents.evaluation.task_level import Agent, EvalJob, agent_inputs, evaluate_job
from agents.learning.checkpoints import Checkpoint, Level, read_checkpoint, shipped_folder, write_record
from relopush_env.errors import RelopushError

#: The row columns kept per recorded unit, by level (what :func:`remeasure` compares).
RECORDED_COLUMNS: dict[Level, tuple[str, ...]] = {
    "low": ("success", "length", "return"),
    "task": ("success", "n_decisions", "push_length_m", "total_length_m"),
}
#: The table and the report of each level.
TABLES: dict[Level, tuple[str, ReportKind]] = {"low": ("low_level.csv", LOW_LEVEL_REPORT),
                                               "task": ("evaluation.csv", TASK_REPORT)}  # fmt: skip
#: The reference of each level unless told otherwise (that of ``relopush evaluate``).
REFERENCES: dict[Level, str] = {"low": "expert", "task": "boss"}


def shipped_checkpoint(name: str) -> Checkpoint:
    """A checkpoint shipped in the package, by name.

    Raises:
        RelopushError: No shipped checkpoint of that name.
    """
    folder = shipped_folder(name)
    if folder is None:
        raise RelopushError(f"{name}: not a shipped checkpoint (agents/data/checkpoints/<name>/checkpoint.json)")
    return read_checkpoint(folder)


def split_section(split: str, level: Level, limit: int | None = None) -> Section:
    """The report section of a split of a level: its name, description and units (episode seeds or rooms).

    Args:
        split: The split's name or file.
        level: The level it must be of.
        limit: Only the first ``limit`` rooms of each target of a task-level split (``relopush evaluate --limit``).

    Raises:
        RelopushError: A split of the other level, or a limit on a low-level split.
    """
    config = load_split(split)
    if config.level != level:
        raise RelopushError(f"--split {split}: a {config.level}-level split, not of the {level} level")
    if level == "low":
        if limit is not None:
            raise RelopushError(f"--limit: the first rooms of a task-level split; {split} is of episode seeds")
        units = tuple(map(str, config.episode_seeds()))
    else:
        units = tuple(sc.name for sc in config.instances(limit))
    return Section(config.name, config.description, units)


def read_rows(table: Path) -> list[Row]:
    """The rows of an evaluation table.

    Raises:
        RelopushError: A missing or unreadable table.
    """
    try:
        with table.open(encoding="utf-8", newline="") as fh:
            return [dict(r) for r in csv.DictReader(fh)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RelopushError(f"{table}: cannot read the evaluation table: {exc}") from None


def agent_digest(found: Checkpoint) -> str:
    """The digest of the checkpoint's rows as ``relopush evaluate`` writes them (task level: its model part)."""
    if found.level == "low":
        return LowLevelAgent.parse(found.name).digest
    return Agent.parse(found.name).digest()


def _typed(row: Row, level: Level) -> dict[str, Any]:
    """A row's recorded columns: success as a flag, numbers as numbers (``None`` for an empty cell)."""
    out: dict[str, Any] = {}
    for column in RECORDED_COLUMNS[level]:
        text = row[column]
        out[column] = text == "1" if column == "success" else (float(text) if text else None)
    return out


def unit_outcome(row: Row, level: Level, unit_column: str) -> dict[str, Any]:
    """What is recorded of one unit: its name and the row's :data:`RECORDED_COLUMNS`."""
    return {"unit": row[unit_column], **_typed(row, level)}


def _number(value: float) -> float | None:
    return None if math.isnan(value) else value


def _run(run: RunSuccess) -> dict[str, Any]:
    return {"agent": run.run.agent, "seed": run.run.seed, "n": run.n, "solved": run.successes, "rate": run.rate,
            "wilson95": [run.interval.low, run.interval.high]}  # fmt: skip


def record_evaluation(
    name: str,
    evaluation_dir: str | Path,
    split: str,
    command: str,
    machine: str,
    reference: str | None = None,
    units: int = 10,
    limit: int | None = None,
) -> Checkpoint:
    """Record a shipped checkpoint's evaluation on a split in its ``checkpoint.json`` and ``README.md``.

    Args:
        name: The shipped checkpoint (its rows are the agent of that name).
        evaluation_dir: The folder of ``relopush evaluate`` (``low_level.csv`` or ``evaluation.csv``).
        split: The split the rows were made on (every unit must have a row of the checkpoint).
        command: The ``relopush evaluate`` command, as run.
        machine: The machine and its load during the evaluation.
        reference: The agent it is paired with (default: ``expert`` at the low level, ``boss`` at the task level).
        units: How many of the first units' outcomes to record (what the tests measure again).
        limit: Only the first ``limit`` rooms of each target of a task-level split (``relopush evaluate --limit``;
            ``None``: every room), recorded as such.

    Raises:
        RelopushError: Not a shipped checkpoint, a split of the other level, no table, a unit without a row of the
            checkpoint, rows made from other weights, or a reference without rows.
    """
    found = shipped_checkpoint(name)
    level = found.level
    if not command.startswith("relopush evaluate ") or not machine.strip():
        raise RelopushError("record the 'relopush evaluate ...' command as run, and the machine")
    if units < 1 or (limit is not None and limit < 1):
        raise RelopushError(f"units and limit: expected at least 1, got {units} and {limit}")
    section = split_section(split, level, limit)
    file, kind = TABLES[level]
    table = Path(evaluation_dir) / file
    rows = read_rows(table)
    mine = [r for r in rows if r["agent"] == name and r[kind.unit_column] in set(section.units)]
    digest = agent_digest(found)
    if any(not r["agent_digest"].startswith(digest) for r in mine):
        raise RelopushError(f"{table}: the rows of {name} were made from other weights than {found.folder}'s")
    solved_or_not = {r[kind.unit_column] for r in mine if r["success"]}
    missing = [u for u in section.units if u not in solved_or_not]
    if missing:
        raise RelopushError(
            f"{table}: {name} has no outcome on {len(missing)} of the {len(section.units)} "
            f"{kind.unit} of {split} (first {missing[0]}); run relopush evaluate on it"
        )
    ref = reference or REFERENCES[level]
    if not any(r["agent"] == ref and r[kind.unit_column] in solved_or_not for r in rows):
        raise RelopushError(f"{table}: no rows of the reference {ref} on {split}")
    stats = section_stats(rows, section, kind, [name, ref], ref)
    (run,) = [r for r in stats.runs if r.run.agent == name]
    (paired,) = [p for p in stats.paired if p.run.agent == name]
    by_unit = run.run.rows
    both_solved = {
        c.metric.column: {"checkpoint": _number(c.value), "reference": _number(c.reference),
                          "ratio": _number(c.ratio) if c.metric.ratio else None}
        for c in paired.comparisons
    }  # fmt: skip
    evaluation = {
        "command": " ".join(command.split()),
        "machine": " ".join(machine.split()),
        "split": split,
        "limit": limit,
        "level": level,
        "unit": kind.unit,
        "units": len(section.units),
        "success": {"solved": run.successes, "rate": run.rate, "wilson95": [run.interval.low, run.interval.high]},
        "means": {m.column: _number(m.of(list(by_unit.values()))) for m in kind.metrics},
        "paired": {
            "reference": ref,
            "both": paired.outcomes.both,
            "only_checkpoint": paired.outcomes.only_a,
            "only_reference": paired.outcomes.only_b,
            "neither": paired.outcomes.neither,
            "mcnemar_p": paired.outcomes.p,
            "both_solved": both_solved,
        },
        "runs": [_run(r) for r in stats.runs],
        "recorded": [unit_outcome(by_unit[u], level, kind.unit_column) for u in section.units[:units]],
    }
    write_record(found.folder, {**found.meta, "evaluation": evaluation})
    return read_checkpoint(found.folder)


def remeasure(found: Checkpoint, count: int | None = None) -> list[dict[str, Any]]:
    """The outcomes of a shipped checkpoint on its recorded units, measured now as ``relopush evaluate`` does.

    Args:
        found: The checkpoint (shipped: it runs as the agent of its name), its evaluation recorded.
        count: How many of the recorded units to measure, the first ones (``None``: all of them).

    Raises:
        RelopushError: No recorded evaluation.
    """
    evaluation = found.evaluation
    if evaluation is None:
        raise RelopushError(f"{found.folder}: no recorded evaluation (relopush checkpoint record)")
    units = [u["unit"] for u in evaluation["recorded"][:count]]
    if found.level == "low":
        agent = LowLevelAgent.parse(found.name)
        rows = [evaluate_low_level(LowLevelJob(agent, int(u))) for u in units]
        return [unit_outcome(r, "low", LOW_LEVEL_REPORT.unit_column) for r in rows]
    task_agent = Agent.parse(found.name)
    inputs = agent_inputs(task_agent, False, "")
    # The recorded units are the split's first rooms: the first of each target hold them.
    rooms = {sc.name: sc for sc in load_split(evaluation["split"]).instances(len(units))}
    rows = [evaluate_job(EvalJob(rooms[u], task_agent, False, None, None, inputs)) for u in units]
    return [unit_outcome(r, "task", TASK_REPORT.unit_column) for r in rows]
