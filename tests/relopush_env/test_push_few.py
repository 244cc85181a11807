import hashlib
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import relopush_env  # noqa: F401  (registers the environments)
from relopush_env.envs.push_few import BoxCurriculum, CurriculumConfig, PushFewConfig, place_few
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import outside_depth, rect_corners, rects_overlap, relative
from relopush_env.robot import load_robot_spec

SPEC = load_robot_spec("mushr")
#: Frames of the BOSS room at 40 px/m: the room and a margin of 0.26 m on every side.
FRAME_SHAPE = (round(5.72 * 40), round(4.52 * 40), 3)
PRESETS = ("relopush/PushFew-v0", "relopush/PushFewDense-v0", "relopush/PushFewCurriculum-v0")


# ------------------------------------------------------------------------------------------------ placements


def gap(a, b):
    """Least gap between two rectangles (corner arrays), found by bisection on rects_overlap's margin."""
    lo, hi = 0.0, 10.0
    if rects_overlap(a[None], b[None], 0.0).any():
        return 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if rects_overlap(a[None], b[None], mid).any() else (mid, hi)
    return lo


@pytest.mark.parametrize("robot_start", ["behind", "free"])
def test_placements_follow_the_configuration(robot_start):
    cfg = PushFewConfig(robot_start=robot_start)
    bounds = (0.0, 0.0, 4.0, 5.2)
    rng = np.random.default_rng(0)
    spreads = []
    for n in (1, 2, 3):
        for _ in range(40):
            sc = place_few(rng, cfg, n)
            assert not sc.problems()
            assert sc.workspace.bounds == bounds
            assert len(sc.objects) == len(sc.goals) == n
            starts, goals = sc.box_poses(), sc.goal_poses()
            start_c = [rect_corners(p, 0.15, 0.15) for p in starts]
            goal_c = [rect_corners(g, 0.15, 0.15) for g in goals]
            robot_c = SPEC.footprint.corners(np.asarray(sc.robot.pose))
            behind = robot_start == "behind"
            if behind:
                # The first box ahead of the bumper, its goal roughly ahead of the push.
                yaw = sc.robot.pose[2]
                rel = relative(np.asarray(sc.robot.pose), starts[:1])[0]
                assert SPEC.front_overhang < rel[0] < SPEC.contact_offset(0.075) + 0.4 + 1e-9
                assert abs(math.atan2(rel[1], rel[0])) < cfg.robot_heading_noise + 0.2
                goal_dir = math.atan2(goals[0, 1] - starts[0, 1], goals[0, 0] - starts[0, 0])
                spread = abs(math.remainder(goal_dir - yaw, math.tau))
                assert spread <= cfg.goal_spread + cfg.robot_heading_noise + 1e-9
                spreads.append(spread)
                assert not rects_overlap(robot_c[None], start_c[0][None]).any()
            for i in range(n):
                assert 0.3 <= math.dist(starts[i, :2], goals[i, :2]) <= 1.0
                assert outside_depth(start_c[i], bounds) <= -0.2 + 1e-9
                assert outside_depth(goal_c[i], bounds) <= -0.2 + 1e-9
                if not (behind and i == 0):
                    assert gap(robot_c, start_c[i]) >= 0.3 - 1e-6
                for j in range(n):
                    if j != i:
                        assert gap(start_c[i], start_c[j]) >= 0.3 - 1e-6
                        assert gap(goal_c[i], goal_c[j]) >= 0.3 - 1e-6
                        assert gap(goal_c[i], start_c[j]) >= 0.3 - 1e-6
            assert outside_depth(robot_c, bounds) <= -0.2 + 1e-9
    if robot_start == "behind":
        assert max(spreads) > 0.3  # the heading noise and the goal spread both vary


def test_box_count_is_drawn_uniformly_and_a_reset_option_sets_it():
    env = gym.make("relopush/PushFew-v0")
    counts = [env.reset(seed=s)[1]["n_boxes"] for s in range(300)]
    share = np.bincount(counts, minlength=4)[1:] / 300
    assert share.min() > 0.25
    assert share.max() < 0.42
    for n in (1, 2, 3):
        obs, info = env.reset(seed=5, options={"n_boxes": n})
        assert info["n_boxes"] == n
        assert (obs["desired_goal"].reshape(3, 5)[:, 4] > 0).sum() == n
    fixed = gym.make("relopush/PushFew-v0", n_boxes=[2, 2])
    assert {fixed.reset(seed=s)[1]["n_boxes"] for s in range(10)} == {2}


@pytest.mark.parametrize(
    ("option", "match"),
    [({"n_boxes": 0}, "n_boxes.*0"), ({"n_boxes": 4}, "n_boxes.*max_boxes=3.*4"), ({"n_boxes": 2.0}, "n_boxes"),
     ({"n_boxes": True}, "n_boxes"), ({"n_box": 2}, "unknown option 'n_box'.*scenario, n_boxes")],
)  # fmt: skip
def test_bad_reset_options_raise_naming_them(option, match):
    env = gym.make("relopush/PushFew-v0")
    with pytest.raises(ConfigError, match=match):
        env.reset(seed=0, options=option)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"n_boxes": [0, 2]}, r"n_boxes.*\[0, 2\]"), ({"n_boxes": [3, 2]}, r"n_boxes.*\[3, 2\]"),
     ({"n_boxes": [1, 4]}, "max_boxes=3"), ({"goal_distance": [0.0, 1.0]}, "goal_distance"),
     ({"clearance": -0.1}, "clearance.*-0.1"), ({"curriculum": {"window": 0}}, "window.*0"),
     ({"curriculum": {"promote_at": 1.5}}, "promote_at.*1.5"), ({"curriculum": {"windw": 3}}, "windw"),
     ({"box_size": [0.15, 0.0]}, r"box_size\[1\]"), ({"robot_spec": "no-such-robot"}, "no-such-robot"),
     ({"robot_start": "near"}, "robot_start.*near"), ({"robot_gap": [0.3, 0.1]}, "robot_gap"),
     ({"goal_spread": -0.1}, "goal_spread.*-0.1")],
)  # fmt: skip
def test_bad_settings_raise_naming_the_key_and_value(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        gym.make("relopush/PushFew-v0", **kwargs)


def test_a_room_too_small_raises_a_scenario_error():
    env = gym.make("relopush/PushFew-v0", workspace=[0.0, 0.0, 1.2, 1.2], max_attempts=50)
    with pytest.raises(ScenarioError, match=r"no placement of \d boxes"):
        env.reset(seed=0)


# ------------------------------------------------------------------------------------------------ curriculum


def test_curriculum_promotes_after_a_full_window_at_the_threshold():
    c = BoxCurriculum(CurriculumConfig(window=4, promote_at=0.75), 1, 3)
    levels = []
    # Three successes in a window of four are needed, and the window must be full.
    for outcome in [True, True, True, False, True, True, True, False, False, True, True, True, True, True, True]:
        c.record(outcome)
        levels.append(c.level)
    assert levels == [1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3, 3, 3]
    assert c.promotions == [4, 8]
    assert c.episodes == 15


def test_curriculum_window_slides_over_the_latest_episodes():
    c = BoxCurriculum(CurriculumConfig(window=3, promote_at=1.0), 2, 3)
    for outcome in [False, True, True]:
        c.record(outcome)
    assert c.level == 2
    assert c.success_rate == pytest.approx(2 / 3)
    c.record(True)  # the failure left the window
    assert c.level == 3
    assert c.success_rate == 0.0


def run_episodes(env, n, steps=2, **reset):
    for _ in range(n):
        env.reset(**reset)
        for _ in range(steps):
            env.step(np.zeros(2, dtype=np.float32))


def test_curriculum_env_raises_the_box_count_with_the_success_rate():
    # A tolerance larger than any goal distance: every episode succeeds at its first step.
    easy = gym.make("relopush/PushFewCurriculum-v0", goal_tol_xy=2.0, curriculum={"window": 3, "promote_at": 1.0})
    curriculum = easy.unwrapped.curriculum
    counts = []
    easy.reset(seed=0)
    for _ in range(8):
        _, _, terminated, _, info = easy.step(np.zeros(2, dtype=np.float32))
        assert terminated
        assert info["is_success"]
        counts.append(info["n_boxes"])
        easy.reset()
    assert counts == [1, 1, 1, 2, 2, 2, 3, 3]
    assert curriculum.promotions == [3, 6]
    # A new seed does not restart the curriculum; forced box counts and scenarios do not count towards it.
    assert easy.reset(seed=1)[1]["n_boxes"] == 3
    hard = gym.make("relopush/PushFewCurriculum-v0", goal_tol_xy=0.001, curriculum={"window": 2, "promote_at": 0.5})
    run_episodes(hard, 5, seed=None)
    assert hard.unwrapped.curriculum.level == 1
    assert hard.unwrapped.curriculum.episodes == 4  # the fifth is still running
    counted = gym.make("relopush/PushFewCurriculum-v0", goal_tol_xy=2.0, curriculum={"window": 2, "promote_at": 1.0})
    run_episodes(counted, 4, steps=1, options={"n_boxes": 2})
    scenario = counted.unwrapped.scenario
    run_episodes(counted, 3, steps=1, options={"scenario": scenario})
    counted.reset()
    assert counted.unwrapped.curriculum.episodes == 0
    # An episode reset before its first step does not count either.
    for _ in range(3):
        counted.reset()
    assert counted.unwrapped.curriculum.episodes == 0
    assert counted.unwrapped.curriculum.level == 1


def test_without_a_curriculum_the_env_has_none():
    assert gym.make("relopush/PushFew-v0").unwrapped.curriculum is None


# ------------------------------------------------------------------------------------------------ determinism, reward


def trajectory_hash(env_id, seed, steps, **kwargs):
    """Hash of observations, rewards, flags and the whole info (arrays by their bytes) of random actions."""
    env = gym.make(env_id, max_episode_steps=60, **kwargs)
    h = hashlib.sha256()
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    for _ in range(steps):
        for key in sorted(obs):
            h.update(obs[key].tobytes())
        for key in sorted(info):
            value = info[key]
            h.update(key.encode())
            h.update(value.tobytes() if isinstance(value, np.ndarray) else json.dumps(value).encode())
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        h.update(np.float64(reward).tobytes())
        h.update(bytes([terminated, truncated]))
        if terminated or truncated:
            obs, info = env.reset()
    return h.hexdigest()


@pytest.mark.parametrize("env_id", PRESETS)
def test_same_seed_and_actions_give_the_same_trajectory_bit_for_bit(env_id):
    here = trajectory_hash(env_id, 3, 200)
    assert trajectory_hash(env_id, 3, 200) == here
    assert trajectory_hash(env_id, 4, 200) != here


@pytest.mark.parametrize("env_id", ["relopush/PushFew-v0", "relopush/PushFewDense-v0"])
def test_step_reward_is_compute_reward_of_the_step_and_the_sum_of_its_terms(env_id):
    env = gym.make(env_id, failure_penalty=0.25)
    env.reset(seed=1, options={"n_boxes": 3})
    rng = np.random.default_rng(1)
    stored = []
    # 7 m straight ahead (more than the room's diagonal: a wall or a jam stops the car), then random actions.
    actions = np.concatenate([np.tile([1.0, 0.0], (200, 1)), np.repeat(rng.uniform(-1, 1, (4, 2)), 15, axis=0)])
    for action in actions:
        obs, reward, _, _, info = env.step(action.astype(np.float32))
        assert info["reward_goal"] + info["reward_failure"] == reward
        stored.append((obs["achieved_goal"], obs["desired_goal"], info, reward))
    assert any(info["failure"] for *_, info, _ in stored)
    # As a hindsight replay buffer calls it: a batch of goals with an object array of infos.
    achieved, desired = np.stack([s[0] for s in stored]), np.stack([s[1] for s in stored])
    infos = np.array([s[2] for s in stored], dtype=object)
    batch = env.unwrapped.compute_reward(achieved, desired, infos)
    assert batch.tolist() == [s[3] for s in stored]


def test_record_video_writes_every_frame(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    base = gym.make("relopush/PushFew-v0", render_mode="rgb_array", render_scale=40.0)
    env = RecordVideo(base, str(tmp_path / "videos"), episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(11):
        env.step(np.array([0.5, 0.2], dtype=np.float32))
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    import imageio

    with imageio.get_reader(video, "ffmpeg") as reader:
        frames = [frame for frame in reader]
    assert len(frames) == 12  # the reset frame and one per step
    assert frames[0].shape == FRAME_SHAPE


@pytest.mark.parametrize(
    ("curriculum", "message"),
    [({"window": 0}, "curriculum: window must be an integer >= 1, got 0"),
     ({"windw": 3}, "unknown key 'windw' for CurriculumConfig")],
)  # fmt: skip
def test_a_bad_curriculum_names_its_key_and_where_it_came_from(curriculum, message):
    with pytest.raises(ConfigError) as caught:
        gym.make("relopush/PushFewCurriculum-v0", curriculum=curriculum)
    text = str(caught.value)
    assert "with keyword arguments ['curriculum']: key 'curriculum': " + message in text
    assert "expected CurriculumConfig or null" not in text
