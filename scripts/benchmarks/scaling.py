"""``relopush scaling``: how the planners scale with the number of boxes, from benchmark folders.

The rows of one or more ``relopush bench`` folders (``DIR/results.csv``) are grouped by planner and by the number of
boxes of their instance (read from the instance itself, so families of mixed sizes split by size). Per group:
successes with their Wilson 95 % interval, the median planning time of the solved instances and, for witnessed
instances (docs/design.md 3.7), the median ratio of the plan's pushing length to the witness's. Written as
``OUT/scaling.md``, ``OUT/scaling.csv`` and ``OUT/scaling.png`` (docs/guide/benchmarks.rst).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.evaluation.stats import fmt, median, wilson_interval
from relopush_env.errors import RelopushError
from relopush_env.families import witness_of
from relopush_env.files import atomic_write_text, check_output_file, prepare_dir
from relopush_env.scenario import load_scenario
from scripts.benchmarks.planners import read_results
from scripts.tables import Row

#: Columns of ``scaling.csv``, one row per planner and box count.
CSV_HEADER = ("planner", "n_boxes", "instances", "solved", "rate", "low", "high", "median_time_s",
              "witnessed", "median_push_ratio")  # fmt: skip


@dataclass(frozen=True)
class ScalingPoint:
    """One planner at one box count.

    Attributes:
        planner: Planner name.
        n_boxes: Boxes of the instances.
        instances: Instances run.
        solved: Instances solved.
        low: Lower end of the Wilson 95 % interval of the success rate.
        high: Its upper end.
        median_time_s: Median planning time of the solved instances, seconds (NaN for none).
        witnessed: Solved instances that have a witness plan.
        median_push_ratio: Median of (pushing length / the witness's pushing length) over them (NaN for none).
    """

    planner: str
    n_boxes: int
    instances: int
    solved: int
    low: float
    high: float
    median_time_s: float
    witnessed: int
    median_push_ratio: float

    @property
    def rate(self) -> float:
        """The success rate, in [0, 1]."""
        return self.solved / self.instances


@dataclass(frozen=True)
class InstanceFacts:
    """What the curve needs of an instance.

    Attributes:
        n_boxes: Its boxes.
        witness_push_m: The pushing length of its witness plan, m (None: no witness).
    """

    n_boxes: int
    witness_push_m: float | None


def scaling_points(rows: Sequence[Row], facts_of: Callable[[str], InstanceFacts]) -> list[ScalingPoint]:
    """Group bench rows by planner and box count, planners in order of first appearance, box counts ascending.

    Args:
        rows: Rows of ``results.csv`` files (an instance and planner may appear once).
        facts_of: The facts of an instance name.

    Raises:
        RelopushError: An instance and planner that appear twice (two folders ran the same job).
    """
    seen: set[tuple[str, str]] = set()
    # Each planner's row of an instance needs the same facts; loading a scenario and its witness is the costly part.
    known: dict[str, InstanceFacts] = {}
    cells: dict[tuple[str, int], list[tuple[Row, InstanceFacts]]] = {}
    for r in rows:
        key = (r["instance"], r["planner"])
        if key in seen:
            raise RelopushError(f"{key[0]} / {key[1]} appears in two result rows; give each job's folder once")
        seen.add(key)
        if r["instance"] not in known:
            known[r["instance"]] = facts_of(r["instance"])
        facts = known[r["instance"]]
        cells.setdefault((r["planner"], facts.n_boxes), []).append((r, facts))
    planners = list(dict.fromkeys(p for p, _ in cells))
    points = []
    for planner in planners:
        for n_boxes in sorted(n for p, n in cells if p == planner):
            group = cells[(planner, n_boxes)]
            ok = [(r, f) for r, f in group if r["success"] == "1"]
            ratios = [float(r["push_length_m"]) / f.witness_push_m for r, f in ok if f.witness_push_m]
            ci = wilson_interval(len(ok), len(group))
            points.append(ScalingPoint(planner, n_boxes, len(group), len(ok), ci.low, ci.high,
                                       median([float(r["planning_time_s"]) for r, _ in ok]), len(ratios),
                                       median(ratios)))  # fmt: skip
    return points


def scaling_markdown(points: Sequence[ScalingPoint], sources: Sequence[str]) -> str:
    """``scaling.md``: one table, a row per planner and box count."""
    lines = [
        "# Scaling with the number of boxes",
        "",
        "From " + ", ".join(f"`{s}`" for s in sources) + ".",
        "",
        "| planner | boxes | solved | rate [Wilson 95 %] | median time of the solved [s] | push / witness (solved) |",
        "|---|---:|---:|---|---:|---|",
    ]
    for p in points:
        ratio = f"{fmt(p.median_push_ratio, 3)} ({p.witnessed})" if p.witnessed else "-"
        rate = f"{fmt(p.rate, 0, 100)} % [{fmt(p.low, 0, 100)}, {fmt(p.high, 0, 100)}]"
        lines.append(f"| {p.planner} | {p.n_boxes} | {p.solved}/{p.instances} | {rate} | {fmt(p.median_time_s, 1)} "
                     f"| {ratio} |")  # fmt: skip
    lines += ["", "Push / witness: the median ratio of the plan's pushing length to the witness plan's, over the "
              "solved instances that have a witness (their count in brackets).", ""]  # fmt: skip
    return "\n".join(lines)


def scaling_csv(points: Sequence[ScalingPoint]) -> str:
    """``scaling.csv``: the points, one row each."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for p in points:
        w.writerow([p.planner, p.n_boxes, p.instances, p.solved, f"{p.rate:.4f}", f"{p.low:.4f}", f"{p.high:.4f}",
                    f"{p.median_time_s:.3f}", p.witnessed, f"{p.median_push_ratio:.4f}"])  # fmt: skip
    return buf.getvalue()


@dataclass(frozen=True)
class ScalingOutcome:
    """What :func:`run_scaling` wrote.

    Attributes:
        points: The points.
        files: The files written (``scaling.md``, ``scaling.csv``, ``scaling.png``).
    """

    points: tuple[ScalingPoint, ...]
    files: tuple[Path, ...]


def instance_facts(name: str) -> InstanceFacts:
    """The facts of a named instance (``dense-20#3``, ``boss-13#7``, ``gen-eval-8#0``)."""
    from planner.witness import witness_push_length

    scenario = load_scenario(name)
    witness = witness_of(scenario)
    return InstanceFacts(len(scenario.objects), None if witness is None else witness_push_length(witness))


def run_scaling(folders: Sequence[str | Path], out: str | Path,
                facts_of: Callable[[str], InstanceFacts] = instance_facts) -> ScalingOutcome:  # fmt: skip
    """Read the bench folders, write ``scaling.md``, ``scaling.csv`` and ``scaling.png`` into ``out``.

    Every output is checked before any instance is read, and written atomically.

    Raises:
        RelopushError: A folder without ``results.csv``, a bad row, an instance that does not load, an unwritable
            output.
    """
    from relopush_env.render import ScalingMark, save_scaling_picture

    out_dir = prepare_dir(out)
    files = tuple(out_dir / name for name in ("scaling.md", "scaling.csv", "scaling.png"))
    for f in files:
        check_output_file(f)
    rows: list[Row] = []
    for folder in folders:
        results = Path(folder) / "results.csv"
        if not results.is_file():
            raise RelopushError(f"{folder}: no results.csv (a relopush bench folder)")
        rows += read_results(results)
    if not rows:
        raise RelopushError(f"no result rows in {', '.join(str(f) for f in folders)}")
    points = scaling_points(rows, facts_of)
    atomic_write_text(files[0], scaling_markdown(points, [str(f) for f in folders]))
    atomic_write_text(files[1], scaling_csv(points))
    curves: dict[str, list[ScalingMark]] = {}
    for p in points:
        mark = ScalingMark(p.n_boxes, p.rate, p.low, p.high, p.median_time_s, p.median_push_ratio)
        curves.setdefault(p.planner, []).append(mark)
    save_scaling_picture(curves, files[2])
    return ScalingOutcome(tuple(points), files)
