"""The slot scorer: one network scores every slot alike, starts as its scores, learns the search's order."""

import numpy as np
import pytest
from helpers import DATA, data_scenario

pytest.importorskip("sb3_contrib")

import torch
from gymnasium.wrappers import FilterObservation

from agents.learning.policies import load_policy
from agents.learning.task_policy import (
    load_rearrange_train_config,
    make_maskable_ppo,
    model_chooser,
    run_episode,
    train_rearrange,
)
from agents.rearrange import RearrangeEnv
from planner.features import BOX_FEATURES, RELATION_FEATURES


def _env(scene="nonmonotone", slots=4):
    return RearrangeEnv(scenario=str(DATA / f"{scene}.json"), max_boxes=slots)


def _slots_model(env, **overrides):
    cfg = load_rearrange_train_config("rearrange", policy="slots", net_arch=[16, 8], **overrides)
    env.reset(seed=0)
    return make_maskable_ppo(env, cfg)


def _permuted(obs, order):
    n = len(order)
    out = {}
    for key, value in obs.items():
        out[key] = value.reshape(n, -1)[order].reshape(-1) if key in ("boxes", "relations") else value[order]
    return out


def _logits(model, obs):
    tensor, _ = model.policy.obs_to_tensor(obs)
    with torch.no_grad():
        return model.policy.get_distribution(tensor).distribution.logits[0].numpy()


def test_swapping_slots_swaps_their_scores():
    env = _env(slots=6)
    model = _slots_model(env)
    obs, _ = env.reset(seed=0)
    obs = {k: v + np.float32(0.1) * np.arange(v.size, dtype=np.float32) % 3 for k, v in obs.items()}
    order = np.array([3, 0, 5, 1, 4, 2])
    assert np.allclose(_logits(model, _permuted(obs, order)), _logits(model, obs)[order], atol=1e-5)


def test_the_action_head_starts_as_the_slot_scores():
    env = _env(slots=4)
    model = _slots_model(env)
    obs, _ = env.reset(seed=0)
    tensor, _ = model.policy.obs_to_tensor(obs)
    with torch.no_grad():
        scores = model.policy.extract_features(tensor, model.policy.pi_features_extractor)[0, :4].numpy()
    logits = _logits(model, obs)  # normalised: the scores up to a shift
    assert np.allclose(logits - logits.max(), scores - scores.max(), atol=1e-6)
    width = len(BOX_FEATURES) + len(RELATION_FEATURES) + 2
    assert model.policy.features_extractor.encode[0].in_features == width


def test_cloned_from_the_search_it_delivers_where_the_first_choice_dead_ends(tmp_path):
    sc = data_scenario("nonmonotone")
    cfg = load_rearrange_train_config(
        "rearrange", env_kwargs={"scenario": str(DATA / "nonmonotone.json"), "max_boxes": 4},
        eval_scenarios=str(DATA / "two_straight.json"), total_steps=2, n_steps=2, batch_size=2, n_epochs=1,
        bc_episodes=2, bc_epochs=60, eval_every=2, bc_teacher="plan", policy="slots", net_arch=[16, 8],
    )  # fmt: skip
    result = train_rearrange(tmp_path / "plan", cfg)
    assert result.bc_pairs == 2 * 2
    policy = model_chooser(load_policy("maskable-ppo", result.out_dir))  # loads by the class it names
    assert run_episode(_env(), policy, sc).success


def test_a_policy_trained_without_relations_still_chooses():
    env = _env(scene="blocker", slots=4)
    old = FilterObservation(env, ["boxes", "valid", "realisable"])
    model = make_maskable_ppo(old, load_rearrange_train_config("rearrange", net_arch=[8]))
    episode = run_episode(env, model_chooser(model), data_scenario("blocker"))
    assert episode.end in ("success", "dead_end")
    assert episode.steps >= 1


def test_an_unknown_architecture_is_refused():
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError, match="policy"):
        load_rearrange_train_config("rearrange", policy="transformer")
