"""Checkpoint evaluations: the shipped checkpoints' records are complete and measured again exactly; recording works."""

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.evaluation import checkpoints as evaluation_checkpoints
from agents.evaluation.checkpoints import record_evaluation, remeasure, shipped_checkpoint
from agents.evaluation.low_level import LowLevelAgent
from agents.evaluation.stats import mcnemar_p, wilson_interval
from agents.evaluation.task_level import Agent
from agents.learning import checkpoints
from agents.learning.checkpoints import (
    FORMATS,
    TrainingCommand,
    checkpoint_readme,
    export_checkpoint,
    shipped_checkpoints,
)
from agents.learning.policies import load_policy
from planner.registry import resolve_planner
from relopush_env.errors import ConfigError, RelopushError
from scripts.benchmarks.evaluation import run_evaluation, run_low_level_evaluation

SHIPPED = shipped_checkpoints()
#: The checkpoints of the package, by level (docs/guide/checkpoints.rst).
BY_LEVEL = {"low": ("bc-pushone", "sac-her-pushone"), "task": ("maskable-ppo-rearrange",)}
#: The recorded units measured again in the default suite (all of them: the slow test).
FAST_UNITS = {"low": 5, "task": 1}


def test_a_checkpoint_of_each_level_ships():
    assert {level: tuple(c.name for c in SHIPPED if c.level == level) for level in BY_LEVEL} == BY_LEVEL


@pytest.mark.parametrize("found", SHIPPED, ids=lambda c: c.name)
def test_a_shipped_record_is_complete(found):
    meta = found.meta
    assert meta["name"] == found.name
    assert meta["description"].strip()
    training = meta["training"]
    assert training["commands"]
    assert all(c["command"].startswith("relopush ") for c in training["commands"])
    assert any(c["command"].startswith(FORMATS[found.kind].made_by + " ") for c in training["commands"])
    assert all(c["wall_s"] > 0 and c["cpu_s"] > 0 for c in training["commands"])
    assert training["wall_s"] == pytest.approx(sum(c["wall_s"] for c in training["commands"]))
    assert training["cpu_s"] == pytest.approx(sum(c["cpu_s"] for c in training["commands"]))
    assert training["machine"].strip()
    assert training["settings"]
    assert isinstance(training["seeds"]["training"], int)
    assert {"python", "relopush", "torch", "stable-baselines3", "gymnasium"} <= set(meta["versions"])
    evaluation = found.evaluation
    assert evaluation is not None, f"{found.name}: no recorded evaluation (relopush checkpoint record)"
    split = "push-one" if found.level == "low" else evaluation["split"]
    assert evaluation["command"].startswith(f"relopush evaluate --split {split} ")
    assert found.name in evaluation["command"]
    assert evaluation["machine"].strip()
    assert (evaluation["split"], evaluation["level"]) == (split, found.level)
    success, n = evaluation["success"], evaluation["units"]
    assert success["rate"] == success["solved"] / n
    interval = wilson_interval(success["solved"], n)
    assert success["wilson95"] == [interval.low, interval.high]
    paired = evaluation["paired"]
    counts = [paired[k] for k in ("both", "only_checkpoint", "only_reference", "neither")]
    assert sum(counts) == n
    assert paired["both"] + paired["only_checkpoint"] == success["solved"]
    assert paired["mcnemar_p"] == mcnemar_p(paired["only_checkpoint"], paired["only_reference"])
    runs = {r["agent"]: r for r in evaluation["runs"] if not r["seed"]}
    assert runs[found.name]["solved"] == success["solved"]
    assert paired["reference"] in runs
    assert len(evaluation["recorded"]) >= 5
    assert set(evaluation["means"])
    assert set(paired["both_solved"])
    assert (found.folder / "README.md").read_text() == checkpoint_readme(meta)


@pytest.mark.parametrize("found", [c for c in SHIPPED if c.level == "low"], ids=lambda c: c.name)
def test_a_shipped_low_level_checkpoint_loads_as_a_sac_model(found):
    from stable_baselines3 import SAC

    model = load_policy("sac", found.name)
    assert isinstance(model, SAC)
    assert isinstance(load_policy(found.kind, found.name), SAC)
    env = gym.make(found.meta["model"]["env_id"])
    assert model.observation_space == env.observation_space
    assert model.action_space == env.action_space
    obs, _ = env.reset(seed=0)
    action = model.predict(obs, deterministic=True)[0]
    assert action.shape == (2,)
    assert np.all(np.abs(action) <= 1.0)
    assert sum(int(p.numel()) for p in model.actor.parameters()) == found.meta["weights"]["parameters"]


@pytest.mark.parametrize("found", SHIPPED, ids=lambda c: c.name)
def test_a_shipped_checkpoint_reproduces_its_first_recorded_outcomes(found):
    assert found.evaluation is not None
    count = FAST_UNITS[found.level]
    assert remeasure(found, count) == found.evaluation["recorded"][:count]


@pytest.mark.slow
@pytest.mark.parametrize("found", SHIPPED, ids=lambda c: c.name)
def test_a_shipped_checkpoint_reproduces_all_its_recorded_outcomes(found):
    assert found.evaluation is not None
    assert remeasure(found) == found.evaluation["recorded"]


@pytest.mark.parametrize("found", SHIPPED, ids=lambda c: c.name)
def test_a_shipped_checkpoint_is_small(found):
    assert sum(p.stat().st_size for p in found.folder.iterdir()) < 2_000_000


@pytest.mark.parametrize("found", SHIPPED, ids=lambda c: c.name)
def test_a_shipped_name_is_an_agent_of_its_level_only(found):
    with pytest.raises(ConfigError):
        resolve_planner(found.name)
    if found.level == "low":
        assert LowLevelAgent.parse(found.name).model == found.name
        with pytest.raises(ConfigError, match="a low-level checkpoint"):
            Agent.parse(found.name)
    else:
        assert Agent.parse(found.name).kind == "maskable-ppo"
        with pytest.raises(ConfigError, match="a task-level checkpoint"):
            LowLevelAgent.parse(found.name)


def write_split(path, **fields):
    path.write_text(json.dumps({"name": path.stem, "description": "A test split.", **fields}))
    return str(path)


def test_a_low_level_evaluation_is_recorded_from_the_protocol_tables(tiny_sac_run, package, tmp_path):
    export_checkpoint("sac", tiny_sac_run, package / "tiny-sac", "A tiny SAC.",
                      [TrainingCommand("relopush train-sac --steps 10", 1.0, 1.0)], "here")  # fmt: skip
    split = write_split(tmp_path / "three.yaml", level="low", seeds={"first": 2_000_000, "count": 3})
    out = tmp_path / "eval"
    run_low_level_evaluation(["straight"], out, split=split)
    with pytest.raises(RelopushError, match=r"no outcome on 3 of the 3 episodes of .*three\.yaml \(first 2000000\)"):
        record_evaluation("tiny-sac", out, split, "relopush evaluate --split three", "here", "straight")
    outcome = run_low_level_evaluation(["tiny-sac", "straight", "random"], out, split=split, seeds=[0])
    found = record_evaluation("tiny-sac", out, split, "relopush evaluate --split three --agents tiny-sac,straight",
                              "a test machine", "straight", units=2)  # fmt: skip
    evaluation = found.evaluation
    mine = [r for r in outcome.rows if r["agent"] == "tiny-sac"]
    solved = sum(r["success"] == "1" for r in mine)
    assert evaluation["success"]["solved"] == solved
    assert evaluation["units"] == 3
    assert evaluation["means"]["length"] == pytest.approx(np.mean([float(r["length"]) for r in mine]))
    assert [r["agent"] for r in evaluation["runs"]] == ["tiny-sac", "straight", "random"]
    assert evaluation["paired"]["reference"] == "straight"
    assert evaluation["recorded"] == [
        {
            "unit": r["episode_seed"],
            "success": r["success"] == "1",
            "length": float(r["length"]),
            "return": float(r["return"]),
        }
        for r in mine[:2]
    ]
    assert remeasure(found) == evaluation["recorded"]
    readme = (found.folder / "README.md").read_text()
    assert readme == checkpoint_readme(found.meta)
    assert "| **tiny-sac** | - | 3 |" in readme
    # The record leaves the rows' identity alone: the same evaluation resumes.
    assert run_low_level_evaluation(["tiny-sac"], out, split=split).ran == 0
    # Rows of other weights under the name are refused.
    (found.folder / "policy.pt").write_bytes((found.folder / "policy.pt").read_bytes() + b"\0")
    with pytest.raises(RelopushError, match="the rows of tiny-sac were made from other weights"):
        record_evaluation("tiny-sac", out, split, "relopush evaluate --split three", "here", "straight")


def test_recording_refuses_what_it_cannot_record(tiny_sac_run, package, tmp_path):
    with pytest.raises(RelopushError, match="nothing: not a shipped checkpoint"):
        record_evaluation("nothing", tmp_path, "push-one", "relopush evaluate --split push-one", "here")
    export_checkpoint("sac", tiny_sac_run, package / "copy", "A tiny SAC.",
                      [TrainingCommand("relopush train-sac --steps 10", 1.0, 1.0)], "here")  # fmt: skip
    with pytest.raises(RelopushError, match=r"the 'relopush evaluate \.\.\.' command as run"):
        record_evaluation("copy", tmp_path, "push-one", "evaluate --split push-one", "here")
    with pytest.raises(RelopushError, match="--split rooms-6-8: a task-level split, not of the low level"):
        record_evaluation("copy", tmp_path, "rooms-6-8", "relopush evaluate --split rooms-6-8", "here")
    with pytest.raises(RelopushError, match=r"low_level\.csv: cannot read the evaluation table"):
        record_evaluation("copy", tmp_path, "push-one", "relopush evaluate --split push-one", "here")


def test_a_task_level_checkpoint_is_evaluated_by_name_and_recorded(tiny_rearrange_run, package, tmp_path):
    from helpers import DATA

    run = tiny_rearrange_run.out_dir
    command = json.loads((run / "run.json").read_text())["command"]
    export_checkpoint("maskable-ppo", run, package / "tiny-ppo", "A tiny MaskablePPO.",
                      [TrainingCommand(command, 1.0, 1.0)], "here")  # fmt: skip
    assert Agent.parse("tiny-ppo").path == "tiny-ppo"
    with pytest.raises(ConfigError, match=r"'tiny-ppo': a task-level checkpoint .*: evaluate it on rooms"):
        LowLevelAgent.parse("tiny-ppo")
    split = write_split(tmp_path / "rooms.yaml", level="task", targets=[str(DATA / "blocker.json")])
    out = tmp_path / "eval"
    by_path = run_evaluation([], [f"maskable-ppo:{run}", "boss"], out, splits=[split])
    by_name = run_evaluation([], ["tiny-ppo"], out, splits=[split])
    rows = {r["agent"]: r for r in (*by_path.rows, *by_name.rows)}
    columns = ("success", "n_decisions", "push_length_m", "total_length_m")
    assert [rows["tiny-ppo"][c] for c in columns] == [rows[f"maskable-ppo:{run}"][c] for c in columns]
    found = record_evaluation("tiny-ppo", out, split, "relopush evaluate --split rooms --agents tiny-ppo,boss", "here")
    evaluation = found.evaluation
    assert (evaluation["level"], evaluation["unit"], evaluation["units"]) == ("task", "rooms", 1)
    assert evaluation["paired"]["reference"] == "boss"
    assert evaluation["recorded"] == [evaluation_checkpoints.unit_outcome(rows["tiny-ppo"], "task", "instance")]
    assert remeasure(found) == evaluation["recorded"]
    assert shipped_checkpoint("tiny-ppo").evaluation == evaluation


def test_a_limit_records_the_first_rooms_of_a_task_level_split_only():
    assert evaluation_checkpoints.split_section("rooms-6-8", "task", 3).units == tuple(
        f"gen-eval-6-8#{i}" for i in range(3)
    )
    assert len(evaluation_checkpoints.split_section("rooms-6-8", "task").units) == 100
    with pytest.raises(RelopushError, match="--limit: the first rooms of a task-level split; push-one is of episode"):
        evaluation_checkpoints.split_section("push-one", "low", 3)
    readme = checkpoints.evaluation_units({"units": 20, "unit": "rooms", "limit": 20})
    assert readme == "20 rooms: the first 20 of each target"
