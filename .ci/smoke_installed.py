"""Smoke test of an installed (not editable) relopush, run from a folder outside the source tree by .ci/run.

Plans icra-3#0 with every shipped planner and validates each plan, rebuilds and validates the witness of a shipped
witnessed instance, makes, resets and steps every registered environment, and loads the shipped scorer: everything
a plain ``pip install`` must bring.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import gymnasium as gym
import numpy as np

import relopush_env
from agents.learning.policies import load_policy
from agents.learning.scorer import scorer_for
from planner import plan, validate_plan
from planner.registry import load_planner_config, planner_names
from planner.witness import witness_plan
from relopush_env.families import load_family
from relopush_env.scenario import load_scenario


def main() -> None:
    """Run the checks; an assertion names what the installed package lacks."""
    for package in ("relopush_env", "planner", "agents", "scripts"):
        home = Path(str(importlib.import_module(package).__file__))
        assert "site-packages" in home.parts, f"{package} imported from {home}, not from the installed wheel"
    scenario = load_scenario("icra-3#0")
    names = planner_names()
    assert {"boss", "relopush", "plrs-push", "mp-only", "boss-learned"} <= set(names), names
    for name in names:
        result = plan(scenario, name, scorer=scorer_for(load_planner_config(name)))
        report = validate_plan(scenario, result)
        assert report.ok, (name, report.details())
        # MP-only (hybrid A* pushes, no graph) finds no plan for this instance; every other planner solves it.
        assert result.success == (name != "mp-only"), (name, result.reason)
        outcome = f"{result.metrics.push_length_m:.2f} m pushed" if result.success else f"failed ({result.reason})"
        print(f"plan icra-3#0 {name}: {outcome}, {report.summary()}")
    dense = load_scenario("dense-16#0")
    witness = witness_plan(load_family("dense-16").witnessed(0)).plan
    report = validate_plan(dense, witness)
    assert report.ok, report.details()
    print(f"witness of dense-16#0 ({len(dense.objects)} boxes): {report.summary()}")
    load_policy("scorer")
    ids = [env_id for env_id, *_ in relopush_env.ENVIRONMENTS]
    for env_id in ids:
        kwargs = {"scenario": "icra-3#0:2"} if env_id == "relopush/Rearrange-v0" else {}
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        action = env.action_space.sample()
        if env_id == "relopush/Rearrange-v0":
            action = int(np.flatnonzero(env.unwrapped.action_masks())[0])
        env.step(action)
        env.close()
        print(f"made, reset and stepped {env_id}")
    print("smoke test of the installed package: ok")


if __name__ == "__main__":
    main()
