"""The report of a task-level evaluation (``relopush evaluate``): ``report.md`` and ``report.png`` (docs/design.md 6d).

The rows of ``evaluation.csv`` (:mod:`agents.evaluation.task_level`) are reported per section (a split, or a suite
target) by the protocol's statistics (:mod:`agents.evaluation.protocol`): per run (an agent, or one seed of a
stochastic agent) its rooms solved with the Wilson 95 % interval, the spread over seeds and over the trainings of a
group, and the paired comparison with the reference agent on the same rooms: McNemar's table and exact p, and the
pushing length, the total length and the median decision time over the rooms both solved. ``report.png`` draws the
success of every agent or group with each run's interval.
"""

from __future__ import annotations

from agents.evaluation.protocol import Metric, ReportKind

#: The task level's report: rooms, and the lengths and time compared over the rooms both solved.
TASK_REPORT = ReportKind(
    stem="report",
    title="Evaluation: planners and task-level policies",
    unit="rooms",
    unit_column="instance",
    metrics=(
        Metric("push_length_m", "push [m]", "mean", 2),
        Metric("total_length_m", "total [m]", "mean", 2),
        Metric("decision_time_s", "median time [s]", "median", 3),
    ),
    intro=(
        "One row of evaluation.csv per room, agent and seed. A run is an agent (a deterministic one runs once) or",
        "one seed of a stochastic agent. Success: the rooms a run solved, with the Wilson 95 % score interval of",
        "its rate (per run, never pooled over seeds: the seeds of one room are not independent trials). Paired:",
        "each run against the reference on the rooms both ran; lengths and times over the rooms both solved.",
    ),
    notes=(
        "Time: the planning time of a planner, the time a task-level policy took to choose (learned, random) or",
        "the planner took to make its choices (planner-choice, conflict-choice). Lengths: means over the rooms",
        "both solved; ratio: the agent's over the reference's. std: sample standard deviation of the runs'",
        "success rates, in points.",
    ),
)
