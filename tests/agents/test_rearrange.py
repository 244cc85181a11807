"""relopush/Rearrange-v0: the planner's choice of the next box as an environment."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA, assert_valid, data_scenario

import relopush_env  # noqa: F401  (registers the environments, Rearrange-v0 by name only)
from agents import rearrange
from planner import plan
from planner.features import BOX_FEATURES, RELATION_FEATURES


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


def test_the_relations_are_observed_slot_by_slot():
    env = make("nonmonotone", max_boxes=4)
    obs, info = env.reset(seed=0)
    rel = obs["relations"].reshape(4, len(RELATION_FEATURES))
    by_box = dict(zip(info["slots"], rel, strict=True))
    conflicts, crossed = RELATION_FEATURES.index("goal_conflicts"), RELATION_FEATURES.index("crossed_goals")
    assert (by_box["b"][conflicts], by_box["a"][crossed]) == (1.0, 1.0)  # b's goal lies on a's way in
    assert (by_box["a"][conflicts], by_box["b"][crossed]) == (0.0, 0.0)
    assert not by_box["w1"].any()  # delivered
    assert not by_box["w2"].any()
    options = env.unwrapped.options
    expected = options.relations.values[list(options.slots)].astype(np.float32)
    assert np.array_equal(rel, expected)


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


def _count_planned_states(monkeypatch):
    """A list that gets an item for every state whose options are planned."""
    calls = []
    real = rearrange._plan_options

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(rearrange, "_plan_options", counted)
    return calls


def test_states_are_planned_once(monkeypatch):
    calls = _count_planned_states(monkeypatch)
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


def _random_masked_run(env, steps, seed):
    """Observations, masks, rewards and ends of ``steps`` random masked steps (resets included)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    seen = [(obs, info["slots"])]
    for _ in range(steps):
        mask = env.unwrapped.action_masks()
        obs, reward, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        seen.append((obs, mask, reward, terminated, info["slots"], info.get("box")))
        if terminated or truncated:
            obs, info = env.reset()
            seen.append((obs, info["slots"]))
    return seen


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def test_what_is_kept_between_states_changes_no_observation_mask_or_outcome():
    # 0: a fresh planning context for every state; 0.05 MB: a cache that drops entries all the time; 64: the default.
    runs = {
        mb: _random_masked_run(
            gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:2", max_boxes=8, cache_mb=mb), 6, seed=3
        )
        for mb in (0, 0.05, 64)
    }
    assert _same(runs[0], runs[0.05])
    assert _same(runs[0], runs[64])


def test_the_cache_stays_within_its_byte_budget():
    env = make("nonmonotone", max_boxes=4, cache_mb=0.02)
    _random_masked_run(env, 6, seed=0)
    cache = env.unwrapped.cache
    assert cache.evictions > 0
    assert 0 < cache.nbytes <= 0.02 * 2**20


@pytest.mark.slow
def test_resident_memory_stays_flat_over_many_new_states():
    from scripts.benchmarks.rearrange import bench_rearrange

    bench_rearrange(20, "gen-train-6-8#0:64", cache_mb=16, seed=1)  # the imports and first worlds
    result = bench_rearrange(400, "gen-train-6-8#0:64", cache_mb=16, seed=2)
    assert result.planned > 300
    assert result.cache_used_mb <= 16
    assert result.rss_end_mb - result.rss_start_mb < 100


# ----------------------------------------------------------------------------------- planning="episode"


def _episode_steps(monkeypatch):
    """Record the steps of every box the episode mode realises at a step."""
    steps = []
    real = rearrange.RearrangeEnv._realise_first

    def recorded(self, candidates):
        found = real(self, candidates)
        if found is not None:
            steps.extend(found.steps)
        return found

    monkeypatch.setattr(rearrange.RearrangeEnv, "_realise_first", recorded)
    return steps


def _as_plan(scenario, steps):
    from planner.plans import Plan, path_metrics

    return Plan(scenario.name, "boss", True, None, 0.0, path_metrics(tuple(steps), 0, 0), tuple(steps))


def test_episode_planning_follows_boss_and_every_episode_is_a_valid_plan(monkeypatch):
    sc = data_scenario("blocker")
    steps = _episode_steps(monkeypatch)
    env = make("blocker", max_boxes=4, planning="episode")
    env.reset(seed=0)
    assert env.unwrapped.options.realised == {}  # nothing realised before the choice
    push, done = 0.0, False
    while not done:
        _, _, terminated, truncated, info = env.step(env.unwrapped.options.planner_choice())
        push += info["push_length_m"]
        done = terminated or truncated
    assert info["is_success"]
    assert_valid(sc, _as_plan(sc, steps))
    assert push == pytest.approx(plan(sc, "boss", time_limit_s=600).metrics.push_length_m, rel=1e-9)


def test_episode_planning_random_masked_episodes_are_valid_plans(monkeypatch):
    from relopush_env.scenario import load_scenarios

    steps = _episode_steps(monkeypatch)
    env = gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:2", max_boxes=8, planning="episode")
    rng = np.random.default_rng(4)
    env.reset(seed=4)
    pool = {sc.name: sc for sc in load_scenarios("gen-train-6-8#0:2")}
    solved = 0
    for _ in range(12):
        name = env.unwrapped.scenario.name
        _, _, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(env.unwrapped.action_masks()))))
        if terminated or truncated:
            if info["is_success"]:
                assert_valid(pool[name], _as_plan(pool[name], steps))
                solved += 1
            steps.clear()
            env.reset()
    assert solved >= 1


def test_episode_planning_same_seed_same_episode():
    runs = [
        _random_masked_run(
            gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:2", max_boxes=8, planning="episode"), 6, 3
        )
        for _ in range(2)
    ]
    assert _same(runs[0], runs[1])


def test_episode_planning_masks_the_boxes_the_fresh_planning_realises_at_the_start():
    for scene in ("blocker", "nonmonotone"):
        masks = []
        for planning in ("fresh", "episode"):
            env = make(scene, max_boxes=4, planning=planning)
            env.reset(seed=0)
            masks.append(env.unwrapped.action_masks().tolist())
        assert masks[0] == masks[1]


def test_a_masked_slot_that_does_not_realise_leaves_the_mask_and_the_state(monkeypatch):
    from planner.search import Search

    env = make("nonmonotone", max_boxes=4, planning="episode")
    obs, info = env.reset(seed=0)
    monkeypatch.setattr(Search, "realise", lambda self, state, cand: "a transit failed")
    obs2, reward, terminated, _, info2 = env.step(0)
    assert info2["unrealisable"]
    assert not terminated
    assert reward == 0.0
    assert info2["boxes_left"] == info["boxes_left"]
    assert obs2["realisable"].tolist() == [0.0, 1.0, 0.0, 0.0]
    assert np.array_equal(obs2["boxes"], obs["boxes"])
    _, reward, terminated, _, info3 = env.step(1)  # the last slot: nothing is left, a dead end
    assert terminated
    assert info3["dead_end"]
    assert reward == -env.unwrapped.config.dead_end_penalty


def test_an_unknown_planning_is_named():
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError, match="key 'planning': expected 'fresh' or 'episode', got str 'lazy'"):
        make("blocker", max_boxes=4, planning="lazy")


def test_episode_planning_the_start_kept_between_episodes_changes_nothing(monkeypatch):
    calls = _count_planned_states(monkeypatch)
    runs, planned = {}, {}
    for mb in (0, 64):
        env = gym.make("relopush/Rearrange-v0", scenario="gen-train-6-8#0:1", max_boxes=8, planning="episode",
                       cache_mb=mb)  # fmt: skip
        calls.clear()
        runs[mb] = _random_masked_run(env, 12, seed=2)
        planned[mb] = len(calls)
    starts = sum(1 for seen in runs[0] if len(seen) == 2)
    assert starts >= 2  # the start was planned again (cache_mb=0) or adopted (64)
    assert planned[64] == planned[0] - (starts - 1)
    assert _same(runs[0], runs[64])
