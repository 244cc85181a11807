"""Behaviour cloning: an SB3 SAC actor fitted to the expert's actions, deterministic, saved as a model SAC trains on."""

import contextlib
import json

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")
pytest.importorskip("h5py")

import torch

from agents.demos import push_one_tasks
from agents.learning.bc import (
    ACTION_EDGE,
    CURVE_CSV,
    CURVE_PNG,
    META,
    MODEL,
    BcConfig,
    actor_losses,
    load_bc_config,
    read_demonstrations,
    train_bc,
)
from agents.learning.policies import load_policy
from relopush_env.errors import ConfigError, RelopushError
from scripts.cli import main
from scripts.demos import record_demos

TINY = BcConfig(net_arch=(16, 16), epochs=2, batch_size=32, eval_every=1, curve_episodes=1, eval_episodes=2,
                validation_fraction=0.34, learning_starts=60)  # fmt: skip


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    outcome = record_demos(push_one_tasks(3), out)
    assert outcome.successes >= 2
    return out


@pytest.fixture(scope="module")
def trained(demos, tmp_path_factory):
    out = tmp_path_factory.mktemp("bc")
    return train_bc(demos, out, TINY, command="test")


def actor_state(model):
    return {k: v.clone() for k, v in model.actor.state_dict().items()}


def test_training_writes_a_model_its_curve_and_its_figures(trained):
    out = trained.out_dir
    for name in (MODEL, META, CURVE_CSV, CURVE_PNG):
        assert (out / name).is_file()
    meta = json.loads((out / META).read_text())
    assert meta["env_id"] == "relopush/PushOne-v0"
    assert meta["command"] == "test"
    assert meta["evaluation"]["episodes"] == 2
    assert meta["evaluation"]["seed"] == TINY.eval_seed
    assert meta["data"]["train_steps"] + meta["data"]["validation_steps"] == trained.n_steps
    assert [c[0] for c in trained.curve] == [1, 2]
    assert not np.isnan(trained.curve[0][3])
    assert np.isnan(trained.curve[1][3])
    assert (out / CURVE_CSV).read_text().splitlines()[0] == "epoch,train_mse,validation_mse,success_rate"


def test_training_is_deterministic(demos, trained, tmp_path):
    again = train_bc(demos, tmp_path, TINY)
    assert again.curve == trained.curve
    a, b = actor_state(load_policy("bc", trained.out_dir)), actor_state(load_policy("bc", again.out_dir))
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    other = train_bc(demos, tmp_path / "seed", BcConfig(**{**TINY.__dict__, "seed": 1}))
    assert other.curve != trained.curve


def test_the_saved_model_is_the_trained_actor(demos, trained):
    # The validation MSE of the last epoch was measured on the final weights: the saved model reproduces it.
    model = load_policy("bc", trained.out_dir)
    data = read_demonstrations(demos, TINY)
    assert len(data.validation) > 0
    predicted = np.stack([
        model.predict({k: v[i] for k, v in data.validation.observations.items()}, deterministic=True)[0]
        for i in range(len(data.validation))
    ])  # fmt: skip
    mse = float(((predicted - data.validation.actions) ** 2).mean())
    assert mse == pytest.approx(trained.curve[-1][2], rel=1e-5)


def test_sac_keeps_training_the_saved_model(trained):
    from stable_baselines3 import SAC

    model = load_policy("bc", trained.out_dir)
    assert isinstance(model, SAC)
    assert model.learning_starts == TINY.learning_starts
    before = actor_state(model)
    model.learn(total_timesteps=TINY.learning_starts + 20)
    assert model.num_timesteps == TINY.learning_starts + 20
    after = actor_state(model)
    assert any(not torch.equal(before[k], after[k]) for k in before)


def test_cloning_fits_the_expert_actions(demos, tmp_path):
    # Consecutive steps of a manoeuvre differ by millimetres while the action changes gear: the error comes down
    # steadily but slowly on three episodes (measured: to about 0.4 of the first epoch's in 60 epochs).
    config = BcConfig(net_arch=(64, 64), epochs=60, batch_size=64, learning_rate=3e-3, validation_fraction=0.0,
                      eval_every=0, eval_episodes=1)  # fmt: skip
    result = train_bc(demos, tmp_path, config)
    first, last = result.curve[0][1], result.curve[-1][1]
    assert last < 0.6 * first


def test_the_std_loss_is_the_gaussian_likelihood_of_the_pre_squash_action():
    class Actor:
        def get_action_dist_params(self, obs):
            return obs["mean"], obs["log_std"], {}

    mean = torch.tensor([[0.2, -0.1]])
    log_std = torch.tensor([[-1.0, 0.5]])
    actions = torch.tensor([[0.5, 1.0]])
    mse, pre_mse, nll = actor_losses(torch, Actor(), {"mean": mean, "log_std": log_std}, actions)
    assert float(mse) == pytest.approx(float(((torch.tanh(mean) - actions) ** 2).mean()))
    pre = np.arctanh(np.clip(actions.numpy(), -1.0 + ACTION_EDGE, 1.0 - ACTION_EDGE))
    assert float(pre_mse) == pytest.approx(float(((pre - mean.numpy()) ** 2).mean()), rel=1e-6)
    z = (pre - mean.numpy()) / np.exp(log_std.numpy())
    assert float(nll) == pytest.approx(float((0.5 * z * z + log_std.numpy()).sum()), rel=1e-6)


def test_the_stops_between_segments_are_left_out(demos):
    every = read_demonstrations(demos, BcConfig(min_speed=0.0, validation_fraction=0.0))
    moving = read_demonstrations(demos, BcConfig(min_speed=0.2, validation_fraction=0.0))
    keep = np.abs(every.train.actions[:, 0]) >= 0.2
    assert 0 < keep.sum() < len(keep)
    np.testing.assert_array_equal(moving.train.actions, every.train.actions[keep])
    for key, values in every.train.observations.items():
        np.testing.assert_array_equal(moving.train.observations[key], values[keep])


def test_episodes_on_evaluation_seeds_are_refused(demos, tmp_path):
    with pytest.raises(RelopushError, match="evaluation seed"):
        train_bc(demos, tmp_path, BcConfig(**{**TINY.__dict__, "curve_seed": 1}))


def test_unknown_config_keys_are_rejected(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("epocs: 3\n")
    with pytest.raises(ConfigError, match="epocs"):
        load_bc_config(bad)
    assert load_bc_config() == BcConfig()


def test_the_command_line_trains_and_reports(demos, tmp_path, capsys):
    config = tmp_path / "tiny.yaml"
    config.write_text("net_arch: [8]\nepochs: 1\neval_every: 0\neval_episodes: 1\n")
    assert main(["train-bc", "--dataset", str(demos), "--config", str(config), "--out", str(tmp_path / "m"),
                 "--no-progress"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "held-out success" in out
    assert (tmp_path / "m" / MODEL).is_file()
    assert main(["train-bc", "--dataset", str(tmp_path / "none"), "--out", str(tmp_path / "n"), "--no-progress"]) == 2


def test_a_model_folder_that_cannot_be_replaced_is_refused_before_training(demos, trained, tmp_path):
    import shutil

    out = tmp_path / "bc"
    shutil.copytree(trained.out_dir, out)
    model = (out / MODEL).read_bytes()
    (out / CURVE_PNG).unlink()
    (out / CURVE_PNG).symlink_to(tmp_path / "elsewhere.png")
    with pytest.raises(RelopushError, match=r"curve\.png: is a symbolic link"):
        train_bc(demos, out, TINY)
    assert (out / MODEL).read_bytes() == model
    assert not (tmp_path / "elsewhere.png").exists()


def test_a_min_speed_that_leaves_no_step_is_one_line(monkeypatch):
    import types

    import agents.learning.bc as bc

    with pytest.raises(ConfigError, match=r"bc: min_speed must be a number in \[0, 1\], got 1.5"):
        BcConfig(min_speed=1.5)
    # An expert that never drives faster than half speed, and a min_speed above it.
    episodes = [types.SimpleNamespace(id=i, actions=np.full((4, 2), 0.5, dtype=np.float32),
                                      observations={"observation": np.zeros((5, 3), dtype=np.float32)})
                for i in range(3)]  # fmt: skip
    dataset = types.SimpleNamespace(spec=types.SimpleNamespace(env_spec=types.SimpleNamespace(id="relopush/PushOne-v0",
                                    kwargs={})), iterate_episodes=lambda: iter(episodes))  # fmt: skip
    monkeypatch.setattr(bc, "load_demos", lambda folder: dataset)
    monkeypatch.setattr(bc, "find_dataset", lambda folder: (folder, "relopush/x-v0"))
    monkeypatch.setattr(bc, "dataset_errors", lambda folder: contextlib.nullcontext())
    monkeypatch.setattr(bc, "episode_metadata", lambda d, i: {"seed": i, "success": True})
    with pytest.raises(RelopushError, match=r"^demos: no step to train on: min_speed 0.6 leaves out every step of"):
        read_demonstrations("demos", BcConfig(min_speed=0.6))
    assert len(read_demonstrations("demos", BcConfig(min_speed=0.5)).train) > 0


@pytest.mark.parametrize("damage", ["metadata", "hdf5"])
def test_a_damaged_dataset_is_one_line_naming_its_file(demos, tmp_path, damage):
    import shutil

    copy = shutil.copytree(demos, tmp_path / "demos")
    (data,) = copy.glob("minari/*/*/data")
    if damage == "metadata":
        (data / "metadata.json").write_text('{"trunc')
        expected = rf"^{data / 'metadata.json'}: unreadable dataset metadata: "
    else:
        (hdf5,) = data.glob("*.hdf5")
        hdf5.write_bytes(hdf5.read_bytes()[:2000])
        expected = rf"^{hdf5}: unreadable dataset: OSError: .*truncated"
    with pytest.raises(RelopushError, match=expected):
        train_bc(copy, tmp_path / "bc", TINY)
    assert not (tmp_path / "bc").exists()
