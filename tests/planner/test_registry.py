"""The planner registry: algorithms by name or module path, typed configurations, one budget for every planner."""

import math
from pathlib import Path

import pytest
from helpers import assert_valid, data_scenario

from planner.config import PtGraphConfig
from planner.registry import (
    BUILTIN_ALGORITHMS,
    Budget,
    BudgetExceededError,
    find_algorithm,
    load_planner_config,
    make_planner,
    plan,
    planner_names,
)
from relopush_env.errors import ConfigError

DESIGN = Path(__file__).resolve().parents[2] / "docs" / "design.md"


def _design_example(language: str, after: str) -> str:
    """The first fenced ``language`` block after the line ``after`` in docs/design.md (its example as written)."""
    text = DESIGN.read_text(encoding="utf-8")
    start = text.index(f"```{language}\n", text.index(after)) + len(language) + 4
    return text[start : text.index("```", start)]


@pytest.fixture
def example(tmp_path, monkeypatch):
    """The planner of one's own of docs/design.md 5.8: its module and its YAML file, as the document shows them."""
    (tmp_path / "my_planner.py").write_text(_design_example("python", "**A planner of your own**"))
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "nothing.yaml"
    path.write_text(_design_example("yaml", "**A planner of your own**"))
    return path


def test_every_builtin_algorithm_resolves_to_its_module():
    for name, module in BUILTIN_ALGORITHMS.items():
        algorithm = find_algorithm(name)
        assert algorithm.name == name
        assert algorithm.config.__module__.startswith("planner.")
        assert algorithm.make.__module__ == module


def test_a_planner_of_ones_own_is_a_module_and_a_yaml_file(example):
    sc = data_scenario("straight_push")
    config = load_planner_config(example)
    assert (type(config).__name__, config.give_up_after, config.time_limit_s) == ("NothingConfig", 5, 10.0)
    result = plan(sc, example)
    assert (result.success, result.planner, result.reason) == (False, "nothing", "this planner delivers nothing")
    assert result.metrics.n_expanded == 5
    assert_valid(sc, result)


def test_the_shared_skeleton_turns_a_spent_budget_into_a_failed_plan(example):
    sc = data_scenario("straight_push")
    result = make_planner(load_planner_config(example, give_up_after=10**12)).plan(sc, Budget(0.01))
    assert (result.success, result.reason) == (False, "time limit of 0.01 s reached")
    assert result.planning_time_s >= 0.01
    assert_valid(sc, result)


def test_an_invalid_scenario_is_refused_by_the_skeleton(example):
    from dataclasses import replace

    from relopush_env.geometry import Pose

    sc = data_scenario("straight_push")
    outside = replace(sc, objects=(replace(sc.objects[0], pose=Pose(-5.0, -5.0, 0.0)), *sc.objects[1:]))
    result = plan(outside, example)
    assert not result.success
    assert result.reason.startswith("invalid scenario: ")
    assert result.metrics.n_expanded == 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name: x\n", r"missing key 'algorithm' \(one of pt-graph, plrs, mp-only, or a module path\)"),
        ("name: x\nalgorithm: astar\n", r"key 'algorithm': unknown algorithm 'astar' \(shipped algorithms: pt-graph"),
        ("name: x\nalgorithm: json\n", r"key 'algorithm': module 'json' defines no ALGORITHM named 'json'"),
        ("name: x\nalgorithm: 3\n", r"key 'algorithm': expected an algorithm name .* got 3"),
        ("name: x\nalgorithm: mp-only\nsearch: dfs\n", r"unknown key 'search' for MPOnlyConfig"),
        ("name: x\nalgorithm: plrs\nlazy: learned\n", r"unknown key 'lazy' for PlrsPushConfig"),
    ],
)
def test_bad_planner_files_are_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_planner_config(path)
    assert str(info.value).startswith(str(path))


def test_options_an_algorithm_does_not_take_are_refused():
    with pytest.raises(ConfigError, match=r"planner 'mp-only' \(algorithm: mp-only\) takes no scorer"):
        make_planner("mp-only", scorer=object())
    # None means "not given".
    assert make_planner("mp-only", scorer=None, trace=None).config.name == "mp-only"
    pt = make_planner("boss", trace=lambda record: None)
    assert isinstance(pt.config, PtGraphConfig)


@pytest.mark.parametrize("name", ["boss", "relopush", "mp-only", "plrs-push"])
def test_an_instance_certified_unsolvable_is_refused_before_any_search(name):
    sc = data_scenario("unsolvable_goal_corner")  # its goal leaves the robot no contact pose (docs/design.md 3.8)
    result = plan(sc, name)
    assert (result.success, result.failure) == (False, "unsolvable")
    assert result.reason.startswith("unsolvable instance: b1 cannot end a push at its goal")
    assert result.metrics.n_expanded == 0
    assert_valid(sc, result)


def test_every_shipped_planner_makes_a_planner_with_its_name_and_budget():
    for name in planner_names():
        planner = make_planner(name, 7.5, scorer=object() if name == "boss-learned" else None)
        assert (planner.config.name, planner.config.time_limit_s) == (name, 7.5)


def test_budget():
    budget = Budget(3600.0)
    budget.check()
    assert 0.0 <= budget.elapsed() < 3600.0
    spent = Budget(1e-9)
    while spent.elapsed() <= 1e-9:
        pass
    with pytest.raises(BudgetExceededError):
        spent.check()
    Budget.unlimited().check()
    assert Budget.unlimited().seconds == math.inf
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ConfigError, match="budget: seconds must be a number > 0"):
            Budget(bad)
