"""A tiny task-level evaluation: rows per room, agent and seed, the protocol's report, resume and refusals."""

import csv

import pytest
from helpers import DATA

from agents.evaluation.task_level import EVALUATION_COLUMNS
from agents.learning.policies import ModelError
from relopush_env.errors import ConfigError, RelopushError
from scripts.benchmarks.evaluation import run_evaluation
from scripts.cli import main

ROOMS = ("blocker", "nonmonotone", "two_straight")
AGENTS = ["boss", "planner-choice", "random"]


def read(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def tiny_split(folder):
    targets = ", ".join(str(DATA / f"{r}.json") for r in ROOMS)
    path = folder / "tiny.yaml"
    path.write_text(f"name: tiny\nlevel: task\ndescription: three test rooms.\ntargets: [{targets}]\n")
    return str(path)


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("evaluation")
    split = tiny_split(folder)
    outcome = run_evaluation([], AGENTS, folder / "out", splits=[split], seeds=[0, 1])
    return folder / "out", split, outcome


def test_one_row_per_room_agent_and_seed(evaluated):
    out, _, outcome = evaluated
    assert (outcome.ran, outcome.reference) == (12, "boss")
    rows = {(r["instance"], r["agent"], r["seed"]): r for r in read(out / "evaluation.csv")}
    rooms = ("blocker", "nonmonotone", "two-straight")
    expected = {(i, a, "") for i in rooms for a in ("boss", "planner-choice")} | {
        (i, "random", s) for i in rooms for s in ("0", "1")}  # fmt: skip
    assert set(rows) == expected
    assert rows[("nonmonotone", "boss", "")]["valid"] == "1"
    # The planner's first choice without backtracking shuts a out (tests/planner/test_search.py).
    assert rows[("nonmonotone", "planner-choice", "")]["reason"] == "dead_end"
    blocker = rows[("blocker", "boss", "")], rows[("blocker", "planner-choice", "")]
    assert blocker[0]["push_length_m"] == blocker[1]["push_length_m"]  # the same choices, the same pushes
    assert [(r["instance"], r["agent"], r["seed"]) for r in outcome.rows][:4] == [
        ("blocker", "boss", ""), ("blocker", "planner-choice", ""), ("blocker", "random", "0"),
        ("blocker", "random", "1")]  # fmt: skip


def test_the_report_has_intervals_seeds_and_the_paired_comparison(evaluated):
    out, _, _ = evaluated
    text = (out / "report.md").read_text()
    assert "## tiny\n\n3 rooms: three test rooms.\n" in text
    assert "| boss | - | 3 | 3 | 100.0 % | [43.9, 100.0] % |" in text
    rows = read(out / "evaluation.csv")
    for seed in ("0", "1"):
        mine = [r for r in rows if r["agent"] == "random" and r["seed"] == seed]
        solved = sum(r["success"] == "1" for r in mine)
        assert f"| random | {seed} | 3 | {solved} | {100 * solved / 3:.1f} % |" in text
        # Every room boss solved: both solved or only boss; the lengths are over the rooms both solved.
        assert f"| random | {seed} | 3 | {solved} | 0 | {3 - solved} | 0 |" in text
    assert "| planner-choice | - | 3 | 2 | 0 | 1 | 0 | 1.000 |" in text
    assert "| random | 2 |" in text  # the spread over the two seeds
    assert "Paired with the reference boss" in text
    assert (out / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_stochastic_agent_is_reproducible_per_room_and_seed(evaluated, tmp_path):
    out, split, _ = evaluated
    again = run_evaluation([], ["random"], tmp_path, splits=[split], seeds=[1])
    first = {r["instance"]: r for r in read(out / "evaluation.csv") if r["agent"] == "random" and r["seed"] == "1"}
    columns = ("success", "push_length_m", "n_decisions")
    for r in again.rows:
        assert [r[c] for c in columns] == [first[r["instance"]][c] for c in columns]


def test_a_rerun_resumes_a_new_seed_runs_alone_and_other_inputs_are_refused(evaluated, tmp_path):
    out, split, _ = evaluated
    again = run_evaluation([], ["boss", "random"], out, splits=[split], seeds=[0, 1])
    assert (again.ran, again.skipped) == (0, 9)
    more = run_evaluation([], ["random"], out, splits=[split], seeds=[0, 1, 2])
    assert (more.ran, more.skipped) == (3, 6)
    text = (out / "report.md").read_text()
    assert "| random | 2 | 3 |" in text  # the new seed's run
    assert "| boss | - | 3 | 3 |" in text  # rows of an earlier run on the same rooms are reported too
    mine = tmp_path / "mine.yaml"
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: greedy\nprerelocation: {mode: straight}\n")
    first = run_evaluation([str(DATA / "blocker.json")], [str(mine)], out)
    assert first.ran == 1
    mine.write_text("name: mine\nalgorithm: pt-graph\nsearch: dfs\nprerelocation: {mode: straight}\n")  # edited
    with pytest.raises(RelopushError, match=r"the row of blocker / .*mine\.yaml was made from another scenario"):
        run_evaluation([str(DATA / "blocker.json")], [str(mine)], out)


def test_a_folder_of_the_previous_version_is_refused(tmp_path):
    old = [c for c in EVALUATION_COLUMNS if c != "seed"]
    (tmp_path / "evaluation.csv").write_text(",".join(old) + "\n")
    with pytest.raises(RelopushError, match="not a evaluation file of this version"):
        run_evaluation([str(DATA / "blocker.json")], ["boss"], tmp_path)


def test_suites_are_sections_of_their_own_and_groups_aggregate_agents(tmp_path):
    suites = [str(DATA / "blocker.json"), str(DATA / "two_straight.json")]
    outcome = run_evaluation(suites, ["planner-choice", "boss"], tmp_path, groups={"both": ["planner-choice", "boss"]})
    text = (tmp_path / "report.md").read_text()
    assert f"## {suites[0]}\n\n1 rooms: the suite target {suites[0]}." in text
    assert f"## {suites[1]}\n" in text
    assert "| both (planner-choice, boss) | 2 | 100.0 % |" in text
    assert outcome.reference == "boss"


def test_the_charged_greedy_choice_delivers_where_the_plain_one_dead_ends(tmp_path):
    outcome = run_evaluation([str(DATA / "nonmonotone.json")], ["planner-choice", "conflict-choice"], tmp_path)
    rows = {r["agent"]: r for r in outcome.rows}
    assert (rows["planner-choice"]["success"], rows["planner-choice"]["reason"]) == ("0", "dead_end")
    assert (rows["conflict-choice"]["success"], rows["conflict-choice"]["n_decisions"]) == ("1", "2")


def test_a_greedy_choice_of_its_own_charge_is_an_agent_of_its_own(tmp_path):
    agents = ["conflict-choice", "conflict-choice:0", "conflict-choice:8"]
    outcome = run_evaluation([str(DATA / "nonmonotone.json")], agents, tmp_path)
    rows = {r["agent"]: r for r in outcome.rows}
    assert [rows[a]["success"] for a in agents] == ["1", "0", "1"]
    assert len({rows[a]["agent_digest"] for a in agents}) == 3
    for bad in ("conflict-choice:-1", "conflict-choice:two", "conflict-choice:nan"):
        with pytest.raises(ConfigError, match=rf"agent '{bad}': conflict-choice:M takes a charge M in metres"):
            run_evaluation([str(DATA / "nonmonotone.json")], [bad], "unused")


def test_bad_agents_references_groups_and_selections_are_named(tmp_path):
    blocker = [str(DATA / "blocker.json")]
    with pytest.raises(ConfigError, match="no planner configuration 'bosss'"):
        run_evaluation(blocker, ["bosss"], "unused")
    with pytest.raises(ModelError, match="/nonexistent: no MaskablePPO model"):
        run_evaluation(blocker, ["maskable-ppo-sample:/nonexistent"], "unused")
    with pytest.raises(RelopushError, match="name no instance"):
        run_evaluation(["boss-8#0:0"], ["boss"], "unused")
    with pytest.raises(RelopushError, match="--reference boss: not one of the agents"):
        run_evaluation(blocker, ["random"], "unused", reference="boss")
    with pytest.raises(RelopushError, match="--reference random: a stochastic agent"):
        run_evaluation(blocker, ["random"], "unused", reference="random")
    with pytest.raises(RelopushError, match="--group g: boss is not one of the agents"):
        run_evaluation(blocker, ["random"], "unused", groups={"g": ["boss"]})
    with pytest.raises(RelopushError, match="--group h: random is already in the group g"):
        run_evaluation(blocker, ["random"], "unused", groups={"g": ["random"], "h": ["random"]})
    with pytest.raises(RelopushError, match="--group random: the label names another agent"):
        run_evaluation(blocker, ["random", "boss"], "unused", groups={"random": ["boss"]})
    with pytest.raises(RelopushError, match="give at least one seed, each once"):
        run_evaluation(blocker, ["random"], "unused", seeds=[1, 1])
    with pytest.raises(RelopushError, match="--split push-one: a low-level split"):
        run_evaluation([], ["boss"], "unused", splits=["push-one"])
    with pytest.raises(RelopushError, match="no rooms: give --split or --suite"):
        run_evaluation([], ["boss"], "unused")
    assert not (tmp_path / "unused").exists()


def test_the_command_line_runs_a_split_with_seeds_and_groups(evaluated, capsys):
    out, split, _ = evaluated
    argv = ["evaluate", "--split", split, "--agents", "boss,random", "--n-seeds", "2", "--no-progress",
            "--group", "all=boss,planner-choice", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "0 run, 12 already done" in printed
    assert "reference boss" in printed
    assert "| all (boss, planner-choice) | 2 |" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--split", "rooms-6-8", "--episodes", "3"], "--episodes is a flag of the low level"),
        (["--split", "rooms-6-8", "push-one"], "task-level and low-level splits cannot be evaluated together"),
        (["--split", "push-one", "--env", "relopush/Rearrange-v0"], "splits of relopush/PushOne-v0, not of --env"),
        (["--split", "push-one", "--physics"], "--physics is a flag of the task level"),
        (["--env", "relopush/PushOne-v0", "--episodes", "3", "--suite", "icra-3#0"], "--suite is a flag of the task"),
        (["--env", "relopush/PushOne-v0", "--episodes", "3", "--scorer", "x"], "--scorer is a flag of the task"),
        (["--split", "rooms-6-8", "--group", "g=boss", "--group", "g=random"], "--group: a label given twice"),
        (["--split", "rooms-6-8", "--split", "nonexistent"], "no splits configuration 'nonexistent'"),
    ],
)
def test_the_command_line_refuses_flags_of_the_other_level(flags, message, tmp_path, capsys):
    assert main(["evaluate", "--agents", "boss", *flags, "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_old_first_seed_flag_is_not_read_as_the_seeds(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--split", "rooms-6-8", "--agents", "random", "--seed", "5", "--out", str(tmp_path)])
    assert "unrecognized arguments: --seed 5" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["report.md", "report.png"])
def test_a_report_that_cannot_be_written_is_refused_before_any_evaluation(tmp_path, name):
    os_link = tmp_path / name
    os_link.symlink_to(tmp_path / "elsewhere")
    with pytest.raises(RelopushError, match=f"{name}: is a symbolic link"):
        run_evaluation([str(DATA / "blocker.json")], ["boss"], tmp_path)
    assert not (tmp_path / "evaluation.csv").exists()


def test_rows_of_a_learned_planner_are_keyed_by_its_scorer(tmp_path):
    pytest.importorskip("torch")
    import json
    import shutil

    from agents.learning.scorer import default_model_dir

    scorer = tmp_path / "scorer"
    shutil.copytree(default_model_dir(), scorer)
    run_evaluation([str(DATA / "blocker.json")], ["boss-learned"], tmp_path / "out")  # the shipped scorer
    assert (
        run_evaluation([str(DATA / "blocker.json")], ["boss-learned"], tmp_path / "out", scorer=str(scorer)).ran == 0
    )  # same files
    meta = json.loads((scorer / "scorer.json").read_text())
    (scorer / "scorer.json").write_text(json.dumps({**meta, "command": "another model"}))
    with pytest.raises(RelopushError, match="another scenario or agent"):
        run_evaluation([str(DATA / "blocker.json")], ["boss-learned"], tmp_path / "out", scorer=str(scorer))
    with pytest.raises(RelopushError, match=r"--scorer .*: not used by boss"):
        run_evaluation([str(DATA / "blocker.json")], ["boss", "random"], tmp_path / "other", scorer=str(scorer))
