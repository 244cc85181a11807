"""The planner as an expert in physics (docs/design.md 6.5): plan execution, path tracking, reports, recordings.

:mod:`~agents.control.expert` executes a plan in ``relopush/Push-v0`` with normalised actions (``execute_plan``,
``ExpertPolicy``); :mod:`~agents.control.execution` is its engine, :mod:`~agents.control.tracking` the path
tracker, :mod:`~agents.control.reports` what an execution reports and :mod:`~agents.control.recording` its
animations. Nothing here imports the learning or evaluation code of :mod:`agents`.
"""
