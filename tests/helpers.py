"""Helpers shared by the tests (tests/ is on pytest's pythonpath)."""

from pathlib import Path

from planner.plans import Plan
from planner.validate import validate_plan
from relopush_env.scenario import Scenario, load_scenario

DATA = Path(__file__).resolve().parent / "data"


def data_scenario(name: str) -> Scenario:
    """A tiny hand-made scenario of tests/data."""
    return load_scenario(DATA / f"{name}.json")


def assert_valid(scenario: Scenario, plan: Plan) -> None:
    """Every plan of every planner test goes through the independent validator first."""
    report = validate_plan(scenario, plan)
    assert report.ok, report.details()


def twenty_box_scenario() -> Scenario:
    """A generated 20-box instance (more than the environment's default 16 slots) that plans in a second or two.

    The generator draws 20 boxes and goals in a 9 x 9 m room; all but b1 and b2 then get their start pose as their
    goal (already delivered), so the planner has two boxes to deliver among 18 obstacles.
    """
    from dataclasses import replace

    import numpy as np

    from relopush_env.scenario import GeneratorConfig, Goal, generate_scenario

    config = GeneratorConfig(n_boxes=20, workspace=(0.0, 0.0, 9.0, 9.0), clearance=0.6)
    sc = generate_scenario(np.random.default_rng(1), config, name="twenty")
    goals = tuple(g if i < 2 else Goal(g.object, sc.objects[i].pose) for i, g in enumerate(sc.goals))
    return replace(sc, goals=goals).require_valid()
