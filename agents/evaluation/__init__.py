"""Planners and policies compared on the same rooms or episodes (``relopush evaluate``; docs/design.md 6b, 6d).

:mod:`~agents.evaluation.splits` names what the protocol evaluates on (rooms per task-level split, episode seeds
per low-level split); :mod:`~agents.evaluation.task_level` evaluates planners and task-level policies
(``relopush/Rearrange-v0``) on rooms, one row per (room, agent, seed), and :mod:`~agents.evaluation.low_level`
low-level policies on the same ``relopush/PushOne-v0`` episodes; :mod:`~agents.evaluation.protocol` turns either
level's rows into the report of a split (successes with intervals, spreads over seeds, the paired comparison with a
reference), in the words of :mod:`~agents.evaluation.report` (task level) or of the low level. The statistics live
in :mod:`~agents.evaluation.stats`, beside the per-group statistics of result rows the planner benchmarks share.
Evaluation may import the control and learning code of :mod:`agents`; they never import it.
"""
