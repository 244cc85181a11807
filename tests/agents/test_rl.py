import json

import numpy as np
import pytest

from agents.rl import SacHerConfig, evaluate_success, load_sac_her, train_sac_her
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
    model = load_sac_her(result.model_path)
    assert model.num_timesteps == 120
    assert evaluate_success(lambda o: model.predict(o, deterministic=True)[0], "relopush/PushOne-v0", {}, 1).episodes
