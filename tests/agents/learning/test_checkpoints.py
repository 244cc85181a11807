"""Checkpoints: a training folder's policy kept small, loaded by path or by name into a model that acts the same."""

import json
import re
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch

import relopush_env  # noqa: F401  (registers the environments)
from agents.learning import checkpoints
from agents.learning.checkpoints import (
    FILES,
    TrainingCommand,
    checkpoint_digest,
    checkpoint_readme,
    export_checkpoint,
    read_checkpoint,
    shipped_names,
)
from agents.learning.policies import ModelError, load_policy, model_digest, model_file
from relopush_env.errors import RelopushError

COMMAND = TrainingCommand("relopush train-sac --steps 10 --out run", 2.5, 1.5)


def export_sac(run: Path, out: Path, commands=(COMMAND,)):
    return export_checkpoint("sac", run, out, "A tiny SAC + HER run.", list(commands), "a test machine")


@pytest.fixture(scope="module")
def sac_checkpoint(tiny_sac_run, tmp_path_factory):
    return export_sac(tiny_sac_run, tmp_path_factory.mktemp("ckpt") / "tiny-sac")


@pytest.fixture
def shipped(sac_checkpoint, tmp_path, monkeypatch):
    """A package whose shipped checkpoints are a copy of the tiny one."""
    root = tmp_path / "shipped"
    shutil.copytree(sac_checkpoint.folder, root / "tiny-sac")
    monkeypatch.setattr(checkpoints, "checkpoints_root", lambda: root)
    return root


def observations(n=5):
    env = gym.make("relopush/PushOne-v0")
    return [env.reset(seed=2_000_000 + i)[0] for i in range(n)]


def test_a_checkpoint_acts_as_the_model_it_was_exported_from(tiny_sac_run, sac_checkpoint):
    original = load_policy("sac", tiny_sac_run)
    loaded = load_policy("sac", sac_checkpoint.folder)
    assert type(loaded) is type(original)
    for obs in observations():
        assert np.array_equal(loaded.predict(obs, deterministic=True)[0], original.predict(obs, deterministic=True)[0])


def test_a_checkpoint_keeps_the_actor_only(tiny_sac_run, sac_checkpoint):
    state = torch.load(sac_checkpoint.folder / "policy.pt", weights_only=True)
    actor = load_policy("sac", tiny_sac_run).actor.state_dict()
    assert list(state) == list(actor)
    assert all(torch.equal(state[k], actor[k]) for k in state)
    weights = sac_checkpoint.meta["weights"]
    size = (sac_checkpoint.folder / "policy.pt").stat().st_size
    assert weights == {"file": "policy.pt", "module": "actor", "bytes": size,
                       "parameters": sum(int(v.numel()) for v in state.values())}  # fmt: skip
    assert weights["bytes"] * 5 < (tiny_sac_run / "model.zip").stat().st_size
    assert sorted(p.name for p in sac_checkpoint.folder.iterdir()) == sorted(FILES)


def test_the_record_holds_the_training_and_the_readme_is_made_from_it(tiny_sac_run, sac_checkpoint):
    meta = sac_checkpoint.meta
    settings = json.loads((tiny_sac_run / "config.json").read_text())
    assert (meta["format"], meta["name"], meta["kind"]) == (1, "tiny-sac", "sac")
    assert meta["model"] == {"env_id": "relopush/PushOne-v0", "env_kwargs": {}, "architecture": settings}
    training = meta["training"]
    assert training["commands"] == [{"command": COMMAND.command, "wall_s": 2.5, "cpu_s": 1.5}]
    assert (training["wall_s"], training["cpu_s"], training["machine"]) == (2.5, 1.5, "a test machine")
    assert training["settings"] == settings
    assert training["seeds"] == {"training": 0, "curve": {"first": 1_000_000, "count": 1}}
    assert [row["steps"] for row in training["figures"]["curve"]] == ["0", "10"]
    assert {"python", "torch", "stable-baselines3", "gymnasium", "relopush"} <= set(meta["versions"])
    assert meta["evaluation"] is None
    readme = (sac_checkpoint.folder / "README.md").read_text()
    assert readme == checkpoint_readme(meta)
    assert "Not evaluated yet" in readme
    assert f"| `{COMMAND.command}` | 0.0 min | 0.0 min |" in readme


def test_a_shipped_name_is_a_model_path_and_dot_slash_names_a_folder(shipped, tmp_path):
    assert shipped_names() == ("tiny-sac",)
    assert shipped_names("low") == ("tiny-sac",)
    assert shipped_names("task") == ()
    assert model_file("sac", "tiny-sac") == shipped / "tiny-sac"
    assert model_digest("sac", "tiny-sac") == checkpoint_digest(shipped / "tiny-sac")
    obs = observations(1)[0]
    by_name = load_policy("sac", "tiny-sac").predict(obs, deterministic=True)[0]
    assert np.array_equal(by_name, load_policy("sac", shipped / "tiny-sac").predict(obs, deterministic=True)[0])
    # A Path, or a string with a slash, is a path: here no model, and the message lists the shipped names.
    for path in ("./tiny-sac", Path("tiny-sac")):
        with pytest.raises(ModelError, match=r"no SAC \+ HER model .*a shipped name: tiny-sac\)$"):
            load_policy("sac", path)


def test_recording_an_evaluation_keeps_the_digest(sac_checkpoint, tmp_path):
    folder = shutil.copytree(sac_checkpoint.folder, tmp_path / "tiny-sac")
    before = checkpoint_digest(folder)
    meta = json.loads((folder / "checkpoint.json").read_text())
    checkpoints.write_record(folder, {**meta, "training": {**meta["training"], "machine": "another"}})
    assert checkpoint_digest(folder) == before
    (folder / "policy.pt").write_bytes((folder / "policy.pt").read_bytes() + b"\0")
    assert checkpoint_digest(folder) != before


def edited(source: Path, folder: Path, edit=None, weights=None) -> Path:
    shutil.copytree(source, folder)
    if edit is not None:
        meta = json.loads((folder / "checkpoint.json").read_text())
        edit(meta)
        (folder / "checkpoint.json").write_text(json.dumps(meta))
    if weights is not None:
        (folder / "policy.pt").write_bytes(weights)
    return folder


def test_a_behaviour_cloning_checkpoint_is_a_sac_model_too(sac_checkpoint, tmp_path):
    folder = edited(sac_checkpoint.folder, tmp_path / "bc", lambda m: m.update(kind="bc"))
    assert type(load_policy("sac", folder)) is type(load_policy("bc", folder))
    with pytest.raises(ModelError, match=r"^.*bc: a behaviour cloning checkpoint, not a MaskablePPO model$"):
        load_policy("maskable-ppo", folder)
    with pytest.raises(ModelError, match=r"tiny-sac: a SAC \+ HER checkpoint, not a behaviour-cloning model$"):
        load_policy("bc", sac_checkpoint.folder)


def test_a_checkpoint_refuses_another_environment(sac_checkpoint):
    with pytest.raises(ModelError, match=r'a checkpoint of relopush/PushOne-v0 \{\}, not of relopush/PushOne-v0 '
                                         r'\{"goal_spread": 0.0\}$'):  # fmt: skip
        load_policy("sac", sac_checkpoint.folder, "relopush/PushOne-v0", {"goal_spread": 0.0})
    assert load_policy("sac", sac_checkpoint.folder, "relopush/PushOne-v0", {}) is not None


@pytest.mark.parametrize(
    ("edit", "weights", "message"),
    [
        (lambda m: m.update(format=7), None, r"checkpoint\.json: format: expected 1, got 7$"),
        (lambda m: m.update(kind="ppo"), None, r"checkpoint\.json: kind: expected one of sac, bc, maskable-ppo"),
        (lambda m: m["model"].pop("architecture"), None, r"checkpoint\.json: model: expected env_id, env_kwargs"),
        (
            lambda m: m["model"]["architecture"].update(net_arch=[8]),
            None,
            r"policy\.pt: unreadable SAC \+ HER model: weights of another architecture than checkpoint\.json describes",
        ),
        (
            lambda m: m["model"]["architecture"].update(gamma=7.0),
            None,
            r"checkpoint\.json: unreadable SAC \+ HER model: architecture: sac_her: gamma must be in",
        ),
        (None, b"not weights", r"policy\.pt: unreadable SAC \+ HER model: not torch weights \("),
    ],
)
def test_a_damaged_checkpoint_is_one_line_naming_its_file(sac_checkpoint, tmp_path, edit, weights, message):
    folder = edited(sac_checkpoint.folder, tmp_path / "damaged", edit, weights)
    with pytest.raises(ModelError) as caught:
        load_policy("sac", folder)
    assert "\n" not in str(caught.value)
    assert re.search(message, str(caught.value)), str(caught.value)


def test_a_checkpoint_without_weights_or_record_is_named(sac_checkpoint, tmp_path):
    folder = edited(sac_checkpoint.folder, tmp_path / "x")
    (folder / "policy.pt").unlink()
    with pytest.raises(ModelError, match=r"x: no policy\.pt beside checkpoint\.json"):
        model_file("sac", folder)
    (folder / "checkpoint.json").write_text("[1]")
    with pytest.raises(ModelError, match=r"checkpoint\.json: unreadable checkpoint: expected a JSON object, got list"):
        read_checkpoint(folder)


def test_export_refuses_what_it_cannot_record(tiny_sac_run, tmp_path):
    with pytest.raises(RelopushError, match="lower-case letters and digits joined by hyphens"):
        export_sac(tiny_sac_run, tmp_path / "Tiny_SAC")
    with pytest.raises(RelopushError, match="records its commands"):
        export_sac(tiny_sac_run, tmp_path / "tiny", commands=())
    with pytest.raises(RelopushError, match="relopush commands, as run"):
        export_sac(tiny_sac_run, tmp_path / "tiny", commands=[TrainingCommand(".venv/bin/relopush train-sac", 1, 1)])
    with pytest.raises(ModelError, match=r"no config\.json \(the record of relopush train-sac\)"):
        export_sac(tmp_path, tmp_path / "tiny")
    assert not (tmp_path / "tiny").exists()


def test_a_maskable_ppo_checkpoint_chooses_as_its_model(tiny_rearrange_run, tmp_path):
    from helpers import DATA

    from agents.learning.task_policy import model_chooser
    from agents.rearrange import RearrangeEnv

    run = tiny_rearrange_run.out_dir
    command = json.loads((run / "run.json").read_text())["command"]
    with pytest.raises(RelopushError, match=r"trained by 'relopush train-rearrange .*', which is not one of the"):
        export_checkpoint("maskable-ppo", run, tmp_path / "ppo", "MaskablePPO.", [COMMAND], "here")
    found = export_checkpoint("maskable-ppo", run, tmp_path / "tiny-ppo", "A tiny MaskablePPO run.",
                              [TrainingCommand(command, 1.0, 1.0)], "here")  # fmt: skip
    assert (found.level, found.meta["weights"]["module"]) == ("task", "policy")
    assert found.meta["model"]["env_id"] == "relopush/Rearrange-v0"
    assert found.meta["training"]["data"]["pool"] == str(DATA / "blocker.json")
    original, loaded = load_policy("maskable-ppo", run), load_policy("maskable-ppo", found.folder)
    env = RearrangeEnv(scenario=str(DATA / "blocker.json"), max_boxes=4)
    obs, _ = env.reset(seed=0)
    mask = env.action_masks()
    assert model_chooser(loaded)(obs, mask) == model_chooser(original)(obs, mask)
    probs = [m.policy.get_distribution(m.policy.obs_to_tensor(obs)[0]).distribution.probs for m in (loaded, original)]
    assert torch.equal(*probs)
    with pytest.raises(ModelError, match=r"tiny-ppo: a MaskablePPO checkpoint, not a SAC \+ HER model$"):
        load_policy("sac", found.folder)


def test_a_maskable_ppo_checkpoint_records_what_it_observes_and_early_ones_still_load(tiny_rearrange_run, tmp_path):
    from gymnasium.wrappers import FilterObservation
    from helpers import DATA

    from agents.learning.task_policy import RearrangeTrainConfig, make_maskable_ppo, model_chooser
    from agents.rearrange import RearrangeEnv

    run = tiny_rearrange_run.out_dir
    command = json.loads((run / "run.json").read_text())["command"]
    found = export_checkpoint("maskable-ppo", run, tmp_path / "tiny-ppo", "A tiny MaskablePPO run.",
                              [TrainingCommand(command, 1.0, 1.0)], "here")  # fmt: skip
    meta = found.meta
    assert meta["model"]["observation"] == ["boxes", "realisable", "relations", "valid"]
    # A checkpoint from before Rearrange-v0 observed relations: no observation keys, weights of the early keys.
    del meta["model"]["observation"]
    env = RearrangeEnv(scenario=str(DATA / "blocker.json"), max_boxes=4)
    architecture = meta["model"]["architecture"]
    config = RearrangeTrainConfig(**{**architecture, "net_arch": tuple(architecture["net_arch"])})
    early = make_maskable_ppo(FilterObservation(env, list(checkpoints.EARLY_REARRANGE_OBSERVATION)), config)
    torch.save(early.policy.state_dict(), found.folder / "policy.pt")
    (found.folder / "checkpoint.json").write_text(json.dumps(meta))
    loaded = load_policy("maskable-ppo", found.folder)
    assert sorted(loaded.observation_space.spaces) == sorted(checkpoints.EARLY_REARRANGE_OBSERVATION)
    obs, _ = env.reset(seed=0)
    mask = env.action_masks()
    assert model_chooser(loaded)(obs, mask) == model_chooser(early)(obs, mask)
