"""relopush/Rearrange-v0: the planner's choice of the next box as an environment."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA, assert_valid, data_scenario

import relopush_env  # noqa: F401  (registers the environments, Rearrange-v0 by name only)
from agents import rearrange
from planner import plan
from planner.features import BOX_FEATURES


def make(scene, **kwargs):
    return gym.make("relopush/Rearrange-v0", scenario=str(DATA / f"{scene}.json"), **kwargs)


def test_the_checkers_pass():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make("blocker", max_boxes=4)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)


def test_following_the_planners_choice_delivers_every_box_like_boss():
    sc = data_scenario("blocker")
    env = make("blocker", max_boxes=4)
    obs, info = env.reset(seed=0)
    assert obs["boxes"].shape == (4 * len(BOX_FEATURES),)
    assert obs["valid"].tolist() == [1.0, 1.0, 0.0, 0.0]
    cfg = env.unwrapped.config
    total, push = 0.0, 0.0
    done = False
    while not done:
        slot = env.unwrapped.options.planner_choice()
        obs, reward, terminated, truncated, info = env.step(slot)
        push += info["push_length_m"]
        expected = -cfg.length_scale * (info["push_length_m"] + cfg.transit_weight * info["transit_length_m"])
        assert reward == pytest.approx(expected + (cfg.success_bonus if terminated else 0.0))
        total += reward
        done = terminated or truncated
    assert info["is_success"]
    assert not truncated
    boss = plan(sc, "boss", time_limit_s=600)
    assert_valid(sc, boss)
    assert boss.metrics.n_backtracks == 0
    assert push == pytest.approx(boss.metrics.push_length_m, rel=1e-9)  # the same choices, the same pushes


def test_a_choice_that_shuts_a_box_out_is_a_dead_end():
    env = make("nonmonotone", max_boxes=4)
    env.reset(seed=0)
    # b is the cheaper: delivered first at the pocket's mouth it shuts a out (tests/planner/test_search.py).
    slots = env.unwrapped.options.slots
    b = slots.index(3)
    _, reward, terminated, _, info = env.step(b)
    assert terminated
    assert info["dead_end"]
    assert not info["is_success"]
    assert reward < -env.unwrapped.config.dead_end_penalty + 1e-9
    assert not env.unwrapped.action_masks().any()


def test_an_action_outside_the_mask_ends_the_episode():
    env = make("nonmonotone", max_boxes=4)
    env.reset(seed=0)
    mask = env.unwrapped.action_masks()
    assert mask.tolist() == [True, True, False, False]  # two boxes to deliver; two static ones, delivered
    _, reward, terminated, _, info = env.step(3)
    assert terminated
    assert info["invalid_action"]
    assert reward == -env.unwrapped.config.dead_end_penalty


def test_states_are_planned_once(monkeypatch):
    calls = []
    real = rearrange._plan_options

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(rearrange, "_plan_options", counted)
    env = make("blocker", max_boxes=4)
    for _ in range(2):
        env.reset(seed=0)
        done = False
        while not done:
            *_, terminated, truncated, _ = env.step(env.unwrapped.options.planner_choice())
            done = terminated or truncated
    assert len(calls) == 3  # the start, after the first box, at the end; the second episode is all cached


def test_same_seed_same_episode():
    a = gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:3", max_boxes=8)
    oa, ia = a.reset(seed=5)
    b = gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:3", max_boxes=8)
    ob, ib = b.reset(seed=5)
    assert ia["scenario"] == ib["scenario"]
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)


def test_too_many_boxes_for_the_slots_is_refused():
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError, match="max_boxes=1"):
        make("blocker", max_boxes=1)


def test_physics_execution_drives_each_macro_step_with_the_expert():
    env = make("two_straight", max_boxes=2, execution="physics")
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(env.unwrapped.options.planner_choice())
        assert info["physics"]["env_steps"] > 0
        done = terminated or truncated
    assert info["is_success"]
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"max_boxes": 0}, "rearrange: max_boxes must be an integer in [1, 1024], got 0"),
     ({"bogus": 1}, "unknown key 'bogus' for RearrangeConfig")],
)  # fmt: skip
def test_bad_keyword_arguments_are_named_as_such(kwargs, message):
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError) as caught:
        gym.make("relopush/Rearrange-v0", **kwargs)
    assert f"rearrange.yaml with keyword arguments {sorted(kwargs)}: {message}" in str(caught.value)


@pytest.mark.parametrize("action", [1.5, "0", np.array([0]), True, np.float64(0.0)])
def test_an_action_that_is_not_a_slot_is_refused(action):
    from relopush_env.errors import EnvArgumentError

    env = make("blocker", max_boxes=4).unwrapped
    env.reset(seed=0)
    with pytest.raises(EnvArgumentError, match=r"^Rearrange-v0: an action is an integer slot in 0\.\.3, got "):
        env.step(action)
    slot = int(np.flatnonzero(env.action_masks())[0])
    env.step(np.array(slot))  # a 0-d integer array is a slot, as Discrete.contains takes it


def test_a_terminated_episode_takes_no_step_before_a_reset():
    env = make("blocker", max_boxes=4).unwrapped
    env.reset(seed=0)
    mask = env.action_masks()
    _, _, terminated, _, info = env.step(int(np.flatnonzero(~mask)[0]))
    assert terminated
    assert info["invalid_action"]
    with pytest.raises(gym.error.ResetNeeded, match="the episode has terminated"):
        env.step(int(np.flatnonzero(mask)[0]))
    env.reset(seed=0)
    env.step(int(np.flatnonzero(mask)[0]))


def test_a_closed_environment_takes_no_reset_or_step_and_unknown_reset_options_are_refused():
    from relopush_env.errors import ConfigError

    env = make("blocker", max_boxes=4).unwrapped
    with pytest.raises(ConfigError, match=r"reset: unknown option 'bogus' \(known options: scenario\)"):
        env.reset(seed=0, options={"bogus": 1})
    env.reset(seed=0)
    env.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.step(0)
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.reset(seed=0)
