import sys

import pytest

from scripts.benchmarks.env import (
    OBS_TYPES,
    Rate,
    setting_for,
    time_observations,
    time_pusht,
    time_single,
    time_vectors,
    vector_speedup,
)
from scripts.cli import main
from scripts.microbench_env_cmd import PUSHT_HINT


def test_settings_use_the_boss_families_and_the_generator():
    assert setting_for(8) == ("8 boxes (boss-8)", {"scenario": "boss-8"})
    assert setting_for(1) == ("1 box (generated)", {"scenario": None, "generator": {"n_boxes": 1}})


def test_the_vector_envs_are_timed_block_by_block():
    rates = time_vectors(13, 30, seed=1, repeat=2, block=20)
    assert set(rates) == {"alone", "async", "push", "together"}
    assert all(len(r) == 4 and all(x.wall > 0 for x in r) for r in rates.values())  # blocks of 20 and 10 steps


def test_a_speedup_is_the_median_of_the_rounds_ratios():
    rates = {"alone": [Rate(100), Rate(100), Rate(200)], "push": [Rate(150), Rate(300), Rate(200)]}
    assert vector_speedup(rates, "push") == 1.5


def test_one_env_is_timed_with_resets_and_cpu_time():
    rate = time_single(1, 30, seed=1)
    assert rate.wall > 0
    assert rate.cpu > 0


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
    assert out[3].endswith("x)")  # the speed-ups over the copies one at a time
    head = out.index(next(line for line in out if line.startswith("relopush/PushOne-v0, one env")))
    assert "(images 96 x 96)" in out[head]
    assert [line.split()[0] for line in out[head + 1 : head + 4]] == list(OBS_TYPES)
    assert " us), " in out[head + 2]  # the drawing's cost per step


def test_the_observation_types_are_timed_on_the_same_work():
    rates = time_observations(60, seed=2, size=32, repeat=2)
    assert list(rates) == list(OBS_TYPES)
    assert all(r.wall > 0 and r.cpu > 0 for r in rates.values())
    assert len({r.resets for r in rates.values()}) == 1  # the same trajectories: the same episode ends
    assert rates["state"].resets >= 1


def test_microbench_env_without_vector_envs_prints_their_columns_nowhere(capsys):
    args = ["microbench", "env", "--boxes", "1", "--steps", "5", "--repeat", "1", "--no-expert", "--no-vector",
            "--no-pixels"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert not [line for line in out if "PushOne-v0" in line]
    assert "VectorEnv" not in out[2]
    assert out[3].split() == ["1", "box", "(generated)", *out[3].split()[3:6]]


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
