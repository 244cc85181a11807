"""The evaluation protocol's statistics of one report section, for either level (docs/design.md 6d).

A *section* is what a report covers at once: a split (or a suite target) and its rooms or episodes, the *units*.
A *run* is one agent with one seed (a deterministic agent has one run, with no seed) and its rows on the units.
Per section, :func:`section_stats` gives

* every run's successes out of its units, with the Wilson 95 % score interval (:class:`RunSuccess`);
* *entries*: each agent that is in no group and each group of agents (several trainings of one method), with the
  mean, the sample standard deviation, the least and the largest success rate over their runs (:class:`Entry`);
* the paired comparison of every other run with the *reference* run on the units both ran: both solved, only the
  run, only the reference, neither, the exact McNemar p, and the level's metrics over the units both solved with
  their ratio to the reference (:class:`PairedRun`).

:func:`protocol_markdown` writes the tables, :func:`chart_sections` the data of the picture and
:func:`write_protocol_report` both files; a :class:`ReportKind` says what a level calls its units and compares.
The rows are those of ``evaluation.csv`` (unit column ``instance``) or ``low_level.csv`` (unit column
``episode_seed``), text as read.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from agents.evaluation.stats import (
    Interval,
    PairedOutcomes,
    Row,
    Spread,
    count,
    floats,
    fmt,
    mean,
    median,
    paired_outcomes,
    spread,
    wilson_interval,
)
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text
from relopush_env.render.charts import SuccessBar


@dataclass(frozen=True)
class Section:
    """What one report section covers.

    Attributes:
        name: The split's name, or the suite target.
        description: A sentence on what it holds.
        units: Its rooms (instance names) or episodes (seeds as text), in order.
    """

    name: str
    description: str
    units: tuple[str, ...]


@dataclass(frozen=True)
class Metric:
    """A column compared over the units both the run and the reference solved.

    Attributes:
        column: The row column.
        label: The table heading (``push [m]``).
        statistic: ``mean`` or ``median`` over those units.
        digits: Decimals in the table.
        ratio: Whether the ratio to the reference is given (not for returns, whose sign varies).
    """

    column: str
    label: str
    statistic: Literal["mean", "median"]
    digits: int
    ratio: bool = True

    def of(self, rows: Sequence[Row]) -> float:
        """The statistic of the column over ``rows`` (NaN for none)."""
        values = floats(rows, self.column)
        return mean(values) if self.statistic == "mean" else median(values)


@dataclass(frozen=True)
class ReportKind:
    """The report of one level: what it calls its units, what it compares, its texts and files.

    Attributes:
        stem: The files' stem (``report`` writes ``report.md`` and ``report.png``).
        title: The title of the markdown.
        unit: The units, plural (``rooms``, ``episodes``).
        unit_column: The row column naming the unit.
        metrics: The metrics of the paired comparison.
        intro: Lines under the title.
        notes: Lines at the end.
    """

    stem: str
    title: str
    unit: str
    unit_column: str
    metrics: tuple[Metric, ...]
    intro: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Run:
    """One agent with one seed and its rows on a section's units.

    Attributes:
        agent: The agent's name.
        seed: Its seed (empty for a deterministic agent).
        rows: Its rows by unit.
    """

    agent: str
    seed: str
    rows: Mapping[str, Row]

    def successes(self) -> dict[str, bool]:
        """Success by unit (a row whose task failed counts as not solved)."""
        return {u: r["success"] == "1" for u, r in self.rows.items()}


@dataclass(frozen=True)
class RunSuccess:
    """A run's success on a section.

    Attributes:
        run: The run.
        n: Units it ran on.
        successes: Units it solved.
        interval: The Wilson 95 % score interval of its success rate.
        executed: Units executed in physics (``--physics``).
        executed_successes: Executions that left every box at its goal.
    """

    run: Run
    n: int
    successes: int
    interval: Interval
    executed: int
    executed_successes: int

    @property
    def rate(self) -> float:
        """Success rate (NaN for no units)."""
        return self.successes / self.n if self.n else math.nan


@dataclass(frozen=True)
class Entry:
    """An agent or a group of agents over its runs (its seeds, or its members' runs).

    Attributes:
        label: The agent's name or the group's label.
        members: The agents (the agent itself, or the group's members).
        runs: Their runs' successes.
        spread: The spread of the runs' success rates.
    """

    label: str
    members: tuple[str, ...]
    runs: tuple[RunSuccess, ...]
    spread: Spread


@dataclass(frozen=True)
class Comparison:
    """A metric of a run and of the reference over the units both solved.

    Attributes:
        metric: The metric.
        value: The run's.
        reference: The reference's.
    """

    metric: Metric
    value: float
    reference: float

    @property
    def ratio(self) -> float:
        """The run's value over the reference's (NaN when either is missing or the reference's is 0)."""
        if math.isnan(self.value) or math.isnan(self.reference) or self.reference == 0.0:
            return math.nan
        return self.value / self.reference


@dataclass(frozen=True)
class PairedRun:
    """A run against the reference on the units both ran.

    Attributes:
        run: The run.
        outcomes: Both solved, only the run, only the reference, neither (McNemar's table).
        comparisons: The level's metrics over the units both solved.
    """

    run: Run
    outcomes: PairedOutcomes
    comparisons: tuple[Comparison, ...]


@dataclass(frozen=True)
class SectionStats:
    """The statistics of one section.

    Attributes:
        section: The section.
        runs: Every run's success, agents in order, seeds ascending.
        entries: Agents in no group, then the groups.
        reference: The reference's name, or ``None`` (no paired comparison).
        paired: Every other run against the reference.
    """

    section: Section
    runs: tuple[RunSuccess, ...]
    entries: tuple[Entry, ...]
    reference: str | None
    paired: tuple[PairedRun, ...]


def section_runs(rows: Sequence[Row], section: Section, unit_column: str, agents: Sequence[str]) -> list[Run]:
    """The runs on the section's units: the ``agents`` in that order, then the others in order of appearance.

    A row without an outcome (its task failed; a rerun makes it again) is left out.
    """
    units = set(section.units)
    found: dict[tuple[str, str], dict[str, Row]] = {}
    for r in rows:
        if r[unit_column] in units and r["success"]:
            found.setdefault((r["agent"], r["seed"]), {})[r[unit_column]] = r
    order = list(dict.fromkeys([*agents, *(agent for agent, _ in found)]))
    keys = sorted(found, key=lambda k: (order.index(k[0]), int(k[1]) if k[1] else -1))
    return [Run(agent, seed, found[(agent, seed)]) for agent, seed in keys]


def run_success(run: Run) -> RunSuccess:
    """A run's successes with their Wilson 95 % interval."""
    n, solved = len(run.rows), sum(run.successes().values())
    rows = list(run.rows.values())
    return RunSuccess(run, n, solved, wilson_interval(solved, n), count(rows, "executed"),
                      count(rows, "executed_success"))  # fmt: skip


def paired_run(run: Run, reference: Run, metrics: Sequence[Metric]) -> PairedRun:
    """A run against the reference: McNemar's table, and the metrics over the units both solved."""
    mine, theirs = run.successes(), reference.successes()
    both = [u for u in mine if mine[u] and theirs.get(u, False)]
    comparisons = tuple(
        Comparison(m, m.of([run.rows[u] for u in both]), m.of([reference.rows[u] for u in both])) for m in metrics
    )
    return PairedRun(run, paired_outcomes(mine, theirs), comparisons)


def _entries(runs: Sequence[RunSuccess], groups: Mapping[str, Sequence[str]]) -> tuple[Entry, ...]:
    grouped = {a for members in groups.values() for a in members}
    by_agent: dict[str, list[RunSuccess]] = {}
    for r in runs:
        by_agent.setdefault(r.run.agent, []).append(r)
    out: list[tuple[str, tuple[str, ...], list[RunSuccess]]] = [
        (agent, (agent,), rs) for agent, rs in by_agent.items() if agent not in grouped
    ]
    for label, members in groups.items():
        rs = [r for a in members for r in by_agent.get(a, [])]
        if rs:
            out.append((label, tuple(members), rs))
    return tuple(Entry(label, members, tuple(rs), spread([r.rate for r in rs])) for label, members, rs in out)


def section_stats(
    rows: Sequence[Row],
    section: Section,
    kind: ReportKind,
    agents: Sequence[str] = (),
    reference: str | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
) -> SectionStats:
    """The statistics of one section (module docstring).

    Args:
        rows: Rows of the table (those on other units are left out).
        section: The section.
        kind: The level's report (its unit column and metrics).
        agents: The agents in the order of the report (others follow in order of appearance).
        reference: The reference agent (no paired comparison when it has no rows on the section).
        groups: Group labels and their member agents.

    Raises:
        RelopushError: The reference has several runs (a stochastic agent has one per seed).
    """
    runs = section_runs(rows, section, kind.unit_column, agents)
    successes = tuple(run_success(r) for r in runs)
    mine = [r for r in runs if r.agent == reference]
    if len(mine) > 1 or (mine and mine[0].seed):
        raise RelopushError(f"--reference {reference}: a stochastic agent (one run per seed) cannot be the "
                            "reference; choose a deterministic one")  # fmt: skip
    paired = tuple(paired_run(r, mine[0], kind.metrics) for r in runs if mine and r.agent != reference)
    return SectionStats(section, successes, _entries(successes, groups or {}), reference if mine else None, paired)


# ------------------------------------------------------------------------------------------------------ markdown


def percent(value: float) -> str:
    """A rate as a percentage cell (``-`` for NaN)."""
    return "-" if math.isnan(value) else f"{100 * value:.1f} %"


def interval_cell(interval: Interval) -> str:
    """A Wilson interval as ``[low, high] %``."""
    if math.isnan(interval.low):
        return "-"
    return f"[{100 * interval.low:.1f}, {100 * interval.high:.1f}] %"


def small_cell(value: float, decimals: int = 3) -> str:
    """A p value, a ratio or a time: ``decimals`` decimals, two significant digits when that would show 0."""
    if math.isnan(value):
        return "-"
    return f"{value:.{decimals}f}" if value == 0.0 or abs(value) >= 10.0**-decimals else f"{value:.1e}"


def _success_table(stats: SectionStats, unit: str) -> list[str]:
    physics = any(r.executed for r in stats.runs)
    head = f"| agent | seed | {unit} | solved | success | Wilson 95 % |" + (" executed ok |" if physics else "")
    lines = [head, "|---|---:|---:|---:|---:|---|" + ("---:|" if physics else "")]
    for r in stats.runs:
        line = (f"| {r.run.agent} | {r.run.seed or '-'} | {r.n} | {r.successes} | {percent(r.rate)} | "
                f"{interval_cell(r.interval)} |")  # fmt: skip
        lines.append(line + (f" {r.executed_successes}/{r.executed} |" if physics else ""))
    return lines


def _spread_table(stats: SectionStats) -> list[str]:
    several = [e for e in stats.entries if len(e.runs) > 1 or e.members != (e.label,)]
    if not several:
        return []
    lines = [
        "Over seeds and trainings (success rate of each run: mean, sample standard deviation, least, largest):",
        "",
        "| agent | runs | mean | std | min | max |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for e in several:
        label = e.label if e.members == (e.label,) else f"{e.label} ({', '.join(e.members)})"
        s = e.spread
        lines.append(f"| {label} | {s.n} | {percent(s.mean)} | {fmt(s.std, 1, 100.0)} | {percent(s.low)} | "
                     f"{percent(s.high)} |")  # fmt: skip
    return [*lines, ""]


def _paired_tables(stats: SectionStats, kind: ReportKind) -> list[str]:
    ref, unit = stats.reference, kind.unit
    if ref is None or not stats.paired:
        return ["No paired comparison: the reference agent has no rows here (--reference names one).", ""]
    lines = [
        f"Paired with the reference {ref} on the {unit} both ran (exact McNemar p of the discordant {unit}):",
        "",
        f"| agent | seed | {unit} | both solved | only agent | only {ref} | neither | McNemar p |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for p in stats.paired:
        o = p.outcomes
        lines.append(f"| {p.run.agent} | {p.run.seed or '-'} | {o.n} | {o.both} | {o.only_a} | {o.only_b} | "
                     f"{o.neither} | {small_cell(o.p)} |")  # fmt: skip
    head = f"| agent | seed | {unit} |"
    sep = "|---|---:|---:|"
    for m in kind.metrics:
        head += f" {m.label} | {ref} |" + (" ratio |" if m.ratio else "")
        sep += "---:|---:|" + ("---:|" if m.ratio else "")
    lines += ["", f"Over the {unit} both the agent and {ref} solved:", "", head, sep]
    for p in stats.paired:
        line = f"| {p.run.agent} | {p.run.seed or '-'} | {p.outcomes.both} |"
        for c in p.comparisons:
            d = c.metric.digits
            line += f" {small_cell(c.value, d)} | {small_cell(c.reference, d)} |"
            line += f" {small_cell(c.ratio)} |" if c.metric.ratio else ""
        lines.append(line)
    return [*lines, ""]


def protocol_markdown(kind: ReportKind, sections: Sequence[SectionStats]) -> str:
    """A report: the title and introduction, then per section its success, spread and paired tables, then notes."""
    lines = [f"# {kind.title}", "", *kind.intro, ""]
    for stats in sections:
        s = stats.section
        lines += [f"## {s.name}", "", f"{len(s.units)} {kind.unit}: {s.description}", ""]
        lines += [*_success_table(stats, kind.unit), ""]
        lines += _spread_table(stats)
        lines += _paired_tables(stats, kind)
    lines += [*kind.notes, ""] if kind.notes else []
    return "\n".join(lines)


def chart_sections(sections: Sequence[SectionStats]) -> list[tuple[str, list[SuccessBar]]]:
    """The picture's data: per section, a bar per entry (its mean success) with each run's rate and interval."""

    def bar(entry: Entry) -> SuccessBar:
        runs = tuple((r.rate, r.interval.low, r.interval.high) for r in entry.runs)
        return SuccessBar(entry.label, entry.spread.mean, runs)

    return [(stats.section.name, [bar(e) for e in stats.entries]) for stats in sections]


def write_protocol_report(out_dir: Path, kind: ReportKind, sections: Sequence[SectionStats]) -> None:
    """Write ``<stem>.md`` (:func:`protocol_markdown`) and ``<stem>.png`` of the sections, atomically."""
    from relopush_env.render import save_success_picture

    atomic_write_text(out_dir / f"{kind.stem}.md", protocol_markdown(kind, sections))
    save_success_picture(chart_sections(sections), out_dir / f"{kind.stem}.png")
