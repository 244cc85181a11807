"""Scenarios: the workspace, the robot start, the boxes and their goals (DESIGN section 3.1).

A :class:`Scenario` is a tree of frozen dataclasses, loaded from JSON or YAML (unknown keys are an error), from a
line of the legacy format of the published benchmarks, or from the shipped benchmark families by name::

    load_scenario("boss-13#7")            # line 7 of the shipped 13-object BOSS family
    load_scenarios("icra-4")              # every instance of a family
    load_scenarios("boss-8#0:20")         # a slice of it
    load_scenario("my/instances.txt#3")   # line 3 of a legacy file (BOSS workspace, mushr robot)
    load_scenario("tests/data/one_box.json")

The package re-exports the public names of its modules, each of one part:

* :mod:`~relopush_env.scenario.model`: :class:`Workspace`, :class:`RobotStart`, :class:`Box`, :class:`Goal`,
  :class:`Scenario`, :func:`at_goal` and the checks of their fields;
* :mod:`~relopush_env.scenario.catalogue`: the published benchmark families (:data:`FAMILIES`,
  :func:`benchmarks_dir`);
* :mod:`~relopush_env.scenario.legacy`: the legacy line format (:func:`parse_legacy_line`,
  :func:`read_legacy_file`);
* :mod:`~relopush_env.scenario.selection`: the ``#i`` / ``#start:stop`` selection of a target
  (:func:`select_indices`);
* :mod:`~relopush_env.scenario.loading`: :func:`load_scenarios`, :func:`load_scenario`,
  :func:`load_scenario_file`, :func:`save_scenario`, :func:`load_suites` (the instances of a batch command);
* :mod:`~relopush_env.scenario.generator`: random instances (:class:`GeneratorConfig`, :func:`generate_scenario`).
"""

from relopush_env.scenario.catalogue import BOSS_WORKSPACE, FAMILIES, ICRA_WORKSPACE, Family, benchmarks_dir
from relopush_env.scenario.generator import GeneratorConfig, GoalPlacement, generate_scenario
from relopush_env.scenario.legacy import parse_legacy_line, read_legacy_file
from relopush_env.scenario.loading import (
    SuiteInstance,
    load_scenario,
    load_scenario_file,
    load_scenarios,
    load_suites,
    save_scenario,
)
from relopush_env.scenario.model import (
    DEFAULT_BOX_SIZE,
    GOAL_TOL_XY,
    GOAL_TOL_YAW,
    MAX_MAGNITUDE,
    MAX_WORKSPACE_SIDE,
    OVERLAP_EPS,
    Box,
    Goal,
    RobotStart,
    Scenario,
    Workspace,
    at_goal,
    check_name,
)
from relopush_env.scenario.selection import select_indices

__all__ = [
    "BOSS_WORKSPACE",
    "DEFAULT_BOX_SIZE",
    "FAMILIES",
    "GOAL_TOL_XY",
    "GOAL_TOL_YAW",
    "ICRA_WORKSPACE",
    "MAX_MAGNITUDE",
    "MAX_WORKSPACE_SIDE",
    "OVERLAP_EPS",
    "Box",
    "Family",
    "GeneratorConfig",
    "Goal",
    "GoalPlacement",
    "RobotStart",
    "Scenario",
    "SuiteInstance",
    "Workspace",
    "at_goal",
    "benchmarks_dir",
    "check_name",
    "generate_scenario",
    "load_scenario",
    "load_scenario_file",
    "load_scenarios",
    "load_suites",
    "parse_legacy_line",
    "read_legacy_file",
    "save_scenario",
    "select_indices",
]
