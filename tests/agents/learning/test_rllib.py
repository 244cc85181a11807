"""Rearrange-v0 in RLlib's action-masking layout: the layout, the checkers, and one PPO iteration on a local Ray."""

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import ray_processes
from helpers import DATA

from agents.learning.rllib import RLlibRearrangeEnv, masked_ppo_config
from planner.features import BOX_FEATURES, RELATION_FEATURES
from relopush_env.errors import RelopushError

#: Two boxes in four slots: half the slots are never legal, so unmasked choices would soon pick one.
CONFIG = {"scenario": str(DATA / "blocker.json"), "max_boxes": 4}


def test_the_observation_is_rearranges_in_rllibs_keys():
    env = RLlibRearrangeEnv(CONFIG)
    obs, _ = env.reset(seed=0)
    inner = env.env.unwrapped._observation()
    assert set(obs) == {"observations", "action_mask"}
    assert obs["observations"].shape == (4 * (len(BOX_FEATURES) + len(RELATION_FEATURES) + 1),)
    assert obs["observations"].tolist() == np.concatenate([inner["boxes"], inner["relations"], inner["valid"]]).tolist()
    assert obs["action_mask"].tolist() == [1.0, 1.0, 0.0, 0.0]
    assert obs["action_mask"].tolist() == env.action_masks().astype(np.float32).tolist()
    assert env.observation_space.contains(obs)
    slot = int(np.flatnonzero(obs["action_mask"])[0])
    obs, reward, terminated, _, info = env.step(slot)
    assert env.observation_space.contains(obs)
    assert reward < 0.0
    assert not terminated
    assert info["boxes_left"] == 1
    env.close()


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")  # it is the wrapper that is checked
def test_the_checkers_pass_on_the_wrapper():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = RLlibRearrangeEnv(CONFIG)
    check_env(env, skip_render_check=True)
    sb3_check_env(env)


def test_the_config_masks_with_rllibs_module_and_waits_for_slow_samples():
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import ActionMaskingTorchRLModule

    config = masked_ppo_config(CONFIG).env_runners(num_env_runners=2)
    assert config.env is RLlibRearrangeEnv
    assert config.env_config == CONFIG
    assert config.rl_module_spec.module_class is ActionMaskingTorchRLModule
    assert config.sample_timeout_s is None  # still, after a later env_runners(...)


def test_without_rllib_the_config_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray.rllib.algorithms.ppo", None)
    with pytest.raises(RelopushError, match=r"relopush\[rllib\]"):
        masked_ppo_config(CONFIG)


@pytest.mark.parametrize(
    "env_runners",
    [
        0,
        # A remote env runner: an actor process that imports torch and RLlib, 41-103 s on the 2-core machine at
        # load 10 against 28-68 s without it; the default case makes the wrapper in a Ray worker process instead.
        pytest.param(1, marks=pytest.mark.slow),
    ],
)
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds Ray's processes through /proc")
def test_one_ppo_iteration_with_action_masking_on_a_local_ray(env_runners, tmp_path):
    # Ray in a process of its own (Ray's folder and token: tests/conftest.py), ended whole whatever happens.
    script = Path(__file__).with_name("rllib_iteration.py")
    log = tmp_path / "rllib.log"
    process = ray_processes.start(
        [sys.executable, str(script), CONFIG["scenario"], str(env_runners)], dict(os.environ), log, tmp_path
    )
    try:
        process.wait(timeout=600)
    finally:
        left = ray_processes.stop(process)
    output = log.read_text()
    assert process.returncode == 0, output[-3000:]
    assert left == []  # Ray's own shutdown ended every process it started
    got = json.loads(output.strip().splitlines()[-1])
    # A Ray worker made the env from the class alone, as RLlib's remote env runners do (the module registers it).
    assert got["worker_mask"] == [1.0, 1.0, 0.0, 0.0]
    assert got["steps_sampled"] >= 64
    assert got["steps_trained"] >= 64
    # Every episode delivered both boxes: an unmasked slot (empty, so illegal) ends an episode at -1 at once,
    # and a uniform choice among the four slots would take one with probability 1/2 per step.
    assert got["episodes"] >= 16
    assert got["return_min"] > 0.0
