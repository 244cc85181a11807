import pytest

from scripts.benchmarks.env import bench_env, setting_for
from scripts.cli import main


def test_settings_use_the_boss_families_and_the_generator():
    assert setting_for(8) == ("8 boxes (boss-8)", {"scenario": "boss-8"})
    assert setting_for(1) == ("1 box (generated)", {"scenario": None, "generator": {"n_boxes": 1}})


def test_bench_env_measures_both_modes():
    res = bench_env(13, 30, seed=1)
    assert res.steps == 30
    assert res.single_steps_per_s > 0
    assert res.async2_steps_per_s > 0


def test_microbench_env_prints_a_row_per_box_count(capsys):
    assert main(["microbench", "env", "--boxes", "1,8", "--steps", "20", "--seed", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "relopush/Push-v0, random actions, 20 steps per copy, seed 3"
    assert out[1].startswith("machine: ")
    assert out[3].strip().startswith("1 box (generated)")
    assert out[4].strip().startswith("8 boxes (boss-8)")


def test_microbench_env_rejects_bad_counts():
    with pytest.raises(SystemExit):
        main(["microbench", "env", "--boxes", "0"])
