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
