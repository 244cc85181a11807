"""Low-level policies side by side on PushOne-v0: one row per episode, agent and seed, paired with the expert."""

import pytest

pytest.importorskip("stable_baselines3")

from agents.evaluation.low_level import (
    LOW_LEVEL_COLUMNS,
    LOW_LEVEL_ENV,
    LowLevelAgent,
    LowLevelJob,
    evaluate_low_level,
    low_level_jobs,
)
from agents.learning.policies import ModelError
from agents.learning.rl import evaluate_success, reference_policies
from relopush_env.errors import ConfigError, RelopushError
from scripts import evaluate_cmd
from scripts.benchmarks.evaluation import run_low_level_evaluation
from scripts.cli import main
from scripts.tables import read_table, write_table

SEED = 2_000_000


def test_a_scripted_row_is_the_evaluation_of_the_policy_on_that_episode():
    row = evaluate_low_level(LowLevelJob(LowLevelAgent.parse("steer-to-goal"), SEED + 1))
    e = evaluate_success(reference_policies(0)["steer-to-goal"], LOW_LEVEL_ENV, {}, 1, SEED + 1)
    assert (row["agent"], row["seed"], row["episode_seed"]) == ("steer-to-goal", "", str(SEED + 1))
    assert row["success"] == ("1" if e.success_rate == 1.0 else "0")
    assert float(row["return"]) == pytest.approx(e.mean_return, abs=1e-3)
    assert int(row["length"]) == e.mean_length


def test_only_the_random_agent_runs_once_per_seed():
    agents = [LowLevelAgent.parse(a) for a in ("random", "straight")]
    jobs = low_level_jobs(agents, [SEED, SEED + 1], [0, 1])
    assert [j.key for j in jobs] == [
        ("random", "0", str(SEED)), ("random", "0", str(SEED + 1)), ("random", "1", str(SEED)),
        ("random", "1", str(SEED + 1)), ("straight", "", str(SEED)), ("straight", "", str(SEED + 1))]  # fmt: skip
    # Each (episode, seed) of the random agent stands alone: the same row whatever ran before.
    first, again = (evaluate_low_level(jobs[1]) for _ in range(2))
    assert (first["return"], first["length"]) == (again["return"], again["length"])


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp("low")
    outcome = run_low_level_evaluation(["expert", "straight", "random"], out, episodes=2, first_seed=SEED, seeds=[0, 1])
    return out, outcome


def test_every_agent_runs_the_same_episodes_and_is_paired_with_the_expert(evaluated):
    out, outcome = evaluated
    assert (outcome.ran, outcome.reference) == (8, "expert")
    rows = read_table(out / "low_level.csv", LOW_LEVEL_COLUMNS, "t")
    assert [(r["agent"], r["seed"], r["episode_seed"]) for r in rows][:3] == [
        ("expert", "", str(SEED)), ("expert", "", str(SEED + 1)), ("random", "0", str(SEED))]  # fmt: skip
    assert {r["episode_seed"] for r in rows} == {str(SEED), str(SEED + 1)}
    text = (out / "low_level.md").read_text()
    assert f"## seeds {SEED}-{SEED + 1}\n\n2 episodes: {LOW_LEVEL_ENV} episodes of seeds {SEED}-{SEED + 1}." in text
    assert text.count("| expert | - | 2 |") == 1
    assert "Paired with the reference expert on the episodes both ran" in text
    assert "| random | 1 | 2 |" in text
    assert (out / "low_level.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_rerun_resumes_runs_failed_rows_again_and_refuses_other_inputs(evaluated):
    out, _ = evaluated
    again = run_low_level_evaluation(["expert", "straight"], out, episodes=2, first_seed=SEED)
    assert (again.ran, again.skipped) == (0, 4)
    path = out / "low_level.csv"
    rows = read_table(path, LOW_LEVEL_COLUMNS, "t")
    failed = next(r for r in rows if r["agent"] == "straight")
    failed.update(success="", reason="error: killed")
    write_table(path, rows, LOW_LEVEL_COLUMNS, order=None)
    assert run_low_level_evaluation(["straight"], out, episodes=2, first_seed=SEED).ran == 1
    rows[0]["agent_digest"] = "0" * 16  # the expert's row made with other settings
    write_table(path, rows, LOW_LEVEL_COLUMNS, order=None)
    with pytest.raises(RelopushError, match="the rows of expert were made from another model or other settings"):
        run_low_level_evaluation(["expert"], out, episodes=2, first_seed=SEED)


def test_a_folder_of_the_previous_version_is_refused(tmp_path):
    (tmp_path / "low_level.csv").write_text("agent,reason,episodes,first_seed,success_rate\n")
    with pytest.raises(RelopushError, match="not a low-level evaluation file of this version"):
        run_low_level_evaluation(["straight"], tmp_path, episodes=1)


def test_bad_agents_and_selections_are_named():
    with pytest.raises(ConfigError, match="'walk': not a low-level agent"):
        LowLevelAgent.parse("walk")
    with pytest.raises(ModelError, match=r"^/nonexistent/model.zip: no SAC \+ HER model \(expected model.zip; "):
        LowLevelAgent.parse("sac:/nonexistent/model.zip")
    with pytest.raises(RelopushError, match="needs --split or --episodes"):
        run_low_level_evaluation(["straight"], "unused", split="push-one", episodes=3)
    with pytest.raises(RelopushError, match="--split rooms-6-8: a task-level split"):
        run_low_level_evaluation(["straight"], "unused", split="rooms-6-8")
    with pytest.raises(RelopushError, match="--reference random: a stochastic agent"):
        run_low_level_evaluation(["random"], "unused", episodes=1, reference="random")


def test_the_command_line_refuses_training_seeds(tmp_path, capsys):
    argv = ["evaluate", "--env", LOW_LEVEL_ENV, "--agents", "random", "--episodes", "2", "--first-seed", "1000000"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "seeds below 2,000,000 are seeds of the demonstrations or of training curves" in capsys.readouterr().err
    assert main(["evaluate", "--env", LOW_LEVEL_ENV, "--agents", "random", "--out", str(tmp_path)]) == 2
    assert "the low level needs --split or --episodes" in capsys.readouterr().err


def test_the_command_line_names_the_environments_and_seeds_of_the_modules():
    from agents.evaluation.splits import HELD_OUT_SEEDS_FROM, LEVEL_ENVS

    assert LEVEL_ENVS == {"task": evaluate_cmd.TASK_ENV, "low": evaluate_cmd.LOW_LEVEL_ENV}
    assert evaluate_cmd.LOW_LEVEL_ENV == LOW_LEVEL_ENV
    assert evaluate_cmd.FIRST_SEED == HELD_OUT_SEEDS_FROM


def test_a_report_that_cannot_be_written_is_refused_before_any_episode(tmp_path):
    import os

    os.mkfifo(tmp_path / "low_level.md")
    with pytest.raises(RelopushError, match=r"low_level\.md: is not a regular file"):
        run_low_level_evaluation(["straight"], tmp_path, episodes=2, first_seed=SEED)
    assert not (tmp_path / "low_level.csv").exists()
