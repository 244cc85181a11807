import hashlib
import json
import math
import subprocess
import sys
import warnings
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA

import relopush_env
import relopush_env.render as render
from relopush_env.envs.goals import SLOT
from relopush_env.envs.push import AGENT_OBS, BOX_OBS, ROBOT_OBS, PushEnv, PushEnvConfig
from relopush_env.envs.push_few import CurriculumConfig, PushFewConfig
from relopush_env.envs.push_one import PushOneConfig
from relopush_env.errors import ConfigError, EnvArgumentError, ScenarioError
from relopush_env.geometry import Pose, relative
from relopush_env.render.raster import ROBOT_ALPHA
from relopush_env.robot import load_robot_spec
from relopush_env.scenario import Box, Goal, RobotStart, Scenario, Workspace, load_scenario

PRESET_IDS = ("relopush/PushFew-v0", "relopush/PushFewDense-v0", "relopush/PushFewCurriculum-v0")
ENV_IDS = ("relopush/Push-v0", "relopush/PushOne-v0", *PRESET_IDS)
OBS_TYPES = ("state", "pixels", "pixels_agent_pos")
SPEC = load_robot_spec("mushr")
TWO_BOXES = str(DATA / "two_boxes.yaml")


class StubWindow:
    """Stands in for the matplotlib window of human rendering (no display in tests)."""

    instances: ClassVar[list["StubWindow"]] = []

    def __init__(self, title="relopush", fps=10.0):
        self.frames = []
        self.closed = False
        StubWindow.instances.append(self)

    def show(self, frame):
        self.frames.append(frame)

    def close(self):
        self.closed = True


@pytest.fixture
def stub_window(monkeypatch):
    StubWindow.instances = []
    monkeypatch.setattr(render.world, "FrameWindow", StubWindow)  # where the environments look it up
    return StubWindow


def push_scenario(gap_to_goal=0.4, ws=(0.0, 0.0, 4.0, 5.2)):
    """The robot touching a box with its bumper, the goal straight ahead."""
    robot = (1.0, 1.5, 0.0)
    box = (1.0 + SPEC.contact_offset(0.075), 1.5, 0.0)
    goal = (box[0] + gap_to_goal, 1.5, 0.0)
    return Scenario("ahead", Workspace(*ws), RobotStart(Pose(*robot)), (Box("b1", Pose(*box)),),
                    (Goal("b1", Pose(*goal)),))  # fmt: skip


def wall_scenario():
    """The robot 0.3 m from the east wall, heading at it; the box out of the way."""
    return Scenario("wall", Workspace(0.0, 0.0, 4.0, 5.2), RobotStart(Pose(3.3, 1.5, 0.0)),
                    (Box("b1", Pose(1.0, 4.0, 0.0)),), (Goal("b1", Pose(2.0, 4.0, 0.0)),))  # fmt: skip


# ------------------------------------------------------------------------------------------------ registration


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_registered_with_string_entry_points_and_json_kwargs(env_id):
    spec = gym.spec(env_id)
    assert isinstance(spec.entry_point, str)
    assert spec.entry_point.startswith("relopush_env.envs.")
    assert spec.vector_entry_point.startswith("relopush_env.envs.vector:")
    json.dumps(spec.kwargs)
    assert gym.envs.registration.EnvSpec.from_json(spec.to_json()) == spec  # Minari stores specs as JSON
    assert spec.max_episode_steps > 0
    assert relopush_env.__version__


def test_shipped_env_configs_equal_the_dataclass_defaults():
    assert PushEnv(config="push").config == PushEnvConfig()
    assert gym.make("relopush/PushOne-v0").unwrapped.config == PushOneConfig()
    assert gym.make("relopush/PushFew-v0").unwrapped.config == PushFewConfig()
    # The variants differ from PushFew-v0 in their one key.
    assert gym.make("relopush/PushFewDense-v0").unwrapped.config == PushFewConfig(reward_type="dense")
    curriculum = CurriculumConfig(window=20, promote_at=0.6)
    assert gym.make("relopush/PushFewCurriculum-v0").unwrapped.config == PushFewConfig(curriculum=curriculum)


@pytest.mark.parametrize("obs_type", OBS_TYPES)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers_pass_without_warnings(env_id, obs_type, stub_window):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, render_mode="rgb_array", obs_type=obs_type)
        # Made through the registry, so every declared render mode (human too, with the stub window) is checked.
        check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(env.unwrapped, warn=True, skip_render_check=False)
        env.close()
    assert stub_window.instances
    assert stub_window.instances[0].frames


# ------------------------------------------------------------------------------------------------ spaces


def test_action_map_and_its_inverse():
    env = gym.make("relopush/Push-v0").unwrapped
    env.reset(seed=0)
    assert env.action_to_command(np.array([1.0, 1.0])) == (SPEC.speed_forward, SPEC.steer_limit_free)
    assert env.action_to_command(np.array([-1.0, -1.0])) == (-SPEC.speed_reverse, -SPEC.steer_limit_free)
    assert env.action_to_command(np.array([3.0, -7.0])) == (SPEC.speed_forward, -SPEC.steer_limit_free)
    for speed, steer in [(0.28, 0.2), (-0.15, -0.1), (0.0, 0.0)]:
        assert env.action_to_command(env.command_to_action(speed, steer)) == pytest.approx((speed, steer))


def test_observation_layout_and_padding():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=4).unwrapped
    obs, info = env.reset(seed=0)
    sc = load_scenario(TWO_BOXES)
    assert obs["observation"].shape == (ROBOT_OBS + 4 * BOX_OBS,)
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (4 * SLOT,)
    assert all(v.dtype == np.float32 for v in obs.values())
    o = obs["observation"].astype(float)
    x, y, yaw = sc.robot.pose
    assert np.allclose(o[:6], [x, y, math.cos(yaw), math.sin(yaw), 0.0, 0.0], atol=1e-6)
    assert np.allclose(o[6:10], [0.0, 0.0, 4.0, 5.2])
    slots = o[ROBOT_OBS:].reshape(4, BOX_OBS)
    rel = relative(np.asarray(sc.robot.pose), sc.box_poses())
    for i, box in enumerate(sc.objects):
        k = 4 if box.is_square else 2
        bx, by, th = box.pose
        assert np.allclose(slots[i, :4], [bx, by, math.cos(k * th), math.sin(k * th)], atol=1e-6)
        assert np.allclose(slots[i, 4:6], rel[i, :2], atol=1e-6)
        assert np.allclose(slots[i, 6:], [0.0, 0.0, 0.0, 1.0])
    assert not slots[2:].any()
    goals = obs["desired_goal"].reshape(4, SLOT)
    assert np.allclose(goals[0, :2], sc.goals[0].pose[:2])
    assert goals[1, 4] == 2.0
    assert not goals[2:].any()
    assert not obs["achieved_goal"].reshape(4, SLOT)[2:].any()
    assert info["n_boxes"] == 2
    assert info["n_at_goal"] == 0
    assert not info["is_success"]


# ------------------------------------------------------------------------------------------------ reward


def test_compute_reward_is_vectorised_and_works_with_empty_info():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=4).unwrapped
    obs, _ = env.reset(seed=0)
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    assert env.compute_reward(ag, dg, {}) == -1.0
    assert env.compute_reward(ag, ag, {}) == 0.0  # a relabelled goal equal to what was achieved
    batch_a = np.stack([ag, ag, dg])
    batch_d = np.stack([dg, ag, dg])
    assert env.compute_reward(batch_a, batch_d, {}).tolist() == [-1.0, 0.0, 0.0]
    grid = env.compute_reward(np.stack([batch_a, batch_a]), np.stack([batch_d, batch_d]), {})
    assert grid.shape == (2, 3)
    # One of two boxes at its goal: half the sparse penalty.
    half = ag.copy()
    half[:SLOT] = dg[:SLOT]
    assert env.compute_reward(half, dg, {}) == -0.5


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("penalty", [0.0, 0.5])
def test_a_reward_of_zero_is_plus_zero_and_one_pair_gives_a_float(env_id, penalty):
    env = gym.make(env_id, failure_penalty=penalty).unwrapped
    obs, _ = env.reset(seed=0)
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    one = env.compute_reward(ag, ag, {"failure": False})
    assert type(one) is float
    assert math.copysign(1.0, one) == 1.0  # 0.0, not -0.0
    batch = env.compute_reward(np.stack([ag, ag]), np.stack([ag, dg]), {"failure": np.array([False, False])})
    assert isinstance(batch, np.ndarray)
    assert batch.shape == (2,)
    assert not np.signbit(batch[0])
    assert batch[1] < 0.0


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_a_step_with_every_box_at_its_goal_earns_plus_zero(reward_type):
    sc = push_scenario()
    delivered = sc.with_state(box_poses=sc.goal_poses())
    env = gym.make("relopush/Push-v0", reward_type=reward_type, failure_penalty=0.5, detailed_info=True)
    env.reset(seed=0, options={"scenario": delivered})
    _, reward, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated
    for value in (reward, info["reward_goal"], info["reward_failure"]):
        assert type(value) is float
        assert math.copysign(1.0, value) == 1.0


def test_symmetric_goal_orientation_counts_as_reached():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=2).unwrapped
    env.reset(seed=0)
    sc = load_scenario(TWO_BOXES)
    goals = sc.goal_poses()
    # Box a is a square (symmetric under pi/2), box b a 0.2 x 0.15 rectangle (under pi only).
    turned = goals + np.array([[0.0, 0.0, 0.5 * math.pi], [0.0, 0.0, math.pi]])
    rect_off = goals + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5 * math.pi]])
    opts = {"scenario": sc.with_state(box_poses=turned)}
    _, info = env.reset(options=opts)
    assert info["is_success"]
    _, info = env.reset(options={"scenario": sc.with_state(box_poses=rect_off)})
    assert not info["is_success"]
    assert info["n_at_goal"] == 1


def test_dense_reward_is_minus_the_mean_error_and_failure_penalty_comes_from_info():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=3, reward_type="dense", failure_penalty=2.0)
    env = env.unwrapped
    obs, _ = env.reset(seed=0)
    sc = load_scenario(TWO_BOXES)
    d = np.hypot(*(sc.box_poses()[:, :2] - sc.goal_poses()[:, :2]).T)
    from relopush_env.geometry import angle_diff_mod

    sym = np.array([b.symmetry for b in sc.objects])
    yaw = angle_diff_mod(sc.box_poses()[:, 2], sc.goal_poses()[:, 2], sym)
    expected = -(d + 0.1 * yaw).mean()
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    assert env.compute_reward(ag, dg, {"failure": False}) == pytest.approx(expected, abs=1e-5)
    assert env.compute_reward(ag, dg, {"failure": True}) == pytest.approx(expected - 2.0, abs=1e-5)
    # With a penalty the infos are needed: an empty one would silently drop the penalty of a failed step.
    with pytest.raises(EnvArgumentError, match=r"info\['failure'\]"):
        env.compute_reward(ag, dg, {})
    with pytest.raises(EnvArgumentError, match="without it"):
        env.compute_reward(np.stack([ag, ag]), np.stack([dg, dg]), np.array([{"failure": True}, {}], dtype=object))
    infos = np.array([{"failure": True}, {"failure": False}], dtype=object)
    assert env.compute_reward(np.stack([ag, ag]), np.stack([dg, dg]), infos) == pytest.approx(
        [expected - 2.0, expected], abs=1e-5
    )


# ------------------------------------------------------------------------------------------------ episodes


def test_pushing_the_box_to_its_goal_terminates_with_success():
    env = gym.make("relopush/Push-v0")
    _, info = env.reset(seed=0, options={"scenario": push_scenario()})
    assert info["scenario"] == "ahead"
    action = env.unwrapped.command_to_action(SPEC.speed_push, 0.0)
    for step in range(40):
        _, reward, terminated, truncated, info = env.step(action)
        assert info["bumper_box"] == 1 or step == 0
        if terminated:
            break
    assert terminated
    assert not truncated
    assert info["is_success"]
    assert reward == 0.0
    assert info["n_at_goal"] == 1
    box = env.unwrapped.world.box_poses()[0]
    assert abs(box[0] - (1.0 + SPEC.contact_offset(0.075) + 0.4)) <= 0.03


def test_wall_stop_is_a_failure_that_terminates_when_asked():
    env = gym.make("relopush/Push-v0", terminate_on_failure=True)
    env.reset(seed=0, options={"scenario": wall_scenario()})
    for _ in range(30):
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if terminated:
            break
    assert terminated
    assert info["failure"]
    assert info["stop"] == "robot_wall"
    assert info["robot_wall"]
    assert reward == -1.0
    assert not info["is_success"]


def test_wall_stop_without_termination_keeps_the_episode_and_charges_the_penalty():
    env = gym.make("relopush/Push-v0", terminate_on_failure=False, failure_penalty=0.5)
    env.reset(seed=0, options={"scenario": wall_scenario()})
    rewards, stops = [], []
    for _ in range(20):
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert not terminated
        rewards.append(reward)
        stops.append(info["stop"])
    assert "robot_wall" in stops
    assert {r for r, s in zip(rewards, stops, strict=True) if s} == {-1.5}
    assert {r for r, s in zip(rewards, stops, strict=True) if not s} == {-1.0}


def episode_return(env, action, seed=0):
    env.reset(seed=seed)
    total, steps, stops = 0.0, 0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        total += reward
        steps += 1
        stops += bool(info["stop"])
        if terminated or truncated:
            return total, steps, stops, terminated


def test_driving_into_a_wall_returns_no_more_than_standing_still_by_default():
    # The incentive of the defaults: a failure ends no episode, so an episode that hits a wall collects every
    # remaining negative reward. With terminate_on_failure the wall was the best return (the old default).
    for env_id in ("relopush/Push-v0", "relopush/PushFew-v0"):
        limit = 400 if env_id.endswith("Push-v0") else gym.spec(env_id).max_episode_steps
        throttle = episode_return(gym.make(env_id, max_episode_steps=limit), [1.0, 0.0])
        still = episode_return(gym.make(env_id, max_episode_steps=limit), [0.0, 0.0])
        assert throttle[2] > 0  # the car hit the wall
        assert throttle[:2] == still[:2] == (-float(limit), limit)
        assert not throttle[3]
        assert not still[3]
    ended = episode_return(gym.make("relopush/Push-v0", terminate_on_failure=True), [1.0, 0.0])
    assert ended[3]
    assert ended[0] == -ended[1] > -400


def test_detailed_info_holds_the_goal_errors_of_every_box_and_the_reward_terms():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=4, detailed_info=True, failure_penalty=0.5,
                   reward_type="dense")  # fmt: skip
    _, info = env.reset(seed=0)
    assert (info["reward_goal"], info["reward_failure"]) == (0.0, 0.0)
    rng = np.random.default_rng(1)
    failures = 0
    for action in np.repeat(rng.uniform(-1, 1, (12, 2)), 10, axis=0):
        _, reward, _, _, info = env.step(action.astype(np.float32))
        world = env.unwrapped.world
        boxes, goals = world.box_poses(), world.scenario.goal_poses()
        # An independent oracle: the distances and the orientation errors modulo each box's symmetry.
        dist = np.hypot(*(boxes[:, :2] - goals[:, :2]).T)
        sym = np.array([b.symmetry for b in world.scenario.objects])
        turn = np.mod(boxes[:, 2] - goals[:, 2], sym)
        yaw = np.minimum(turn, sym - turn)
        assert info["goal_dist"].shape == info["goal_yaw_error"].shape == (4,)
        assert np.allclose(info["goal_dist"][:2], dist, atol=1e-6)
        assert np.allclose(info["goal_yaw_error"][:2], yaw, atol=1e-5)
        assert not info["goal_dist"][2:].any()
        assert not info["goal_yaw_error"][2:].any()
        assert info["reward_goal"] == pytest.approx(-np.mean(dist + 0.1 * yaw), abs=1e-6)
        assert info["reward_failure"] == (-0.5 if info["failure"] else 0.0)
        assert info["reward_goal"] + info["reward_failure"] == reward
        failures += info["failure"]
    assert failures > 0
    # Off by default: the info of Push-v0 and PushOne-v0 keeps its keys.
    for env_id in ("relopush/Push-v0", "relopush/PushOne-v0"):
        plain = gym.make(env_id)
        assert "goal_dist" not in plain.reset(seed=0)[1]
        assert "reward_goal" not in plain.step(np.zeros(2, dtype=np.float32))[4]


def test_truncation_only_by_the_time_limit():
    env = gym.make("relopush/PushOne-v0", max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(5)]
    assert flags[:4] == [(False, False)] * 4
    assert flags[4] == (False, True)


# ------------------------------------------------------------------------------------------------ scenarios


def test_family_draws_from_np_random_and_a_fixed_instance_is_fixed():
    env = gym.make("relopush/Push-v0")
    names = [env.reset(seed=s)[1]["scenario"] for s in range(6)]
    assert len(set(names)) > 1
    assert all(n.startswith("boss-8#") for n in names)
    assert [env.reset(seed=s)[1]["scenario"] for s in range(6)] == names
    fixed = gym.make("relopush/Push-v0", scenario="boss-13#7")
    assert {fixed.reset(seed=s)[1]["scenario"] for s in range(3)} == {"boss-13#7"}
    assert fixed.reset(seed=0)[1]["n_boxes"] == 13


def test_reset_option_sets_the_scenario_of_one_episode():
    env = gym.make("relopush/Push-v0", scenario="boss-8#3")
    assert env.reset(seed=0, options={"scenario": "boss-13#2"})[1]["scenario"] == "boss-13#2"
    assert env.reset()[1]["scenario"] == "boss-8#3"
    as_dict = load_scenario(TWO_BOXES).to_dict()
    assert env.reset(options={"scenario": as_dict})[1]["n_boxes"] == 2
    with pytest.raises(ConfigError, match="unknown option 'scenari'"):
        env.reset(options={"scenari": "boss-8#0"})


def test_generated_instances_follow_the_generator_settings_and_the_seed():
    env = gym.make("relopush/Push-v0", scenario=None, generator={"n_boxes": 3, "clearance": 0.4}, max_boxes=5)
    obs, info = env.reset(seed=11)
    assert info["n_boxes"] == 3
    mask = obs["observation"][ROBOT_OBS:].reshape(5, BOX_OBS)[:, -1]
    assert mask.tolist() == [1, 1, 1, 0, 0]
    first = env.unwrapped.scenario
    assert env.reset(seed=11)[0]["desired_goal"].tolist() == obs["desired_goal"].tolist()
    assert env.reset(seed=12)[0]["desired_goal"].tolist() != obs["desired_goal"].tolist()
    assert first.problems() == ()


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"contol_hz": 5.0}, ConfigError, "contol_hz"),
        ({"control_hz": "fast"}, ConfigError, "control_hz.*fast"),
        ({"control_hz": 7.0}, ConfigError, "control_hz 7.0"),
        ({"reward_type": "shaped"}, ConfigError, "reward_type.*shaped"),
        ({"generator": {"n_boxs": 2}}, ConfigError, "n_boxs"),
        ({"sim": {"floor_friction": -1.0}}, ConfigError, "floor_friction.*-1.0"),
        ({"scenario": "boss-13", "max_boxes": 8}, ScenarioError, "max_boxes=8"),
        ({"scenario": "no-such-family"}, ScenarioError, "no-such-family"),
    ],
)
def test_bad_kwargs_raise_naming_the_key_and_value(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make("relopush/Push-v0", **kwargs)


def test_push_one_placements_are_as_configured():
    env = gym.make("relopush/PushOne-v0")
    cfg = env.unwrapped.config
    for seed in range(20):
        env.reset(seed=seed)
        sc = env.unwrapped.scenario
        assert sc.problems() == ()
        box, goal, robot = sc.box_poses()[0], sc.goal_poses()[0], np.asarray(sc.robot.pose)
        dist = math.hypot(*(goal[:2] - box[:2]))
        assert cfg.goal_distance[0] <= dist <= cfg.goal_distance[1]
        # The robot faces the box: the box lies ahead of it, roughly on its heading.
        rel = relative(robot, box)
        assert rel[0] > SPEC.front_overhang
        assert abs(math.atan2(rel[1], rel[0])) < cfg.robot_heading_noise + 0.2
    assert len({tuple(env.reset(seed=s)[0]["desired_goal"]) for s in range(5)}) == 5


# ------------------------------------------------------------------------------------------------ determinism


EPISODE_SCRIPT = """
import hashlib, json, sys
import gymnasium as gym
import numpy as np
import relopush_env

def run(env_id, seed, steps, kwargs="{}"):
    env = gym.make(env_id, **json.loads(kwargs))
    h = hashlib.sha256()
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        for key in sorted(obs):
            h.update(obs[key].tobytes())
        h.update(np.float64(reward).tobytes())
        if terminated or truncated:
            obs, _ = env.reset()
            h.update(b"reset")
    return h.hexdigest()

if __name__ == "__main__":
    print(run(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]))
"""


def run_episode_hash(env_id, seed, steps, kwargs="{}"):
    namespace: dict = {}
    exec(compile(EPISODE_SCRIPT, "<episode>", "exec"), namespace)
    return namespace["run"](env_id, seed, steps, kwargs)


@pytest.mark.parametrize(
    ("env_id", "steps", "kwargs"),
    [("relopush/Push-v0", 150, {}), ("relopush/PushOne-v0", 120, {}), ("relopush/PushFew-v0", 150, {}),
     ("relopush/PushFewCurriculum-v0", 150, {}), ("relopush/PushOne-v0", 120, {"obs_type": "pixels"}),
     ("relopush/PushFew-v0", 150, {"obs_type": "pixels_agent_pos"})],
)  # fmt: skip
def test_same_seed_and_actions_give_the_same_trajectory_in_a_fresh_process(env_id, steps, kwargs):
    kw = json.dumps(kwargs)
    here = run_episode_hash(env_id, 5, steps, kw)
    assert run_episode_hash(env_id, 5, steps, kw) == here
    assert run_episode_hash(env_id, 6, steps, kw) != here
    out = subprocess.run([sys.executable, "-c", EPISODE_SCRIPT, env_id, "5", str(steps), kw],
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert out.stdout.strip() == here


def test_sync_and_async_vector_envs_agree():
    def make():
        return gym.make("relopush/PushOne-v0")

    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(60, 2, 2)).astype(np.float32)
    results = []
    for cls in (gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv):
        envs = cls([make, make])
        obs, _ = envs.reset(seed=[3, 4])
        h = hashlib.sha256(obs["observation"].tobytes())
        for a in actions:
            obs, rewards, _, trunc, _ = envs.step(a)
            assert obs["observation"].shape == (2, ROBOT_OBS + BOX_OBS)
            h.update(obs["observation"].tobytes())
            h.update(rewards.tobytes())
            h.update(trunc.tobytes())
        envs.close()
        results.append(h.hexdigest())
    assert results[0] == results[1]


# ------------------------------------------------------------------------------------------------ pixel observations


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pixel_observations_hold_an_image_beside_the_goals(env_id):
    for obs_type, keys in (("pixels", {"pixels", "achieved_goal", "desired_goal"}),
                           ("pixels_agent_pos", {"pixels", "agent_pos", "achieved_goal", "desired_goal"})):  # fmt: skip
        env = gym.make(env_id, obs_type=obs_type)
        space = env.observation_space
        assert set(space.spaces) == keys
        assert space["pixels"] == gym.spaces.Box(0, 255, (96, 96, 3), np.uint8)
        obs, _ = env.reset(seed=1)
        for _ in range(3):
            assert set(obs) == keys
            assert obs["pixels"].dtype == np.uint8
            assert space.contains(obs)
            obs, *_ = env.step(np.array([1.0, 0.5], dtype=np.float32))
        if obs_type == "pixels_agent_pos":
            assert space["agent_pos"].shape == (AGENT_OBS,)
            assert obs["agent_pos"].dtype == np.float32


def run_steps(env_id, seed, actions, **kwargs):
    env = gym.make(env_id, **kwargs)
    out = [env.reset(seed=seed)]
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            out.append(env.reset())
    return out


@pytest.mark.parametrize("env_id", ["relopush/Push-v0", "relopush/PushOne-v0", "relopush/PushFewDense-v0"])
def test_pixel_observations_change_neither_goals_rewards_ends_nor_infos(env_id):
    actions = np.repeat(np.random.default_rng(4).uniform(-1, 1, (12, 2)).astype(np.float32), 8, axis=0)
    kwargs = {"max_episode_steps": 40}
    state = run_steps(env_id, 3, actions, **kwargs)
    pixels = run_steps(env_id, 3, actions, obs_type="pixels_agent_pos", **kwargs)
    assert len(state) == len(pixels)
    assert sum(len(r) == 2 for r in state) >= 3  # resets after ends
    for a, b in zip(state, pixels, strict=True):
        obs_a, obs_b = a[0], b[0]
        for key in ("achieved_goal", "desired_goal"):
            assert obs_a[key].tobytes() == obs_b[key].tobytes()
        assert obs_b["agent_pos"].tobytes() == obs_a["observation"][:AGENT_OBS].tobytes()
        assert json.dumps(a[1:], sort_keys=True, default=repr) == json.dumps(b[1:], sort_keys=True, default=repr)


def test_the_image_shows_the_robot_and_the_box_where_they_are():
    env = gym.make("relopush/PushOne-v0", obs_type="pixels", observation_width=160, observation_height=120)
    obs, _ = env.reset(seed=2)
    assert obs["pixels"].shape == (120, 160, 3)
    for _ in range(4):
        base = env.unwrapped
        view = base.raster.view
        world = base.world
        body = SPEC.footprint.centers(world.robot_pose)
        box = world.box_poses()[0]
        grey, blue = render.blend(render.ROBOT_COLOUR, ROBOT_ALPHA), render.rgb(render.box_colour(0))
        for point, colour in ((body, grey), (box[:2], blue)):
            col, row = view.to_image(point).astype(int)
            assert tuple(obs["pixels"][row, col]) == colour
        obs, *_ = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert gym.make("relopush/PushOne-v0").unwrapped.raster is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"obs_type": "image"}, "obs_type.*image"),
        ({"obs_type": "pixels", "observation_width": 8}, "observation_width.*8"),
        ({"observation_height": 4096}, "observation_height.*4096"),
        ({"observation_width": 96.5}, "observation_width.*96.5"),
        ({"observation_height": "big"}, "observation_height.*big"),
    ],
)
def test_bad_observation_settings_are_refused_naming_the_key(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        gym.make("relopush/PushOne-v0", **kwargs)
    with pytest.raises(ConfigError, match=match.split(".")[0]):
        PushOneConfig(**{k: v for k, v in kwargs.items()})


# ------------------------------------------------------------------------------------------------ rendering


def test_rgb_array_frames():
    env = gym.make("relopush/Push-v0", render_mode="rgb_array", scenario="boss-8#0", render_scale=50.0)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8
    assert frame.shape == (round(5.72 * 50), round(4.52 * 50), 3)
    # The robot body (grey) is drawn at its pose: rear axle (0.5, 0.4) -> body centre 0.1275 m ahead.
    x, y = 0.5 + 0.1275, 0.4
    u, v = round((x + 0.26) * 50), round((5.2 + 0.26 - y) * 50)
    assert tuple(frame[v, u]) == render.blend(render.ROBOT_COLOUR, 0.6)
    env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert not np.array_equal(env.render(), frame)


def test_human_mode_shows_every_step_and_closes(stub_window):
    env = gym.make("relopush/PushOne-v0", render_mode="human")
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    env.step(np.zeros(2, dtype=np.float32))
    (window,) = stub_window.instances
    assert len(window.frames) == 3
    assert window.frames[0].ndim == 3
    env.close()
    assert window.closed


def test_render_without_a_mode_warns():
    env = gym.make("relopush/PushOne-v0").unwrapped
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_human_window_needs_a_display():
    with pytest.raises(relopush_env.errors.RelopushError, match="display"):
        render.FrameWindow()


def test_import_registers_without_heavy_imports():
    code = (
        "import sys, relopush_env, gymnasium as gym; "
        "print('relopush/Push-v0' in gym.registry, 'torch' in sys.modules, 'pymunk' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "False", "False"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_draws_only_from_its_own_generator(env_id):
    import random

    np.random.seed(123)  # noqa: NPY002  (the legacy global state must stay untouched)
    random.seed(123)
    legacy, stdlib = np.random.get_state()[1].copy(), random.getstate()  # noqa: NPY002
    env = gym.make(env_id, **({"scenario": None} if env_id.endswith("Push-v0") else {}))
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(10):
            env.step(np.array([0.5, 0.3], dtype=np.float32))
    assert np.array_equal(np.random.get_state()[1], legacy)  # noqa: NPY002
    assert random.getstate() == stdlib


# ------------------------------------------------------------------------------------------------ bad input, copies


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array([np.nan, 0.0], dtype=np.float32), "finite"),
        (np.array([0.5, np.inf]), "finite"),
        (np.zeros(3, dtype=np.float32), r"shape \(2,\).*got shape \(3,\)"),
        (np.zeros((1, 2), dtype=np.float32), r"shape \(2,\).*got shape \(1, 2\)"),
        ("fast", r"two numbers"),
    ],
)
def test_bad_actions_are_refused_and_leave_the_world_unchanged(action, match):
    env = gym.make("relopush/Push-v0", scenario="boss-8#0")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.3], dtype=np.float32))
    world = env.unwrapped.world
    before = world.snapshot()
    with pytest.raises(EnvArgumentError, match=match):
        env.step(action)
    after = world.snapshot()
    assert after.time == before.time
    assert np.array_equal(after.robot_pose, before.robot_pose)
    assert np.array_equal(after.box_poses, before.box_poses)
    obs, *_ = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert env.observation_space.contains(obs)


def test_compute_reward_refuses_goal_vectors_of_the_wrong_length():
    env = gym.make("relopush/Push-v0", scenario=TWO_BOXES, max_boxes=4).unwrapped
    obs, _ = env.reset(seed=0)
    ag, dg = obs["achieved_goal"], obs["desired_goal"]
    with pytest.raises(EnvArgumentError, match="dimension of 20"):
        env.compute_reward(ag[:10], dg[:10], {})
    with pytest.raises(EnvArgumentError, match="same shape"):
        env.compute_reward(np.stack([ag, ag]), dg, {})


def test_push_one_refuses_a_workspace_too_small_for_its_box_and_robot():
    with pytest.raises(ConfigError, match=r"workspace \[0.0, 0.0, 0.5, 0.5\] is too small"):
        gym.make("relopush/PushOne-v0", workspace=[0.0, 0.0, 0.5, 0.5])
    env = gym.make("relopush/PushOne-v0", workspace=[0.0, 0.0, 0.9, 0.9])
    with pytest.raises(ScenarioError, match="no placement"):
        env.reset(seed=0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_pickles_after_a_reset_and_steps_on(env_id):
    import copy
    import pickle

    env = gym.make(env_id)
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.array([0.8, 0.2], dtype=np.float32))
    for twin in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert twin.unwrapped.scenario.name == env.unwrapped.scenario.name
        assert np.array_equal(twin.unwrapped.world.robot_pose, env.unwrapped.world.robot_pose)
        obs, *_ = twin.step(np.array([0.8, 0.2], dtype=np.float32))
        assert twin.observation_space.contains(obs)
    mine, *_ = env.step(np.array([0.8, 0.2], dtype=np.float32))
    # The copy continues from the same state with cold solver caches: close, not bit for bit (relopush_env.sim).
    assert np.allclose(obs["observation"], mine["observation"], atol=1e-3)


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_step_reward_is_compute_reward_of_the_step_bit_for_bit(reward_type):
    # What hindsight relabelling relies on: compute_reward of the stored goals and infos gives the step's reward.
    env = gym.make("relopush/Push-v0", terminate_on_failure=False, failure_penalty=0.5, reward_type=reward_type)
    env.reset(seed=2, options={"scenario": wall_scenario()})
    rng = np.random.default_rng(2)
    failures = 0
    # Into the east wall first, then random actions held for 1.5 s each.
    actions = np.concatenate([np.tile([1.0, 0.0], (10, 1)), np.repeat(rng.uniform(-1, 1, (8, 2)), 15, axis=0)])
    for action in actions:
        obs, reward, _, _, info = env.step(action)
        again = env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert float(again) == reward
        failures += info["failure"]
    assert failures > 0


def test_a_subclass_reward_is_the_step_reward():
    class Shaped(PushEnv):
        def compute_reward(self, achieved_goal, desired_goal, info):
            return np.asarray(-7.0)

    env = Shaped(scenario="boss-8#0")
    env.reset(seed=0)
    assert env.step(np.zeros(2, dtype=np.float32))[1] == -7.0


@pytest.mark.parametrize("env_id", ["relopush/Push-v0", "relopush/PushOne-v0", "relopush/PushFew-v0"])
def test_box_slots_are_bounded_before_anything_is_allocated(env_id):
    from relopush_env.envs.push import MAX_BOXES
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError, match=rf"max_boxes must be an integer in \[1, {MAX_BOXES}\], got 100000000"):
        gym.make(env_id, max_boxes=10**8)
