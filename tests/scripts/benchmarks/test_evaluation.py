import csv

import pytest
from helpers import DATA

from agents.learning.policies import ModelError
from relopush_env.errors import ConfigError, RelopushError
from scripts.benchmarks.evaluation import run_evaluation

SUITES = [str(DATA / "blocker.json"), str(DATA / "nonmonotone.json")]


def read(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp("evaluation")
    outcome = run_evaluation(SUITES, ["boss", "planner-choice", "random"], out)
    return out, outcome


def test_one_row_per_instance_and_agent_and_a_report(evaluated):
    out, outcome = evaluated
    assert outcome.ran == 6
    rows = {(r["instance"], r["agent"]): r for r in read(out / "evaluation.csv")}
    assert set(rows) == {(i, a) for i in ("blocker", "nonmonotone") for a in ("boss", "planner-choice", "random")}
    assert rows[("nonmonotone", "boss")]["success"] == "1"
    assert rows[("nonmonotone", "boss")]["valid"] == "1"
    # The planner's first choice without backtracking shuts a out (tests/planner/test_search.py).
    assert rows[("nonmonotone", "planner-choice")]["reason"] == "dead_end"
    blocker = rows[("blocker", "boss")], rows[("blocker", "planner-choice")]
    assert blocker[0]["push_length_m"] == blocker[1]["push_length_m"]  # the same choices, the same pushes
    report = (out / "report.md").read_text()
    assert "## nonmonotone" in report
    assert "| boss | 1/1 |" in report
    assert (out / "report.png").stat().st_size > 0


def test_a_rerun_resumes_and_other_inputs_are_refused(evaluated, tmp_path):
    out, _ = evaluated
    again = run_evaluation(SUITES, ["boss", "random"], out)
    assert (again.ran, again.skipped) == (0, 4)
    mine = tmp_path / "mine.yaml"
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: greedy\nprerelocation: {mode: straight}\n")
    first = run_evaluation(SUITES[:1], [str(mine)], out)
    assert first.ran == 1
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: dfs\nprerelocation: {mode: straight}\n")  # edited
    with pytest.raises(RelopushError, match="another scenario or agent"):
        run_evaluation(SUITES[:1], [str(mine)], out)


def test_bad_agents_and_empty_suites_are_named():
    with pytest.raises(ConfigError, match="no planner configuration 'bosss'"):
        run_evaluation(SUITES, ["bosss"], "unused")
    with pytest.raises(ModelError, match="/nonexistent: no MaskablePPO model"):
        run_evaluation(SUITES, ["maskable-ppo:/nonexistent"], "unused")
    with pytest.raises(RelopushError, match="name no instance"):
        run_evaluation(["boss-8#0:0"], ["boss"], "unused")
