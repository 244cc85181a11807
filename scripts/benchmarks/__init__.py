"""Benchmark harnesses (the top layer: nothing in the library imports them).

Planners over instance families (:mod:`~scripts.benchmarks.planners`), kept plans executed in physics
(:mod:`~scripts.benchmarks.execution`), and micro-benchmarks of the Dubins core (:mod:`~scripts.benchmarks.dubins`),
the transit planner (:mod:`~scripts.benchmarks.transit`) and the environments (:mod:`~scripts.benchmarks.env`), with
the machine line of their reports (:mod:`~scripts.benchmarks.machine`). Their tables resume through
:mod:`scripts.tables`.
"""
