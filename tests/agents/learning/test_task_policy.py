"""MaskablePPO on relopush/Rearrange-v0: a tiny run writes a loadable policy; the choosers play valid episodes."""

import json

import pytest
from helpers import DATA, data_scenario

pytest.importorskip("sb3_contrib")

from agents.learning.policies import load_policy
from agents.learning.task_policy import (
    conflict_charge_m,
    conflict_chooser,
    evaluate_chooser,
    load_rearrange_train_config,
    model_chooser,
    plan_order_chooser,
    planner_chooser,
    random_chooser,
    run_episode,
    train_rearrange,
)
from agents.rearrange import RearrangeEnv
from planner.registry import plan
from relopush_env.errors import ConfigError


@pytest.fixture(scope="module")
def run(tiny_rearrange_run):
    return tiny_rearrange_run


def test_a_tiny_run_writes_its_folder(run):
    assert {p.name for p in run.out_dir.iterdir()} >= {"model.zip", "curve.csv", "curve.png", "run.json"}
    meta = json.loads((run.out_dir / "run.json").read_text())
    assert meta["command"] == "relopush train-rearrange --config tiny --out run"
    assert [p["steps"] for p in meta["curve"]] == [0, 32, 64]
    assert run.bc_pairs == 3 * 2  # three episodes of two choices
    assert run.planner.success_rate == 1.0


def test_cloning_the_planner_reproduces_its_choices(run):
    model = load_policy("maskable-ppo", run.out_dir)
    env = RearrangeEnv(scenario=str(DATA / "blocker.json"), max_boxes=4)
    cloned = evaluate_chooser(env, model_chooser(model), [data_scenario("blocker")])
    planner = evaluate_chooser(env, planner_chooser(env), [data_scenario("blocker")])
    assert cloned.success_rate == 1.0
    assert cloned.mean_push_m == pytest.approx(planner.mean_push_m)


def test_choosers_play_whole_episodes():
    env = RearrangeEnv(scenario=str(DATA / "nonmonotone.json"), max_boxes=4)
    sc = data_scenario("nonmonotone")
    greedy = run_episode(env, planner_chooser(env), sc)
    assert (greedy.success, greedy.end, greedy.steps) == (False, "dead_end", 1)  # the cheaper box first shuts a out
    # Charged 2 m for the goal on a's way home, b waits: a goes first and both are delivered.
    assert conflict_charge_m(env) == 2.0
    charged = run_episode(env, planner_chooser(env, conflict_charge_m(env)), sc)
    assert (charged.success, charged.steps) == (True, 2)

    def outcome(episode):
        return episode.success, episode.steps, episode.push_length_m

    assert outcome(run_episode(env, conflict_chooser(env), sc)) == outcome(charged)
    assert outcome(run_episode(env, conflict_chooser(env, 8.0), sc)) == outcome(charged)
    assert outcome(run_episode(env, conflict_chooser(env, 0.0), sc)) == outcome(greedy)
    outcomes = {run_episode(env, random_chooser(seed), sc).end for seed in range(6)}
    assert outcomes <= {"success", "dead_end"}
    assert "success" in outcomes


def test_the_plan_teacher_follows_the_search_where_the_first_choice_dead_ends(tmp_path):
    env = RearrangeEnv(scenario=str(DATA / "nonmonotone.json"), max_boxes=4)
    sc = data_scenario("nonmonotone")
    env.reset(options={"scenario": sc})
    found = plan(sc, "boss", time_limit_s=600)
    episode = run_episode(env, plan_order_chooser(env, found), sc)
    assert (episode.success, episode.steps) == (True, 2)
    # Cloned, the search's order is what the policy learns (the greedy choice dead-ends here, test above).
    cfg = load_rearrange_train_config(
        "rearrange", env_kwargs={"scenario": str(DATA / "nonmonotone.json"), "max_boxes": 4},
        eval_scenarios=str(DATA / "two_straight.json"), total_steps=2, n_steps=2, batch_size=2, n_epochs=1,
        bc_episodes=2, bc_epochs=60, eval_every=2, bc_teacher="plan",
    )  # fmt: skip
    result = train_rearrange(tmp_path / "plan", cfg)
    assert result.bc_pairs == 2 * 2
    policy = model_chooser(load_policy("maskable-ppo", result.out_dir))
    assert run_episode(env, policy, sc).success


def test_the_conflict_teacher_clones_the_choice_of_its_own_charge(tmp_path):
    def pairs(charge_m: float) -> int:
        cfg = load_rearrange_train_config(
            "rearrange", env_kwargs={"scenario": str(DATA / "nonmonotone.json"), "max_boxes": 4},
            eval_scenarios=str(DATA / "two_straight.json"), total_steps=2, n_steps=2, batch_size=2, n_epochs=1,
            bc_episodes=1, bc_epochs=1, eval_every=2, bc_teacher="conflict-choice", teacher_charge_m=charge_m,
        )  # fmt: skip
        return train_rearrange(tmp_path / str(charge_m), cfg).bc_pairs

    # Uncharged, the teacher dead-ends after its first choice; charged, it delivers both boxes.
    assert (pairs(0.0), pairs(4.0)) == (1, 2)


def test_bad_settings_are_refused():
    with pytest.raises(ConfigError, match=r"teacher_charge_m must be a number >= 0, got -1.0"):
        load_rearrange_train_config("rearrange", bc_teacher="conflict-choice", teacher_charge_m=-1.0)
    with pytest.raises(ConfigError, match=r"teacher_charge_m = 4.0 is the charge of the conflict-choice teacher"):
        load_rearrange_train_config("rearrange", bc_teacher="planner-choice", teacher_charge_m=4.0)
    with pytest.raises(ConfigError, match="bc_teacher"):
        load_rearrange_train_config("rearrange", bc_teacher="oracle")
    with pytest.raises(ConfigError, match="gamma"):
        load_rearrange_train_config("rearrange", gamma=0.0)
    with pytest.raises(ConfigError, match="unknown key"):
        load_rearrange_train_config("rearrange", epochs=3)


def test_relopush_evaluate_plays_a_policy_in_the_slots_it_was_trained_with(run, tmp_path):
    from agents.evaluation.task_level import policy_slots
    from scripts.benchmarks.evaluation import run_evaluation

    assert policy_slots(load_policy("maskable-ppo", run.out_dir)) == 4
    outcome = run_evaluation([str(DATA / "blocker.json")], [f"maskable-ppo:{run.out_dir}", "planner-choice"], tmp_path)
    rows = {r["agent"].split(":")[0]: r for r in outcome.rows}
    assert rows["maskable-ppo"]["success"] == "1", rows["maskable-ppo"]["reason"]
    assert rows["maskable-ppo"]["push_length_m"] == rows["planner-choice"]["push_length_m"]  # the clone's choices
    outcome = run_evaluation([str(DATA / "nonmonotone.json")], [f"maskable-ppo:{run.out_dir}"], tmp_path / "b")
    assert outcome.rows[0]["success"] == "1" or "trained for at most 4 boxes" not in outcome.rows[0]["reason"]


def test_a_sampling_policy_runs_once_per_seed_and_each_run_is_reproducible(run, tmp_path):
    from scripts.benchmarks.evaluation import run_evaluation

    agent = f"maskable-ppo-sample:{run.out_dir}"
    rooms = [str(DATA / "blocker.json"), str(DATA / "nonmonotone.json")]
    first = run_evaluation(rooms, [agent], tmp_path / "a", seeds=[0, 1])
    assert sorted((r["instance"], r["seed"]) for r in first.rows) == [
        ("blocker", "0"), ("blocker", "1"), ("nonmonotone", "0"), ("nonmonotone", "1")]  # fmt: skip
    # Seed 1 alone, in another folder after another room: the same choices as in the first run.
    run_evaluation(rooms[1:], [f"maskable-ppo:{run.out_dir}"], tmp_path / "b")
    again = run_evaluation(rooms, [agent], tmp_path / "b", seeds=[1])
    one = {r["instance"]: r for r in first.rows if r["seed"] == "1"}
    columns = ("success", "push_length_m", "n_decisions")
    for r in (r for r in again.rows if r["agent"] == agent):
        assert [r[c] for c in columns] == [one[r["instance"]][c] for c in columns]


def test_a_run_folder_that_cannot_be_replaced_is_refused_before_training(run, tmp_path):
    import os
    import shutil

    from relopush_env.errors import RelopushError

    out = tmp_path / "run"
    shutil.copytree(run.out_dir, out)
    model = (out / "model.zip").read_bytes()
    (out / "run.json").unlink()
    os.mkfifo(out / "run.json")
    cfg = load_rearrange_train_config("rearrange", env_kwargs={"scenario": str(DATA / "blocker.json"), "max_boxes": 4},
                                      eval_scenarios=str(DATA / "two_straight.json"), total_steps=32, n_steps=32,
                                      batch_size=16, n_epochs=1, bc_episodes=0, eval_every=32)  # fmt: skip
    with pytest.raises(RelopushError, match=r"run\.json: is not a regular file"):
        train_rearrange(out, cfg)
    assert (out / "model.zip").read_bytes() == model


def test_bad_training_settings_name_the_file_and_the_field(tmp_path):
    bad = tmp_path / "mine.yaml"
    bad.write_text("env_kwargs: {max_boxs: 4}\n")
    with pytest.raises(ConfigError) as caught:
        load_rearrange_train_config(str(bad))
    text = str(caught.value)
    assert text.startswith(f"{bad}: train-rearrange: env_kwargs: ")
    assert "unknown key 'max_boxs' for RearrangeConfig" in text
    with pytest.raises(ConfigError, match=r"n_steps must be an integer >= 2, got 1"):
        load_rearrange_train_config("rearrange", n_steps=1)
    with pytest.raises(ConfigError, match=r"batch_size must be an integer >= 2, got 1"):
        load_rearrange_train_config("rearrange", batch_size=1)


def test_evaluation_instances_of_the_training_pool_are_refused_before_training(tmp_path):
    import json

    copy = tmp_path / "copy.json"
    copy.write_text(json.dumps({**json.loads((DATA / "blocker.json").read_text()), "name": "renamed"}))
    for target in (str(DATA / "blocker.json"), str(copy)):
        cfg = load_rearrange_train_config("rearrange", env_kwargs={"scenario": str(DATA / "blocker.json"),
                                          "max_boxes": 4}, eval_scenarios=target, bc_episodes=0)  # fmt: skip
        with pytest.raises(ConfigError, match=r"eval_scenarios .* holds 1 instance\(s\) of the training pool"):
            train_rearrange(tmp_path / "run", cfg)
    assert not (tmp_path / "run").exists()
