import csv

import pytest
from helpers import DATA, twenty_box_scenario

from agents.control.expert import load_expert_config
from relopush_env.errors import RelopushError
from relopush_env.scenario import save_scenario
from scripts.benchmarks.execution import EXECUTION_COLUMNS, execution_files, run_execution_bench
from scripts.benchmarks.planners import run_bench

SUITES = [str(DATA / "straight_push.json"), str(DATA / "prerelocation.json")]


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    run_bench(SUITES, ["boss"], out)
    return out


def read(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_executes_every_kept_plan_and_resumes(bench_dir):
    calls = []
    outcome = run_execution_bench(bench_dir, progress=lambda *a: calls.append(a), suites=SUITES)
    assert outcome.ran == 2
    assert outcome.skipped == 0
    assert outcome.not_planned == 0
    assert [c[:2] for c in calls] == [(1, 2), (2, 2)]
    rows = read(outcome.csv_path)
    assert tuple(rows[0]) == EXECUTION_COLUMNS
    assert {r["instance"] for r in rows} == {"straight-push", "prerelocation"}
    assert all(r["success"] == "1" and r["n_at_goal"] == r["n_boxes"] == "1" for r in rows)
    assert all(float(r["max_error_xy_m"]) < 0.03 for r in rows)
    summary = outcome.summary_path.read_text()
    assert "| **all** | boss | 2/2 | 2/2 | 100% |" in summary
    again = run_execution_bench(bench_dir, suites=SUITES)
    assert again.ran == 0
    assert again.skipped == 2
    assert again.rows == outcome.rows


def test_open_loop_files_and_a_missing_plan(bench_dir):
    config = load_expert_config(replan=False)
    csv_path, md_path = execution_files(bench_dir, replan=False)
    assert csv_path.name == "execution-open-loop.csv"
    (bench_dir / "plans" / "straight-push__boss.json").rename(bench_dir / "moved.json")
    try:
        outcome = run_execution_bench(bench_dir, config, limit=1, suites=SUITES)
    finally:
        (bench_dir / "moved.json").rename(bench_dir / "plans" / "straight-push__boss.json")
    rows = {r["instance"]: r for r in read(csv_path)}
    assert rows["straight-push"]["success"] == "0"
    assert "no such file" in rows["straight-push"]["reason"]
    assert rows["prerelocation"]["success"] == "1"
    assert rows["prerelocation"]["n_replans"] == "0"
    assert outcome.ran == 2
    assert "open loop" in md_path.read_text()
    assert "straight-push (boss): error" in md_path.read_text()
    # The plan is back: its error row is made again, the other row kept.
    again = run_execution_bench(bench_dir, config, limit=1, suites=SUITES)
    assert (again.ran, again.skipped) == (1, 1)
    assert {r["instance"]: r["success"] for r in again.rows} == {"straight-push": "1", "prerelocation": "1"}
    # Rows of other inputs under the same names are refused, not mixed in.
    with pytest.raises(RelopushError, match="made from another plan or other expert settings"):
        run_execution_bench(bench_dir, config, seed=1, limit=1, suites=SUITES)


def test_a_summary_that_cannot_be_written_is_refused_before_any_execution(tmp_path):
    import os

    run_bench(SUITES[:1], ["boss"], tmp_path)
    csv_path, md_path = execution_files(tmp_path, replan=True)
    os.mkfifo(md_path)
    with pytest.raises(RelopushError, match=r"execution\.md: is not a regular file"):
        run_execution_bench(tmp_path, suites=SUITES)
    assert not csv_path.exists()


def test_needs_a_bench_folder(tmp_path):
    with pytest.raises(RelopushError, match=r"no results\.csv"):
        run_execution_bench(tmp_path)


def test_twenty_box_plans_are_executed(tmp_path):
    suite = [str(save_scenario(twenty_box_scenario(), tmp_path / "twenty.json"))]
    out = tmp_path / "bench"
    run_bench(suite, ["boss"], out)
    outcome = run_execution_bench(out, suites=suite)
    (row,) = outcome.rows
    assert (row["success"], row["n_boxes"], row["n_at_goal"], row["end"]) == ("1", "20", "20", "success")
    (out / "execution.csv").unlink()
    (row,) = run_execution_bench(out, suites=suite, max_boxes=16).rows
    assert row["success"] == "0"
    assert "20 boxes do not fit in max_boxes=16" in row["reason"]
