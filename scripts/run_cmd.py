"""``relopush execute``, ``relopush demo`` and ``relopush execute-bench``: plans executed in physics.

``execute`` runs a plan file in ``relopush/Push-v0`` with the expert (:mod:`agents.control.expert`); ``demo`` is the
main job (``make run``): plan a scenario, execute the plan, write the plan, its picture and an animation of the
episode; ``execute-bench`` executes every plan a ``relopush bench`` run kept. Exit status: 0 when every box ended
at its goal, 1 when not (or planning failed), 2 for bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from relopush_env.errors import RelopushError
from scripts.args import (
    add_batch_arguments,
    box_slots,
    check_batch_arguments,
    non_negative_int,
    positive_float,
    positive_int,
)
from scripts.plan_cmd import PLANNER_HELP
from scripts.scenario_cmd import TARGET_HELP

#: Pixels per metre of animation frames (a 4 x 5.2 m workspace: 352 x 458 pixels).
ANIMATION_SCALE = 80.0
#: Frames per second of animations.
ANIMATION_FPS = 12.0
#: Simulated seconds between frames at first (the recorder doubles it to stay within ANIMATION_MAX_FRAMES).
ANIMATION_PERIOD_S = 0.25
MAX_BOXES_HELP = (
    "box slots of the environment's observation (default: 16, or the scenario's box count when it has more)"
)
#: Most frames of an animation (a boss-8 episode of about 270 s: one frame per simulated second, 12x speed).
ANIMATION_MAX_FRAMES = 300


def register(sub: Any) -> None:
    """Add ``execute``, ``demo`` and ``execute-bench`` to the sub-parsers of ``relopush``."""
    e = sub.add_parser(
        "execute",
        help="execute a plan in physics",
        description="Execute a plan in the physics environment relopush/Push-v0 with the expert (path tracking "
        "through actions; replanning from the physical state when boxes drift), print per-box final errors, "
        "contact losses, time and replans, and optionally write an animation. Exits 0 when every box ends at its "
        "goal (0.03 m, 0.10 rad), 1 otherwise.",
    )
    e.add_argument("target", metavar="TARGET", help="the plan's scenario: " + TARGET_HELP)
    e.add_argument("plan", metavar="PLAN", help="a plan JSON file (relopush plan --out)")
    e.add_argument("--gif", metavar="FILE.gif", help="write an animation of the episode (GIF)")
    e.add_argument("--mp4", metavar="FILE.mp4", help="write an animation of the episode (MP4, H.264)")
    e.add_argument("--seed", type=non_negative_int, default=0, metavar="N", help="seed of the episode (default 0)")
    e.add_argument("--no-replan", action="store_true", help="open loop: never replan")
    e.add_argument("--config", default="expert", metavar="NAME", help="expert settings: a name or YAML file")
    e.add_argument("--max-boxes", type=box_slots, metavar="N", help=MAX_BOXES_HELP)
    e.add_argument(
        "--force",
        action="store_true",
        help="execute a plan that looks made for another scenario (another name, robot start or first box pose)",
    )
    e.set_defaults(handler=run_execute)

    d = sub.add_parser(
        "demo",
        help="the main job: plan a scenario, execute it in physics, write plan, picture and animation",
        description="Plan a scenario, execute the plan in physics with the expert, print a summary (planning "
        "time, lengths, executed success and errors) and write OUT/plan.json, OUT/plan.png and OUT/episode.gif. "
        "Exits 0 when the plan was found and every box ended at its goal, 1 otherwise.",
    )
    d.add_argument("--scenario", default="boss-8#0", metavar="TARGET", help="one scenario (default boss-8#0)")
    d.add_argument("--planner", default="boss", metavar="NAME", help=PLANNER_HELP)
    d.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    d.add_argument(
        "--time-limit", type=positive_float, metavar="S", help="planning budget in seconds (default: the planner's)"
    )
    d.add_argument("--max-boxes", type=box_slots, metavar="N", help=MAX_BOXES_HELP)
    d.set_defaults(handler=run_demo)

    b = sub.add_parser(
        "execute-bench",
        help="execute every plan of a planner benchmark folder in physics",
        description="Execute every successful plan kept by 'relopush bench --out DIR' (DIR/plans/) with the "
        "expert and write DIR/execution.csv (one row per instance, written as they finish: a rerun skips rows "
        "already there) and DIR/execution.md (per family: executed success rate, final box errors, replanning, "
        "contact losses). With --no-replan: DIR/execution-open-loop.csv and .md.",
    )
    b.add_argument("dir", metavar="DIR", help="a planner benchmark folder (results.csv, plans/)")
    b.add_argument(
        "--suite",
        nargs="+",
        metavar="TARGET",
        help="the suites the benchmark ran on, to find instances by name (default: the instance names, which name"
        " the published families): " + TARGET_HELP,
    )
    b.add_argument("--limit", type=positive_int, metavar="N", help="only the first N instances of each family")
    b.add_argument("--seed", type=non_negative_int, default=0, metavar="N", help="seed of every episode (default 0)")
    b.add_argument("--no-replan", action="store_true", help="open loop: never replan")
    b.add_argument("--config", default="expert", metavar="NAME", help="expert settings: a name or YAML file")
    b.add_argument("--max-boxes", type=box_slots, metavar="N", help=MAX_BOXES_HELP + "; for every plan")
    add_batch_arguments(b)
    b.set_defaults(handler=run_execute_bench)


def _expert_config(args: argparse.Namespace) -> Any:
    from agents.control.expert import load_expert_config

    overrides = {"replan": False} if args.no_replan else {}
    return load_expert_config(args.config, **overrides)


def _env_kwargs(scenario: Any, max_boxes: int | None) -> dict[str, Any]:
    """Environment overrides of ``--max-boxes`` (none: the expert sizes the environment for the scenario).

    Raises:
        RelopushError: ``--max-boxes`` below the scenario's box count.
    """
    if max_boxes is None:
        return {}
    if max_boxes < len(scenario.objects):
        raise RelopushError(f"--max-boxes {max_boxes}: {scenario.name} has {len(scenario.objects)} boxes")
    return {"max_boxes": max_boxes}


def _execute_recorded(
    scenario: Any, plan: Any, config: Any, seed: int, record: bool, max_boxes: int | None = None
) -> tuple[Any, Any]:
    """Execute, recording frames when asked; returns the report and the recorder (or None)."""
    from agents.control.expert import execute_plan, make_expert_env
    from agents.control.recording import FrameRecorder

    env_kwargs = _env_kwargs(scenario, max_boxes)
    if not record:
        return execute_plan(scenario, plan, config, seed=seed, env_kwargs=env_kwargs), None
    recorder = FrameRecorder(ANIMATION_PERIOD_S, ANIMATION_MAX_FRAMES)
    env = make_expert_env("rgb_array", sized_for=scenario, render_scale=ANIMATION_SCALE, **env_kwargs)
    try:
        report = execute_plan(scenario, plan, config, seed=seed, env=env, observer=recorder)
        recorder.finish(env)
    finally:
        env.close()
    return report, recorder


def run_execute(args: argparse.Namespace) -> int:
    """Execute a plan file, print the report, write the animations; 0 on success, 1 otherwise.

    Every output is checked before anything runs; a failed plan, or one that looks made for another scenario
    (:func:`agents.control.expert.plan_mismatch`), is refused (the latter unless ``--force``).
    """
    from agents.control.expert import plan_mismatch
    from agents.control.recording import check_video_path, save_animation
    from planner.plans import load_plan
    from relopush_env.files import check_output_file
    from relopush_env.scenario import load_scenario

    videos = []
    for flag, name, suffix in (("--gif", args.gif, ".gif"), ("--mp4", args.mp4, ".mp4")):
        if name is not None:
            if Path(name).suffix.lower() != suffix:
                raise RelopushError(f"{flag}: expected a {suffix} file name, got {name!r}")
            videos.append(check_output_file(check_video_path(name)))
    config = _expert_config(args)
    scenario = load_scenario(args.target)
    plan = load_plan(args.plan)
    if not plan.success:
        raise RelopushError(f"{args.plan}: the plan reports failure ({plan.reason}); it has nothing to execute")
    mismatch = plan_mismatch(scenario, plan)
    if mismatch is not None:
        if not args.force:
            raise RelopushError(f"{args.plan}: {mismatch}; refusing to execute it (--force executes it anyway)")
        print(f"note: {mismatch}; executing it anyway (--force)")
    report, recorder = _execute_recorded(scenario, plan, config, args.seed, bool(videos), args.max_boxes)
    print(report.summary())
    for path in videos:
        print(f"wrote {save_animation(recorder.frames, path, ANIMATION_FPS)} ({len(recorder.frames)} frames)")
    return 0 if report.success else 1


def run_demo(args: argparse.Namespace) -> int:
    """Plan, execute, summarise, write plan.json, plan.png and episode.gif."""
    from agents.control.expert import load_expert_config
    from agents.control.recording import save_animation
    from planner.plans import save_plan
    from planner.registry import plan as run_planner
    from planner.validate import validate_plan
    from relopush_env.files import check_output_file
    from relopush_env.render import save_plan_picture
    from relopush_env.scenario import load_scenario

    out = Path(args.out)
    config = load_expert_config()
    scenario = load_scenario(args.scenario)
    _env_kwargs(scenario, args.max_boxes)  # a bad --max-boxes is refused before planning
    for name in ("plan.json", "plan.png", "episode.gif"):
        check_output_file(out / name)
    print(f"planning {scenario.name} ({len(scenario.objects)} boxes) with {args.planner} ...", flush=True)
    plan = run_planner(scenario, args.planner, args.time_limit)
    m = plan.metrics
    if not plan.success:
        print(f"  planning failed after {plan.planning_time_s:.1f} s: {plan.reason}")
        print(f"wrote {save_plan(plan, out / 'plan.json')}")
        return 1
    print(
        f"  planned in {plan.planning_time_s:.1f} s: {len(plan.steps)} steps, pushing {m.push_length_m:.2f} m,"
        f" transit {m.transit_length_m:.2f} m, total {m.total_length_m:.2f} m; {m.n_prerelocations}"
        f" prerelocations, {m.n_relocations} relocations"
    )
    print(f"  validator: {validate_plan(scenario, plan).summary()}")
    print(f"wrote {save_plan(plan, out / 'plan.json')}")
    print(f"wrote {save_plan_picture(scenario, plan, out / 'plan.png')}")
    print("executing the plan in physics ...", flush=True)
    report, recorder = _execute_recorded(scenario, plan, config, 0, True, args.max_boxes)
    print(report.summary())
    gif = save_animation(recorder.frames, out / "episode.gif", ANIMATION_FPS)
    print(f"wrote {gif} ({len(recorder.frames)} frames, {recorder.period_s:g} s simulated per frame)")
    return 0 if report.success else 1


def run_execute_bench(args: argparse.Namespace) -> int:
    """Execute the kept plans of a benchmark folder with a progress bar; print where the results are."""
    from tqdm import tqdm

    from scripts.benchmarks.execution import run_execution_bench

    check_batch_arguments(args)
    config = _expert_config(args)
    with tqdm(desc="execute", unit="plan", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = run_execution_bench(
            args.dir, config, args.seed, args.limit, progress, args.suite, args.max_boxes, args.jobs, args.backend,
            args.address,
        )  # fmt: skip
    ok = sum(1 for r in outcome.rows if r["success"] == "1")
    print(
        f"{outcome.ran} executed, {outcome.skipped} already done, {outcome.not_planned} without a plan;"
        f" {ok}/{len(outcome.rows)} reached every goal"
    )
    print(f"wrote {outcome.csv_path}, {outcome.summary_path}")
    return 0
