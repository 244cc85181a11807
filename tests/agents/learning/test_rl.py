import json

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA

from agents.learning.policies import load_policy
from agents.learning.rl import SacHerConfig, evaluate_success, make_sac_her, reference_policies, train_sac_her
from relopush_env.errors import ConfigError

# PushOne with the robot aligned behind the box and the goal straight ahead: driving straight always succeeds.
ALIGNED = {"goal_spread": 0.0, "robot_heading_noise": 0.0, "robot_offset": 0.0}


def test_evaluate_success_of_scripted_policies():
    straight = evaluate_success(lambda o: np.array([0.8, 0.0], np.float32), "relopush/PushOne-v0", ALIGNED, 10)
    assert straight.success_rate == 1.0
    assert straight.mean_length < 50
    assert -50 < straight.mean_return < 0
    still = evaluate_success(lambda o: np.zeros(2, np.float32), "relopush/PushOne-v0", ALIGNED, 5)
    assert still.success_rate == 0.0
    assert still.mean_return == -50.0
    assert still.episodes == 5


def test_success_is_also_counted_by_box_count():
    # Standing still succeeds exactly in the episodes whose boxes all start within the tolerance of their goals.
    kwargs = {"goal_tol_xy": 0.6}
    env = gym.make("relopush/PushFew-v0", **kwargs)
    expected = {}
    for i in range(30):
        info = env.reset(seed=100 + i)[1]
        expected.setdefault(info["n_boxes"], []).append(bool(info["goal_dist"].max() <= 0.6))
    still = evaluate_success(lambda o: np.zeros(2, np.float32), "relopush/PushFew-v0", kwargs, 30, seed=100)
    assert still.success_by_boxes == tuple((n, sum(v) / len(v)) for n, v in sorted(expected.items()))
    assert [n for n, _ in still.success_by_boxes] == [1, 2, 3]
    assert 0.0 < still.success_rate < 1.0
    assert still.success_rate == sum(sum(v) for v in expected.values()) / 30


def test_curriculum_training_is_evaluated_on_a_fixed_task(tmp_path):
    small = {"total_steps": 80, "learning_starts": 40, "batch_size": 16, "buffer_size": 1000, "net_arch": (16, 16),
             "eval_every": 40, "eval_episodes": 3}  # fmt: skip
    moving = SacHerConfig(env_id="relopush/PushFewCurriculum-v0", **small)
    with pytest.raises(ConfigError, match=r"curriculum.*eval_env_id"):
        train_sac_her(moving)
    # A tolerance every placement meets: each episode succeeds at its first step, so the curriculum moves.
    easy = {"goal_tol_xy": 2.0, "curriculum": {"window": 2, "promote_at": 1.0}}
    cfg = SacHerConfig(env_id="relopush/PushFewCurriculum-v0", env_kwargs=easy, eval_env_id="relopush/PushFew-v0",
                       eval_env_kwargs={"n_boxes": [2, 2]}, **small)  # fmt: skip
    result = train_sac_her(cfg, tmp_path)
    assert [p.level for p in result.curve] == [1, 3, 3]
    assert all(p.evaluation.success_by_boxes == ((2, 0.0),) for p in result.curve)
    lines = result.curve_csv.read_text().splitlines()
    assert [line.split(",")[-2:] for line in lines[1:]] == [["1", "2:0.000"], ["3", "2:0.000"], ["3", "2:0.000"]]
    assert json.loads((tmp_path / "config.json").read_text())["eval_env_kwargs"] == {"n_boxes": [2, 2]}


def test_bad_training_settings_name_the_key():
    with pytest.raises(ConfigError, match="gamma"):
        SacHerConfig(gamma=1.5)
    with pytest.raises(ConfigError, match="net_arch"):
        SacHerConfig(net_arch=())


def test_short_training_writes_the_curve_and_a_loadable_model(tmp_path):
    cfg = SacHerConfig(total_steps=120, learning_starts=50, batch_size=16, buffer_size=1000, net_arch=(16, 16),
                       eval_every=60, eval_episodes=2)  # fmt: skip
    seen = []
    result = train_sac_her(cfg, tmp_path, progress=seen.append)
    assert [p.steps for p in result.curve] == [0, 60, 120]
    assert seen == list(result.curve)
    lines = result.curve_csv.read_text().splitlines()
    assert lines[0] == "steps,wall_s,success_rate,mean_return,mean_length,episodes,level,success_by_boxes"
    assert lines[1].endswith(",2,,1:0.000")  # PushOne: no curriculum, one box
    assert len(lines) == 4
    assert result.curve_png.stat().st_size > 0
    assert json.loads((tmp_path / "config.json").read_text())["total_steps"] == 120
    from scripts.cli import main

    assert main(["train-sac", "--evaluate", str(result.model_path), "--eval-episodes", "1"]) == 0
    model = load_policy("sac", result.model_path)
    assert model.num_timesteps == 120
    assert evaluate_success(lambda o: model.predict(o, deterministic=True)[0], "relopush/PushOne-v0", {}, 1).episodes


def test_egocentric_features_are_the_goals_in_the_robot_frame():
    import gymnasium as gym
    import torch

    import agents.learning.rl
    from relopush_env.geometry import relative
    from relopush_env.scenario import load_scenario

    extractor_class = agents.learning.rl.EgocentricExtractor
    assert extractor_class.__module__ == "agents.learning.rl"
    env = gym.make("relopush/Push-v0", scenario=str(DATA / "two_boxes.yaml"), max_boxes=3)
    obs, _ = env.reset(seed=0)
    extractor = extractor_class(env.observation_space)
    features = extractor({k: torch.as_tensor(v[None]) for k, v in obs.items()})[0].numpy()
    n_obs, n_goal = obs["observation"].size, obs["desired_goal"].size
    assert features.shape == (extractor.features_dim,)
    assert np.array_equal(features[:n_obs], obs["observation"])
    ego = features[n_obs + 2 * n_goal :].reshape(3, 4)
    sc = load_scenario(str(DATA / "two_boxes.yaml"))
    robot = np.asarray(sc.robot.pose)
    goals, boxes = sc.goal_poses(), sc.box_poses()
    assert np.allclose(ego[:2, :2], relative(robot, goals)[:, :2], atol=1e-5)
    offset = goals[:, :2] - boxes[:, :2]
    c, s = np.cos(robot[2]), np.sin(robot[2])
    assert np.allclose(
        ego[:2, 2:], np.stack([c * offset[:, 0] + s * offset[:, 1], c * offset[:, 1] - s * offset[:, 0]], 1), atol=1e-5
    )
    assert not ego[2].any()


def test_reference_policies_order_as_expected():
    rates = {
        name: evaluate_success(policy, "relopush/PushOne-v0", {}, 12, seed=500).success_rate
        for name, policy in reference_policies(seed=0).items()
    }
    assert rates["random"] == 0.0
    assert rates["straight"] < rates["steer-to-goal"]
    assert rates["steer-to-goal"] >= 0.8
    aligned = evaluate_success(reference_policies()["steer-to-goal"], "relopush/PushOne-v0", ALIGNED, 10)
    assert aligned.success_rate == 1.0


def test_the_egocentric_features_refuse_pixel_observations_in_one_line():
    env = gym.make("relopush/PushOne-v0", obs_type="pixels")
    with pytest.raises(ConfigError, match=r"'observation', which pixel observations have not \(keys \['achieved"):
        make_sac_her(env, SacHerConfig())
