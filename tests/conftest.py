"""Fixtures for every test: no test writes into the working tree, every Ray a test starts is its own, and the tiny
trainings shared by the tests of several modules (each made once per session)."""

import os
import secrets
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers import DATA

#: Ray's environment during the tests (set by pytest_configure, before any test module imports Ray).
_ray_folder: Path | None = None
_saved_env: dict[str, str | None] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Keep every Ray the tests start (``ray.init``, ``ray start``) to a fresh folder and a token of its own.

    ``RAY_TMPDIR``: Ray's sessions, sockets and the address file of its last cluster go under a temporary folder
    (short: socket paths are limited to 107 bytes), so a test neither joins nor disturbs a Ray that anyone else
    runs on the machine (``ray.init()`` joins the cluster named in ``/tmp/ray/ray_current_cluster``) and writes
    nothing into the tree; ``RAY_ADDRESS`` is dropped for the same reason. ``RAY_AUTH_MODE=token`` with a token
    file in that folder: no test writes ``~/.ray/auth_token``, which a local ``ray.init()`` does when it finds no
    token and which then switches on token authentication for a later ``ray start --head`` (docs/guide/cluster.rst,
    How nodes authenticate).
    """
    global _ray_folder
    _ray_folder = Path(tempfile.mkdtemp(prefix="relopush-ray-"))
    token = _ray_folder / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    values = {
        "RAY_TMPDIR": str(_ray_folder),
        "RAY_AUTH_MODE": "token",
        "RAY_AUTH_TOKEN_PATH": str(token),
        "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_ADDRESS": None,
    }
    for key, value in values.items():
        _saved_env[key] = os.environ.get(key)
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def pytest_unconfigure(config: pytest.Config) -> None:
    for key, value in _saved_env.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    if _ray_folder is not None:
        shutil.rmtree(_ray_folder, ignore_errors=True)


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run every test in its own temporary folder, so that a relative output path lands under ``tmp_path``."""
    monkeypatch.chdir(tmp_path)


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


@pytest.fixture
def package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A package whose shipped checkpoints are only those a test makes (an empty ``agents/data/checkpoints``)."""
    from agents.learning import checkpoints

    root = tmp_path / "shipped"
    root.mkdir()
    monkeypatch.setattr(checkpoints, "checkpoints_root", lambda: root)
    return root
