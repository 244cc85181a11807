"""Helpers shared by the tests (tests/ is on pytest's pythonpath)."""

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from planner.config import PtGraphConfig
from planner.plans import Plan
from planner.registry import resolve_planner
from planner.validate import validate_plan
from relopush_env.scenario import Scenario, load_scenario

DATA = Path(__file__).resolve().parent / "data"

#: Two boxes in one line of the legacy format of the published benchmarks (relopush_env/data/benchmarks/README.md).
LEGACY_LINE = (
    "mo:b1,1.0,2.0,0.1,4;b2,2.5,3.0,1.02e-06,4!robot:0.5,0.4,0!goal:d1,3.0,1.0,0.5,4;d2,0.6,4.6,0,4!assign:b1,d2;b2,d1"
)


def data_scenario(name: str) -> Scenario:
    """A tiny hand-made scenario of tests/data."""
    return load_scenario(DATA / f"{name}.json")


def twin_scenarios(folder: Path, first: str = "straight#0") -> list[str]:
    """Two files of the straight push named ``first`` and ``straight_0``: one file name if ``#`` became ``_``."""
    data = json.loads((DATA / "straight_push.json").read_text())
    paths = []
    for i, name in enumerate((first, "straight_0")):
        path = folder / f"twin{i}.json"
        path.write_text(json.dumps({**data, "name": name}))
        paths.append(str(path))
    return paths


def assert_valid(scenario: Scenario, plan: Plan) -> None:
    """Every plan of every planner test goes through the independent validator first."""
    report = validate_plan(scenario, plan)
    assert report.ok, report.details()


def twenty_box_scenario() -> Scenario:
    """A generated 20-box instance (more than the environment's default 16 slots) that plans in a second or two.

    The generator draws 20 boxes and goals in a 9 x 9 m room; all but b1 and b2 then get their start pose as their
    goal (already delivered), so the planner has two boxes to deliver among 18 obstacles.
    """

    import numpy as np

    from relopush_env.scenario import GeneratorConfig, Goal, generate_scenario

    config = GeneratorConfig(n_boxes=20, workspace=(0.0, 0.0, 9.0, 9.0), clearance=0.6)
    sc = generate_scenario(np.random.default_rng(1), config, name="twenty")
    goals = tuple(g if i < 2 else Goal(g.object, sc.objects[i].pose) for i, g in enumerate(sc.goals))
    return replace(sc, goals=goals).require_valid()


def one_box_data() -> dict[str, Any]:
    """The mapping of tests/data/one_box.json, to change before writing it back."""
    data: dict[str, Any] = json.loads((DATA / "one_box.json").read_text())
    return data


def write_scenario(tmp_path: Path, data: Any, name: str = "s.json") -> Path:
    """Write scenario data (a mapping as JSON, or text as it is) to ``tmp_path / name``."""
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


def one_line(exc_info: pytest.ExceptionInfo[BaseException]) -> str:
    """The message of a raised error, which must be a single line."""
    text = str(exc_info.value)
    assert "\n" not in text
    return text


def plain_boss(**changes: Any) -> PtGraphConfig:
    """boss in the plain cost order: no goal-conflict charge (which a scorer's order cannot take)."""
    return replace(resolve_planner("boss"), goal_conflict_m=0.0, **changes)  # type: ignore[arg-type]
