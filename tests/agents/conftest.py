"""Tiny trainings shared by the tests of several modules (each made once per session)."""

from pathlib import Path

import pytest
from helpers import DATA

#: A SAC + HER run that only acts at random: ten steps, before any gradient step (its checkpoint acts as it does).
TINY_SAC = {"total_steps": 10, "learning_starts": 60, "batch_size": 16, "buffer_size": 1000, "net_arch": (16, 16),
            "eval_every": 10, "eval_episodes": 1}  # fmt: skip


@pytest.fixture(scope="session")
def tiny_sac_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder of a tiny ``relopush train-sac`` run on PushOne-v0 (config.json, curve.csv, model.zip)."""
    pytest.importorskip("stable_baselines3")
    from agents.learning.rl import SacHerConfig, train_sac_her

    out = tmp_path_factory.mktemp("sac") / "run"
    train_sac_her(SacHerConfig(**TINY_SAC), out)
    return out


@pytest.fixture(scope="session")
def tiny_rearrange_run(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A tiny ``relopush train-rearrange`` run: the planner's choices on blocker.json cloned, 64 PPO steps."""
    pytest.importorskip("sb3_contrib")
    from agents.learning.task_policy import load_rearrange_train_config, train_rearrange

    cfg = load_rearrange_train_config(
        "rearrange",
        env_kwargs={"scenario": str(DATA / "blocker.json"), "max_boxes": 4},
        eval_scenarios=str(DATA / "two_straight.json"),
        total_steps=64,
        n_steps=32,
        batch_size=16,
        n_epochs=2,
        bc_episodes=3,
        bc_epochs=40,
        eval_every=32,
    )
    command = "relopush train-rearrange --config tiny --out run"
    return train_rearrange(tmp_path_factory.mktemp("run"), cfg, command=command)
