"""Planners and policies compared on the same instances or episodes (``relopush evaluate``; docs/design.md 6b).

:mod:`~agents.evaluation.task_level` evaluates planners and task-level policies (``relopush/Rearrange-v0``) on
instance suites, one row per (instance, agent), and :mod:`~agents.evaluation.report` aggregates those rows per
family into ``report.md`` and ``report.png``; :mod:`~agents.evaluation.low_level` compares low-level policies on
the same ``relopush/PushOne-v0`` episodes. :mod:`~agents.evaluation.stats` holds the per-group statistics of
result rows that these reports and the planner benchmarks share. Evaluation may import the control and learning
code of :mod:`agents`; they never import it.
"""
