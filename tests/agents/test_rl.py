import json

import numpy as np
import pytest

from agents.rl import SacHerConfig, evaluate_success, load_sac_her, reference_policies, train_sac_her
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
    assert lines[0] == "steps,wall_s,success_rate,mean_return,mean_length,episodes"
    assert len(lines) == 4
    assert result.curve_png.stat().st_size > 0
    assert json.loads((tmp_path / "config.json").read_text())["total_steps"] == 120
    from scripts.train_pushone import main

    assert main(["--evaluate", str(result.model_path), "--eval-episodes", "1"]) == 0
    model = load_sac_her(result.model_path)
    assert model.num_timesteps == 120
    assert evaluate_success(lambda o: model.predict(o, deterministic=True)[0], "relopush/PushOne-v0", {}, 1).episodes


def test_egocentric_features_are_the_goals_in_the_robot_frame():
    import gymnasium as gym
    import torch

    import agents.rl
    from relopush_env.geometry import relative
    from relopush_env.scenario import load_scenario

    extractor_class = agents.rl.EgocentricExtractor
    assert extractor_class.__module__ == "agents.rl"
    env = gym.make("relopush/Push-v0", scenario="tests/data/two_boxes.yaml", max_boxes=3)
    obs, _ = env.reset(seed=0)
    extractor = extractor_class(env.observation_space)
    features = extractor({k: torch.as_tensor(v[None]) for k, v in obs.items()})[0].numpy()
    n_obs, n_goal = obs["observation"].size, obs["desired_goal"].size
    assert features.shape == (extractor.features_dim,)
    assert np.array_equal(features[:n_obs], obs["observation"])
    ego = features[n_obs + 2 * n_goal :].reshape(3, 4)
    sc = load_scenario("tests/data/two_boxes.yaml")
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


def test_train_script_prints_the_baselines(capsys):
    from scripts.train_pushone import main

    assert main(["--baselines", "--eval-episodes", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == ["random", "straight", "steer-to-goal"]
