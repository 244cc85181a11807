import sys

import pytest

from scripts.benchmarks.env import bench_env, setting_for, time_pusht
from scripts.cli import main
from scripts.microbench_env_cmd import PUSHT_HINT


def test_settings_use_the_boss_families_and_the_generator():
    assert setting_for(8) == ("8 boxes (boss-8)", {"scenario": "boss-8"})
    assert setting_for(1) == ("1 box (generated)", {"scenario": None, "generator": {"n_boxes": 1}})


def test_bench_env_measures_every_mode():
    res = bench_env(13, 30, seed=1)
    assert res.steps == 30
    assert res.single.wall > 0
    assert res.single.cpu > 0
    assert res.async2 is not None
    assert res.async2.wall > 0
    assert res.pushvec2 is not None
    assert res.pushvec2.wall > 0


def test_microbench_env_prints_a_row_per_box_count_and_says_when_gym_pusht_is_not_measured(capsys):
    args = ["microbench", "env", "--boxes", "1,8", "--steps", "20", "--seed", "3", "--repeat", "1", "--no-expert"]
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "relopush/Push-v0, random actions, 20 steps per copy, seed 3, best of 1"
    assert out[1].startswith("machine: ")
    assert out[3].strip().startswith("1 box (generated)")
    assert out[4].strip().startswith("8 boxes (boss-8)")
    assert PUSHT_HINT in out
    assert out[-1].startswith("load average (1 min): ")


def test_the_gym_pusht_measurement_reports_a_python_that_cannot_run_it():
    from relopush_env.errors import RelopushError

    # This Python has no gym-pusht: the error quotes the import failure.
    with pytest.raises(RelopushError, match="gym_pusht"):
        time_pusht(sys.executable, 5)
    with pytest.raises(RelopushError, match="cannot run"):
        time_pusht("/nonexistent/python", 5)


def test_microbench_env_rejects_bad_counts():
    with pytest.raises(SystemExit):
        main(["microbench", "env", "--boxes", "0"])


def test_the_expert_episode_counts_the_steps_of_an_executed_plan():
    from helpers import DATA

    from scripts.benchmarks.env import bench_expert

    ex = bench_expert(str(DATA / "straight_push.json"))
    assert ex.success
    assert ex.actions > 10
    assert ex.rate.wall > 0
