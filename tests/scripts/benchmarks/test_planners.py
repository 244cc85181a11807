"""relopush bench: rows with the validator's verdict and the class of every failure, summary.md, resume."""

import pytest
from helpers import DATA, twin_scenarios

from scripts.benchmarks.planners import ERROR, failure_lines, run_bench

SOLVED = str(DATA / "straight_push.json")
DEAD_END = str(DATA / "dead_end.json")  # no plan the planners find, and no certificate either
INFEASIBLE = str(DATA / "infeasible.json")  # certified unsolvable: refused before searching


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return run_bench([SOLVED, DEAD_END, INFEASIBLE], ["boss", "relopush"], out), out


def _row(outcome, instance, planner):
    (row,) = [r for r in outcome.rows if r["instance"] == instance and r["planner"] == planner]
    return row


def test_solved_rows_are_valid_and_name_no_failure(bench):
    outcome, _ = bench
    row = _row(outcome, "straight-push", "boss")
    assert (row["success"], row["valid"], row["failure"], row["reason"]) == ("1", "1", "", "")


def test_failed_rows_name_their_class_with_the_search_counts(bench):
    outcome, out = bench
    for planner in ("boss", "relopush"):
        row = _row(outcome, "dead-end", planner)
        assert (row["success"], row["failure"]) == ("0", "dead_end")
        assert row["reason"]
        assert int(row["n_expanded"]) >= 1
        assert row["n_backtracks"] != ""
        row = _row(outcome, "infeasible", planner)
        assert (row["success"], row["failure"]) == ("0", "unsolvable")
        assert row["reason"].startswith("unsolvable instance: ")
    summary = (out / "summary.md").read_text()
    assert "Failures:" in summary
    assert "| planner | failed | invalid | time limit | dead end | unsolvable | error |" in summary
    assert "| boss | 1 | 0 | 0 | 1 | 0 | 0 |" in summary  # the dead-end family
    assert "| boss | 1 | 0 | 0 | 0 | 1 | 0 |" in summary  # the infeasible family


def test_a_spent_budget_is_a_time_limit_row(tmp_path):
    outcome = run_bench([str(DATA / "prerelocation.json")], ["boss"], tmp_path, time_limit_s=1e-6)
    (row,) = outcome.rows
    assert (row["success"], row["failure"]) == ("0", "time_limit")
    assert row["reason"] == "time limit of 1e-06 s reached"


def test_a_task_that_failed_is_an_error_row():
    rows = [{"instance": "x#0", "planner": "boss", "success": "0", "failure": ERROR, "n_expanded": "",
             "n_backtracks": ""}]  # fmt: skip
    lines = failure_lines(rows)
    assert lines[0] == "Failures:"
    assert "| boss | 1 | 0 | 0 | 0 | 0 | 1 | - | - |" in lines


def test_a_family_without_failures_has_no_failure_table():
    assert failure_lines([{"instance": "x#0", "planner": "boss", "success": "1"}]) == []


def test_a_rerun_resumes(bench):
    outcome, out = bench
    again = run_bench([SOLVED, INFEASIBLE], ["boss", "relopush"], out)
    assert (again.ran, again.skipped) == (0, 4)
    assert [dict(r) for r in again.rows] == [dict(r) for r in outcome.rows]


def test_two_instances_that_would_write_one_plan_file_are_refused_before_planning(tmp_path):
    from relopush_env.errors import RelopushError

    clash = r"plans/straight_0__boss\.json: both straight#0 / boss and straight_0 / boss"
    with pytest.raises(RelopushError, match=clash):
        run_bench(twin_scenarios(tmp_path), ["boss"], tmp_path / "out")
    assert not (tmp_path / "out" / "results.csv").exists()
    first, second = twin_scenarios(tmp_path)
    run_bench([first], ["boss"], tmp_path / "out")  # one of them alone, then the other in the same folder
    with pytest.raises(RelopushError, match="both straight#0 / boss and straight_0 / boss would write this file"):
        run_bench([second], ["boss"], tmp_path / "out")


def test_a_summary_that_cannot_be_written_is_refused_before_planning(tmp_path):
    from relopush_env.errors import RelopushError

    (tmp_path / "elsewhere").write_text("keep")
    (tmp_path / "summary.md").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(RelopushError, match=r"summary\.md: is a symbolic link"):
        run_bench([SOLVED], ["boss"], tmp_path)
    assert not (tmp_path / "results.csv").exists()
    assert (tmp_path / "elsewhere").read_text() == "keep"


def test_rows_that_failed_to_be_written_are_planned_again_on_the_next_run(tmp_path, monkeypatch):
    import scripts.benchmarks.planners as planners
    from relopush_env.files import OutputError

    def disk_full(plan_, path):
        raise OutputError(f"{path}: cannot write: No space left on device")

    monkeypatch.setattr(planners, "save_plan", disk_full)
    (row,) = run_bench([SOLVED], ["boss"], tmp_path).rows
    assert (row["success"], row["failure"]) == ("0", ERROR)
    assert row["reason"].startswith("environment: OutputError: ")
    monkeypatch.undo()
    again = run_bench([SOLVED], ["boss"], tmp_path)
    assert (again.ran, again.skipped, again.rows[0]["success"]) == (1, 0, "1")
    assert (tmp_path / "plans" / "straight-push__boss.json").is_file()


def _scorer(folder, command):
    """A copy of the shipped scorer whose record says another command: the same model, other files."""
    import json
    import shutil

    from agents.learning.scorer import default_model_dir

    shutil.copytree(default_model_dir(), folder, dirs_exist_ok=True)
    meta = json.loads((folder / "scorer.json").read_text())
    (folder / "scorer.json").write_text(json.dumps({**meta, "command": command}))
    return str(folder)


def test_rows_of_a_learned_planner_are_keyed_by_the_content_of_its_scorer(tmp_path):
    pytest.importorskip("torch")
    from relopush_env.errors import RelopushError

    scorer = _scorer(tmp_path / "scorer", "first")
    first = run_bench([SOLVED], ["boss-learned"], tmp_path / "out", scorer=scorer)
    assert first.ran == 1
    assert run_bench([SOLVED], ["boss-learned"], tmp_path / "out", scorer=scorer).ran == 0
    _scorer(tmp_path / "scorer", "second")  # another model under the same path
    with pytest.raises(RelopushError, match="made from another scenario or planner configuration"):
        run_bench([SOLVED], ["boss-learned"], tmp_path / "out", scorer=scorer)


def test_a_scorer_that_cannot_be_loaded_is_refused_before_planning(tmp_path):
    pytest.importorskip("torch")
    from agents.learning.policies import ModelError
    from relopush_env.errors import RelopushError

    scorer = tmp_path / "scorer"
    _scorer(scorer, "x")
    (scorer / "scorer.pt").write_bytes(b"not weights")
    with pytest.raises(ModelError, match=r"scorer\.pt: unreadable learned scorer"):
        run_bench([SOLVED], ["boss", "boss-learned"], tmp_path / "out", scorer=str(scorer))
    assert not (tmp_path / "out" / "results.csv").exists()
    with pytest.raises(RelopushError, match=r"--scorer .*: not used by boss, relopush"):
        run_bench([SOLVED], ["boss", "relopush"], tmp_path / "out", scorer=str(scorer))
