"""relopush scaling: bench rows grouped by planner and box count, with intervals, times and witness ratios."""

import math

import pytest
from helpers import DATA

from agents.evaluation.stats import Z95
from planner.witness import witness_push_length
from relopush_env.errors import RelopushError
from relopush_env.families import load_family
from scripts.benchmarks.planners import run_bench
from scripts.benchmarks.scaling import InstanceFacts, instance_facts, run_scaling, scaling_points
from scripts.cli import main


def _row(instance, planner, success, time_s="1.0", push="2.0"):
    return {"instance": instance, "planner": planner, "success": "1" if success else "0",
            "planning_time_s": time_s if success else "", "push_length_m": push if success else ""}  # fmt: skip


FACTS = {
    "a#0": InstanceFacts(6, None),
    "a#1": InstanceFacts(6, None),
    "d#0": InstanceFacts(16, 4.0),
    "d#1": InstanceFacts(16, 5.0),
    "d#2": InstanceFacts(16, 2.0),
}


def test_rows_group_by_planner_and_box_count_with_their_interval_time_and_witness_ratio():
    rows = [
        _row("d#0", "boss", True, "3.0", "6.0"),
        _row("a#0", "boss", True, "1.0"),
        _row("a#1", "boss", False),
        _row("d#1", "boss", True, "5.0", "5.0"),
        _row("d#2", "boss", False),
        _row("a#0", "plrs-push", False),
    ]
    points = scaling_points(rows, FACTS.__getitem__)
    assert [(p.planner, p.n_boxes, p.solved, p.instances) for p in points] == [
        ("boss", 6, 1, 2), ("boss", 16, 2, 3), ("plrs-push", 6, 0, 1)]  # fmt: skip
    six, sixteen, plrs = points
    assert (six.median_time_s, six.witnessed) == (1.0, 0)
    assert math.isnan(six.median_push_ratio)
    assert sixteen.median_time_s == 4.0
    assert sixteen.witnessed == 2
    assert sixteen.median_push_ratio == pytest.approx((6.0 / 4.0 + 5.0 / 5.0) / 2)
    # 0 of 1: the Wilson interval's closed form [0, z^2 / (1 + z^2)].
    assert (plrs.low, plrs.high) == (0.0, pytest.approx(Z95**2 / (1 + Z95**2)))
    assert math.isnan(plrs.median_time_s)
    assert six.low < six.rate < six.high


def test_a_job_in_two_folders_is_refused():
    with pytest.raises(RelopushError, match="a#0 / boss appears in two result rows"):
        scaling_points([_row("a#0", "boss", True), _row("a#0", "boss", False)], FACTS.__getitem__)


def test_instance_facts_count_the_boxes_and_measure_the_witness_of_a_named_instance():
    assert instance_facts("boss-8#0") == InstanceFacts(8, None)
    dense = instance_facts("dense-16#0")
    assert dense.n_boxes == 16
    assert dense.witness_push_m == pytest.approx(witness_push_length(load_family("dense-16").witnessed(0)))
    assert dense.witness_push_m > 1.0


def test_run_scaling_writes_the_table_the_csv_and_the_picture(tmp_path):
    bench = tmp_path / "bench"
    run_bench([str(DATA / "straight_push.json")], ["boss"], bench)
    outcome = run_scaling([bench], tmp_path / "out", facts_of=lambda name: InstanceFacts(1, None))
    md, csv_file, png = outcome.files
    assert "| boss | 1 | 1/1 | 100 % [" in md.read_text()
    assert csv_file.read_text().splitlines()[1].startswith("boss,1,1,1,1.0000,")
    assert png.stat().st_size > 1000


def test_the_command_names_a_folder_without_results(tmp_path, capsys):
    assert main(["scaling", str(tmp_path / "nothing"), "--out", str(tmp_path / "out")]) == 2
    assert f"{tmp_path / 'nothing'}: no results.csv" in capsys.readouterr().err
