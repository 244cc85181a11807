"""Low-level policies side by side on PushOne-v0: the same episodes for every agent, resumable rows."""

import pytest

pytest.importorskip("stable_baselines3")

from agents.evaluation.low_level import LOW_LEVEL_COLUMNS, LOW_LEVEL_ENV, LowLevelJob, evaluate_low_level
from agents.learning.policies import ModelError
from agents.learning.rl import evaluate_success, reference_policies
from relopush_env.errors import ConfigError, RelopushError
from scripts import evaluate_cmd
from scripts.benchmarks.evaluation import run_low_level_evaluation
from scripts.cli import main
from scripts.tables import read_table

SEED = 2_000_000


def test_scripted_rows_are_the_evaluation_of_the_policy():
    row = evaluate_low_level(LowLevelJob.parse("steer-to-goal", 3, SEED))
    e = evaluate_success(reference_policies(0)["steer-to-goal"], LOW_LEVEL_ENV, {}, 3, SEED)
    assert float(row["success_rate"]) == pytest.approx(e.success_rate, abs=1e-4)
    assert float(row["mean_length"]) == pytest.approx(e.mean_length, abs=1e-2)
    assert row["no_plan"] == "0"


def test_the_expert_runs_the_same_episodes(tmp_path):
    outcome = run_low_level_evaluation(["expert", "straight"], tmp_path, 2, SEED)
    rows = {r["agent"]: r for r in outcome.rows}
    assert set(rows) == {"expert", "straight"}
    assert all(r["episodes"] == "2" and r["first_seed"] == str(SEED) for r in rows.values())
    assert 0.0 <= float(rows["expert"]["success_rate"]) <= 1.0
    assert (tmp_path / "low_level.md").read_text().count("| expert |") == 1
    again = run_low_level_evaluation(["expert", "straight"], tmp_path, 2, SEED)
    assert (again.ran, again.skipped) == (0, 2)
    assert [r["agent"] for r in read_table(tmp_path / "low_level.csv", LOW_LEVEL_COLUMNS, "t")] == [
        "expert",
        "straight",
    ]
    with pytest.raises(RelopushError, match="made from other episodes"):
        run_low_level_evaluation(["straight"], tmp_path, 3, SEED)


def test_bad_agents_are_named():
    with pytest.raises(ConfigError, match="'walk': not a low-level agent"):
        LowLevelJob.parse("walk", 1, SEED)
    with pytest.raises(ModelError, match=r"^/nonexistent/model.zip: no SAC \+ HER model \(expected model.zip; "):
        LowLevelJob.parse("sac:/nonexistent/model.zip", 1, SEED)


def test_the_command_line_refuses_training_seeds(tmp_path, capsys):
    assert main(["evaluate", "--env", LOW_LEVEL_ENV, "--agents", "random", "--seed", "5", "--out", str(tmp_path)]) == 2
    assert "training seeds" in capsys.readouterr().err
    assert main(["evaluate", "--agents", "random", "--out", str(tmp_path)]) == 2
    assert "--suite is needed" in capsys.readouterr().err


def test_the_command_line_names_the_environment_of_the_module():
    assert evaluate_cmd.LOW_LEVEL_ENV == LOW_LEVEL_ENV
