"""Expert demonstrations as Minari datasets: recorded steps replay bit for bit, plans validate, runs resume."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import DATA, assert_valid, twin_scenarios

pytest.importorskip("minari")
pytest.importorskip("h5py")

import minari

from agents.demos import (
    EVAL_SEEDS_FROM,
    MINARI_DIR,
    NO_ACTION,
    ROLES,
    easiest_goal_yaw,
    episode_metadata,
    goal_yaws,
    load_demos,
    load_push_one_expert_config,
    push_one_tasks,
    push_tasks,
    replay_episode,
)
from planner.plans import Plan
from relopush_env.errors import RelopushError
from relopush_env.geometry import Pose, angle_diff_mod
from relopush_env.scenario import Box, Goal, RobotStart, Scenario, Workspace
from scripts.cli import main
from scripts.demos import record_demos

EPISODES = 3


@pytest.fixture(scope="module")
def push_one_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("push_one")
    argv = ["demos", "--env", "relopush/PushOne-v0", "--episodes", str(EPISODES), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def push_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("push")
    outcome = record_demos(push_tasks([str(DATA / "straight_push.json")]), out)
    assert outcome.episodes == 1
    return out


def replay_independently(dataset, episode):
    """The dataset check without agents.demos: the recorded reset, then the actions, observation by observation."""
    meta = next(iter(dataset.storage.get_episode_metadata([episode.id])))
    env = dataset.recover_environment()
    try:
        obs, _ = env.reset(seed=int(meta["seed"]), options=meta.get("options"))
        mismatches = []
        for t in range(len(episode.actions) + 1):
            if t:
                obs, *_ = env.step(episode.actions[t - 1])
            for key, values in episode.observations.items():
                if obs[key].dtype != values.dtype or obs[key].tobytes() != values[t].tobytes():
                    mismatches.append((t, key))
        return mismatches
    finally:
        env.close()


def test_push_one_episodes_replay_bit_for_bit(push_one_dir, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(push_one_dir / MINARI_DIR))
    dataset = minari.load_dataset("relopush/push-one-expert-v0")
    assert dataset.total_episodes == EPISODES
    assert dataset.spec.env_spec.id == "relopush/PushOne-v0"
    seeds = []
    for episode in dataset.iterate_episodes():
        assert replay_independently(dataset, episode) == []
        meta = next(iter(dataset.storage.get_episode_metadata([episode.id])))
        seeds.append(int(meta["seed"]))
        assert "options" not in meta  # the placement comes from the seed alone
    assert seeds == list(range(EPISODES))


def test_push_episodes_replay_bit_for_bit_from_the_reset_target(push_dir):
    dataset = load_demos(push_dir)
    assert dataset.spec.env_spec.kwargs == {"scenario": None, "max_boxes": 16}
    (episode,) = list(dataset.iterate_episodes())
    meta = episode_metadata(dataset, episode.id)
    assert meta["options"] == {"scenario": str((DATA / "straight_push.json").resolve())}
    assert meta["success"]
    assert replay_independently(dataset, episode) == []
    assert replay_episode(dataset, episode) == -1


def test_pixel_observations_are_recorded_as_uint8_images_and_replay_bit_for_bit(tmp_path):
    # Small images, two episodes: the dataset stays tiny.
    kwargs = {"obs_type": "pixels_agent_pos", "observation_width": 40, "observation_height": 32}
    argv = ["demos", "--env", "relopush/PushOne-v0", "--episodes", "2", "--env-kwargs", json.dumps(kwargs),
            "--out", str(tmp_path), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    dataset = load_demos(tmp_path)
    assert dataset.spec.env_spec.kwargs == kwargs
    image_space = dataset.observation_space["pixels"]
    assert (image_space.dtype, image_space.shape) == (np.uint8, (32, 40, 3))
    assert (image_space.low.min(), image_space.high.max()) == (0, 255)
    assert set(dataset.observation_space.spaces) == {"pixels", "agent_pos", "achieved_goal", "desired_goal"}
    env = dataset.recover_environment()
    assert env.unwrapped.config.obs_type == "pixels_agent_pos"
    env.close()
    episodes = list(dataset.iterate_episodes())
    assert len(episodes) == 2
    for episode in episodes:
        images = episode.observations["pixels"]
        assert images.dtype == np.uint8
        assert images.shape == (len(episode.actions) + 1, 32, 40, 3)
        assert len({frame.tobytes() for frame in images}) > 1  # the robot moves in the pictures
        assert replay_independently(dataset, episode) == []
        assert replay_episode(dataset, episode) == -1


def test_environment_keywords_the_tasks_set_or_the_environment_refuses_are_one_line_errors():
    from relopush_env.errors import ConfigError

    with pytest.raises(ConfigError, match=r"\['max_boxes'\] are set by the tasks"):
        push_tasks([str(DATA / "straight_push.json")], env_kwargs={"max_boxes": 4})
    with pytest.raises(ConfigError, match=r"obs_type.*picture"):
        push_one_tasks(1, env_kwargs={"obs_type": "picture"})
    assert push_one_tasks(1, env_kwargs={"obs_type": "pixels"})[0].env_kwargs == {"obs_type": "pixels"}


def test_a_changed_action_is_caught_by_the_replay(push_one_dir):
    dataset = load_demos(push_one_dir)
    episode = next(iter(dataset.iterate_episodes()))
    actions = episode.actions.copy()
    actions[3, 1] = -actions[3, 1] if actions[3, 1] else 0.5
    changed = replace(episode, actions=actions)
    assert replay_independently(dataset, changed)[0][0] == 4
    assert replay_episode(dataset, changed) == 4


def test_steps_are_what_the_environment_returned(push_one_dir):
    dataset = load_demos(push_one_dir)
    env = dataset.recover_environment()
    for episode in dataset.iterate_episodes():
        meta = episode_metadata(dataset, episode.id)
        n = len(episode.actions)
        assert all(len(v) == n + 1 for v in episode.observations.values())
        assert len(episode.rewards) == len(episode.terminations) == len(episode.truncations) == n
        assert set(episode.infos) == {"is_success", "plan", "step", "role"}
        assert all(v.shape == (n + 1,) for v in episode.infos.values())
        assert episode.infos["plan"][0] == episode.infos["step"][0] == episode.infos["role"][0] == NO_ACTION
        roles = {ROLES[r] for r in episode.infos["role"][1:]}
        assert roles <= {"transit", "delivery", "retreat", "settle", "return"}
        assert "delivery" in roles
        # Nothing after the end: only the last step may end the episode.
        assert not episode.terminations[:-1].any()
        assert not episode.truncations[:-1].any()
        ended = bool(episode.terminations[-1] or episode.truncations[-1])
        assert meta["success"] == bool(episode.infos["is_success"][-1]) == bool(episode.terminations[-1])
        assert ended or meta["end"] in ("drift", "stalled", "")
        # Rewards are the environment's: recomputed from the recorded goals.
        expected = env.unwrapped.compute_reward(
            episode.observations["achieved_goal"][1:], episode.observations["desired_goal"][1:], {}
        )
        np.testing.assert_array_equal(episode.rewards, expected)
    env.close()


def test_each_episode_keeps_its_instance_scenario_and_a_valid_plan(push_one_dir):
    dataset = load_demos(push_one_dir)
    for episode in dataset.iterate_episodes():
        meta = episode_metadata(dataset, episode.id)
        assert meta["instance"] == f"push-one@{meta['seed']}"
        scenario = Scenario.from_dict(meta["scenario"])
        planning = Scenario.from_dict(meta["planning_scenario"])
        plan = Plan.from_dict(meta["plan"])
        assert_valid(planning, plan)
        # The planner got the episode's scenario with only the goal orientation changed (PushOne's goal is a point).
        assert planning.objects == scenario.objects
        assert planning.robot == scenario.robot
        assert planning.goals[0].pose[:2] == scenario.goals[0].pose[:2]
        config = load_push_one_expert_config()
        assert planning.goals[0].pose[2] in goal_yaws(scenario, config.yaw_samples)[: config.yaw_tries]
        # The episode starts where the scenario does.
        np.testing.assert_allclose(episode.observations["observation"][0, :2], scenario.robot.pose[:2], atol=1e-6)


def one_box(goal_xy, box_yaw=0.0, robot_yaw=0.0):
    return Scenario(
        "one",
        Workspace(0.0, 0.0, 4.0, 4.0),
        RobotStart(Pose(1.0, 2.0, robot_yaw), "mushr"),
        (Box("b1", Pose(1.6, 2.0, box_yaw), (0.15, 0.15)),),
        (Goal("b1", Pose(goal_xy[0], goal_xy[1], 1.0)),),
    )


def test_the_easiest_goal_orientation_of_a_goal_straight_ahead_is_the_box_not_turning():
    # Every Dubins push is at least as long as the straight one to a goal ahead of the face (module docstring), so
    # the box keeps its orientation, modulo its symmetry; the robot faces side 0 here, then side 1 (quarter turn).
    assert easiest_goal_yaw(one_box((2.3, 2.0)), 90) == pytest.approx(0.0, abs=1e-12)
    yaw = easiest_goal_yaw(one_box((1.6, 2.7), box_yaw=0.0, robot_yaw=math.pi / 2), 90)
    assert float(angle_diff_mod(yaw, 0.0, math.pi / 2)) == pytest.approx(0.0, abs=1e-12)


def test_a_goal_off_to_the_left_turns_the_box_left():
    yaw = easiest_goal_yaw(one_box((2.3, 2.25)), 360)
    assert 0.05 < yaw < 0.9


def test_orientations_that_put_the_robot_outside_the_room_come_last():
    # The straight push would end with the robot's rear (1.85 - 0.12 m) beyond a wall at x = 1.8: the easiest
    # orientation is then one whose push ends with the robot turned away from that wall.
    sc = replace(one_box((2.3, 2.0)), workspace=Workspace(1.8, 0.0, 4.0, 4.0))
    ranked = goal_yaws(sc, 8)
    assert sorted(ranked) == sorted(goal_yaws(one_box((2.3, 2.0)), 8))
    assert goal_yaws(one_box((2.3, 2.0)), 8)[0] == 0.0
    assert ranked[0] != 0.0


def test_a_rerun_skips_recorded_episodes_and_extends_the_dataset(push_one_dir):
    outcome = record_demos(push_one_tasks(EPISODES), push_one_dir)
    assert (outcome.recorded, outcome.skipped, outcome.episodes) == (0, EPISODES, EPISODES)
    first = [ep.actions for ep in load_demos(push_one_dir).iterate_episodes()]
    outcome = record_demos(push_one_tasks(EPISODES + 1), push_one_dir)
    assert (outcome.recorded, outcome.skipped, outcome.episodes) == (1, EPISODES, EPISODES + 1)
    again = [ep.actions for ep in load_demos(push_one_dir).iterate_episodes()]
    assert len(again) == EPISODES + 1
    for a, b in zip(first, again, strict=False):
        np.testing.assert_array_equal(a, b)
    assert not [p for p in push_one_dir.iterdir() if p.name.startswith(".minari")]


def test_an_interrupted_run_leaves_no_dataset_and_resumes(tmp_path):
    tasks = push_one_tasks(2, first_seed=10)

    def interrupt(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        record_demos(tasks, tmp_path, progress=interrupt)
    assert not (tmp_path / MINARI_DIR).exists()
    assert sorted(p.name for p in (tmp_path / "episodes").iterdir()) == ["seed-0000010.json", "seed-0000010.npz"]
    with pytest.raises(RelopushError, match="no demonstrations dataset"):
        load_demos(tmp_path)
    outcome = record_demos(tasks, tmp_path)
    assert (outcome.recorded, outcome.skipped, outcome.episodes) == (1, 1, 2)
    assert [episode_metadata(load_demos(tmp_path), i)["seed"] for i in range(2)] == [10, 11]


def test_a_folder_recorded_with_other_settings_is_refused(push_one_dir):
    config = load_push_one_expert_config(yaw_samples=12)
    with pytest.raises(RelopushError, match="other settings"):
        record_demos(push_one_tasks(EPISODES, config=config), push_one_dir)


def test_evaluation_seeds_are_refused():
    with pytest.raises(RelopushError, match="evaluation"):
        push_one_tasks(2, first_seed=EVAL_SEEDS_FROM - 1)
    push_one_tasks(1, first_seed=EVAL_SEEDS_FROM - 1)


def test_bad_command_lines_are_one_line_errors(tmp_path, capsys):
    cases = [
        ["--env", "relopush/PushOne-v0", "--suite", "boss-8#0"],
        ["--env", "relopush/Push-v0", "--episodes", "2"],
        ["--env", "relopush/Other-v0", "--episodes", "2"],
        ["--env", "relopush/PushOne-v0", "--episodes", "2", "--dataset-id", "no-namespace"],
        ["--env", "relopush/PushOne-v0", "--episodes", "2", "--env-kwargs", '{"obs_type": "rgb"}'],
    ]
    for extra in cases:
        assert main(["demos", *extra, "--out", str(tmp_path / "x"), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert err[0].startswith("relopush: error: "), err
    assert not (tmp_path / "x" / "index.csv").exists()


def test_an_output_path_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "file"
    target.write_text("keep\n")
    with pytest.raises(RelopushError, match="not a folder"):
        record_demos(push_one_tasks(1), target)
    assert target.read_text() == "keep\n"


def test_episode_files_hold_the_plan_json(push_dir):
    (meta_file,) = sorted(Path(push_dir, "episodes").glob("*.json"))
    meta = json.loads(meta_file.read_text())
    plan = Plan.from_dict(meta["plan"])
    assert_valid(Scenario.from_dict(meta["planning_scenario"]), plan)
    assert meta["instance"] == "straight-push"


def test_two_instances_that_would_record_one_episode_file_are_refused_before_recording(tmp_path):
    with pytest.raises(RelopushError, match=r"'straight 0' and 'straight_0' would record one episode \(straight_0\)"):
        push_tasks(twin_scenarios(tmp_path, "straight 0"))


def test_a_dataset_folder_that_is_a_symbolic_link_is_refused_before_recording(tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / MINARI_DIR).symlink_to(tmp_path / "elsewhere")
    with pytest.raises(RelopushError, match=r"minari: is a symbolic link; refusing to replace it"):
        record_demos(push_one_tasks(1), tmp_path)
    assert (tmp_path / MINARI_DIR).is_symlink()
    assert not (tmp_path / "index.csv").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_an_edited_planner_file_records_other_episodes(tmp_path):
    from agents.control.expert import load_expert_config

    mine = tmp_path / "mine.yaml"
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: dfs\nprerelocation: {mode: straight}\n")
    expert = replace(load_expert_config(), planner=str(mine))
    (task,) = push_tasks([str(DATA / "straight_push.json")], expert=expert)
    before = task.digest()
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: greedy\nprerelocation: {mode: straight}\n")
    assert task.digest() != before


def test_a_damaged_episode_file_is_named(push_dir, tmp_path):
    import shutil

    from agents.demos import load_episode

    folder = shutil.copytree(Path(push_dir) / "episodes", tmp_path / "episodes")
    (meta_file,) = folder.glob("*.json")
    meta_file.write_text('{"trunc')
    with pytest.raises(RelopushError, match=rf"^{meta_file}: cannot read the episode"):
        load_episode(folder, meta_file.stem)
    meta_file.write_text("[1]")
    with pytest.raises(RelopushError, match=rf"^{meta_file}: cannot read the episode \(not a JSON object\)"):
        load_episode(folder, meta_file.stem)
    shutil.copy(Path(push_dir) / "episodes" / meta_file.name, meta_file)
    npz = meta_file.with_suffix(".npz")
    npz.write_bytes(npz.read_bytes()[:100])
    with pytest.raises(RelopushError, match=rf"^{npz}: cannot read the episode"):
        load_episode(folder, meta_file.stem)
