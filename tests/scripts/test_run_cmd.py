import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
from helpers import DATA, twenty_box_scenario

import agents.control.recording
from planner.plans import Plan, TransitStep, load_plan, path_metrics, save_plan
from relopush_env.render import render_frame
from relopush_env.scenario import load_scenario, save_scenario
from scripts.cli import main
from scripts.run_cmd import ANIMATION_SCALE

STRAIGHT = str(DATA / "straight_push.json")


def plan_file(tmp_path):
    path = tmp_path / "plan.json"
    assert main(["plan", STRAIGHT, "--out", str(path)]) == 0
    return path


def test_execute_prints_the_report_and_writes_a_gif(tmp_path, capsys):
    plan = plan_file(tmp_path)
    capsys.readouterr()
    gif = tmp_path / "ep.gif"
    assert main(["execute", STRAIGHT, str(plan), "--gif", str(gif), "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "straight-push: executed boss plan in physics: succeeded" in out
    assert "1/1 boxes at their goals" in out
    assert "0 replans" in out
    assert f"wrote {gif}" in out
    frames = iio.imread(gif, index=None)
    assert frames.ndim == 4
    assert len(frames) > 10
    assert frames.shape[-1] in (3, 4)


def test_execute_writes_an_mp4(tmp_path, capsys):
    plan = plan_file(tmp_path)
    capsys.readouterr()
    mp4 = tmp_path / "ep.mp4"
    assert main(["execute", STRAIGHT, str(plan), "--mp4", str(mp4)]) == 0
    out = capsys.readouterr().out
    n_frames = int(out.split(f"wrote {mp4} (")[1].split(" frames")[0])
    assert n_frames > 10
    gen = imageio_ffmpeg.read_frames(str(mp4))
    try:
        meta = next(gen)
        assert sum(1 for _ in gen) == n_frames
    finally:
        gen.close()
    # The environment's frames at the animation scale, padded to even sizes.
    sc = load_scenario(STRAIGHT)
    h, w, _ = render_frame(sc, sc.robot.pose, sc.box_poses(), scale=ANIMATION_SCALE).shape
    assert tuple(meta["size"]) == (w + w % 2, h + h % 2)


def test_execute_exit_codes(tmp_path, capsys, monkeypatch):
    plan = load_plan(plan_file(tmp_path))
    xs = np.linspace(0.5, -0.5, 21)
    into_wall = TransitStep(np.c_[xs, np.full_like(xs, 2.6), np.zeros_like(xs), -np.ones_like(xs)])
    bad = Plan(plan.scenario, plan.planner, True, None, 0.0, path_metrics([into_wall]), (into_wall,))
    bad_path = save_plan(bad, tmp_path / "wall.json")
    assert main(["execute", STRAIGHT, str(bad_path), "--no-replan"]) == 1
    assert "failed: the environment stopped the car (robot_wall)" in capsys.readouterr().out
    assert main(["execute", STRAIGHT, str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["execute", STRAIGHT, str(bad_path), "--gif", str(tmp_path / "x.png")]) == 2
    assert "--gif: expected a .gif file name" in capsys.readouterr().err
    monkeypatch.setattr(agents.control.recording, "mp4_available", lambda: False)
    assert main(["execute", STRAIGHT, str(bad_path), "--mp4", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "needs the imageio-ffmpeg package" in err
    assert main(["execute", STRAIGHT, str(bad_path), "--config", "nothere"]) == 2


def test_demo_writes_plan_picture_and_animation(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--scenario", STRAIGHT, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "planned in" in text
    assert "validator: valid" in text
    assert "succeeded" in text
    for name in ("plan.json", "plan.png", "episode.gif"):
        assert (out / name).stat().st_size > 0
    assert load_plan(out / "plan.json").success
    assert len(iio.imread(out / "episode.gif", index=None)) > 10


def test_execute_bench_command(tmp_path, capsys):
    bench = tmp_path / "bench"
    assert main(["bench", "--suite", STRAIGHT, "--out", str(bench), "--no-progress"]) == 0
    assert main(["execute-bench", str(bench), "--suite", STRAIGHT, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "1 executed, 0 already done, 0 without a plan; 1/1 reached every goal" in out
    assert (bench / "execution.csv").is_file()
    assert (bench / "execution.md").is_file()
    assert main(["execute-bench", str(tmp_path / "nothing"), "--no-progress"]) == 2


def test_execute_sizes_the_environment_for_twenty_boxes(tmp_path, capsys):
    scenario = str(save_scenario(twenty_box_scenario(), tmp_path / "twenty.json"))
    plan = tmp_path / "plan.json"
    assert main(["plan", scenario, "--out", str(plan)]) == 0
    capsys.readouterr()
    assert main(["execute", scenario, str(plan)]) == 0
    assert "20/20 boxes at their goals" in capsys.readouterr().out
    assert main(["execute", scenario, str(plan), "--max-boxes", "12"]) == 2
    assert capsys.readouterr().err == "relopush: error: --max-boxes 12: twenty has 20 boxes\n"
    assert main(["demo", "--scenario", scenario, "--max-boxes", "19", "--out", str(tmp_path / "d")]) == 2
    assert "--max-boxes 19: twenty has 20 boxes" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_execute_refuses_a_plan_of_another_scenario_unless_forced(tmp_path, capsys):
    import json

    plan = plan_file(tmp_path)
    capsys.readouterr()
    data = json.loads((DATA / "straight_push.json").read_text())
    # Another name only: the same instance saved under another name.
    renamed = tmp_path / "renamed.json"
    renamed.write_text(json.dumps({**data, "name": "other"}))
    assert main(["execute", str(renamed), str(plan)]) == 2
    assert capsys.readouterr().err == (
        f"relopush: error: {plan}: the plan is for scenario 'straight-push', not 'other'; refusing to execute it"
        " (--force executes it anyway)\n"
    )
    assert main(["execute", str(renamed), str(plan), "--force"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("note: the plan is for scenario 'straight-push', not 'other'; executing it anyway (--force)")
    assert "1/1 boxes at their goals" in out
    # The same name, another instance: the robot starts elsewhere, or the first pushed box stands elsewhere.
    moved_robot = tmp_path / "moved_robot.json"
    moved_robot.write_text(json.dumps({**data, "robot": {"pose": [0.5, 2.0, 0.0]}}))
    assert main(["execute", str(moved_robot), str(plan)]) == 2
    assert "the plan starts the robot at (0.500, 2.600, 0.000), but 'straight-push' starts it at (0.500, 2.000" in (
        capsys.readouterr().err
    )
    moved_box = tmp_path / "moved_box.json"
    moved_box.write_text(json.dumps({**data, "objects": [{"id": "b1", "pose": [1.5, 2.7, 0.0]}]}))
    assert main(["execute", str(moved_box), str(plan)]) == 2
    err = capsys.readouterr().err
    assert (
        "the plan's first push finds 'b1' at (1.500, 2.600, 0.000), but 'straight-push' has it at (1.500, 2.700" in err
    )
    assert err.count("\n") == 1


def test_execute_refuses_a_failed_plan_naming_the_file(tmp_path, capsys):
    from planner.plans import failed_plan

    failed = save_plan(
        failed_plan("straight-push", "boss", "time limit of 5 s reached", 5.0, failure="time_limit"),
        tmp_path / "f.json",
    )
    assert main(["execute", STRAIGHT, str(failed)]) == 2
    assert capsys.readouterr().err == (
        f"relopush: error: {failed}: the plan reports failure (time limit of 5 s reached); it has nothing to execute\n"
    )


def test_plan_mismatch_accepts_the_plans_own_scenario(tmp_path):
    from dataclasses import replace

    from agents.control.expert import plan_mismatch
    from planner.plans import PushStep

    sc = load_scenario(STRAIGHT)
    plan = load_plan(plan_file(tmp_path))
    assert plan_mismatch(sc, plan) is None
    transit, push = plan.steps
    assert isinstance(push, PushStep)
    alien = PushStep("zz", push.role, push.path, push.object_start, push.object_end)
    assert plan_mismatch(sc, replace(plan, steps=(transit, alien))) == (
        "the plan pushes 'zz', which 'straight-push' does not have"
    )


def test_size_flags_are_bounded(capsys):
    import pytest

    from relopush_env.envs.push import MAX_BOXES

    for argv in (
        ["execute", STRAIGHT, "plan.json", "--max-boxes", "100000000"],
        ["demo", "--max-boxes", "100000000"],
        ["execute-bench", "out", "--max-boxes", "100000000"],
        ["microbench", "env", "--boxes", "1,100000000"],
    ):
        with pytest.raises(SystemExit) as stopped:
            main(argv)
        assert stopped.value.code == 2
        assert f"expected a whole number in [1, {MAX_BOXES:,}], the most box slots of an environment, got " \
            "100,000,000" in capsys.readouterr().err  # fmt: skip
    for argv in (
        ["bench", "--suite", STRAIGHT, "--out", "o", "--jobs", "100000"],
        ["evaluate", "--env", "relopush/PushOne-v0", "--agents", "random", "--out", "o", "--episodes", "10000000000"],
        ["microbench", "dubins", "--pairs", "1000000000000"],
        ["evaluate", "--suite", STRAIGHT, "--agents", "random", "--out", "o", "--n-seeds", "1000000000000"],
        ["microbench", "transit", "--instances", "-3"],
    ):
        with pytest.raises(SystemExit):
            main(argv)
        assert "expected a whole number in [" in capsys.readouterr().err


def test_more_jobs_than_cores_are_warned_of(tmp_path, capsys, monkeypatch):
    import scripts.args

    monkeypatch.setattr(scripts.args, "available_cores", lambda: 1)
    assert main(["bench", "--suite", STRAIGHT, "--jobs", "2", "--out", str(tmp_path), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "relopush: warning: --jobs 2 is more than the 1 cores of this machine: the tasks share them" in err
    assert main(["bench", "--suite", STRAIGHT, "--jobs", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "warning" not in capsys.readouterr().err
