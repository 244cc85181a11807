"""``relopush plan``, ``bench`` and ``scaling``: plan one instance, benchmark planners, draw their scaling."""

from __future__ import annotations

import argparse
from collections import Counter
from typing import Any

from scripts.args import add_batch_arguments, check_batch_arguments, name_list, picture, positive_float, positive_int
from scripts.scenario_cmd import TARGET_HELP

PLANNER_HELP = (
    "planner name: boss (ReloPush-BOSS, default), boss-lazy, boss-learned, relopush, relopush-b, relopush-bo, "
    "mp-only; or a planner YAML file"
)
SCORER_HELP = (
    "model folder of the learned scorer used by boss-learned, or a shipped one's name: dense (trained with dense "
    "rooms' traces; default: the shipped model of the published and generated families)"
)


def register(sub: Any) -> None:
    """Add ``plan`` and ``bench`` to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "plan",
        help="plan one instance and write the plan",
        description="Plan one instance with a named planner, print a summary (planning time, lengths, counts, the "
        "order of the boxes and the validator's verdict), and write the plan JSON (DESIGN section 3) and a picture.",
    )
    p.add_argument("target", metavar="TARGET", help="one scenario: " + TARGET_HELP)
    p.add_argument("--planner", default="boss", metavar="NAME", help=PLANNER_HELP)
    p.add_argument(
        "--time-limit", type=positive_float, metavar="S", help="planning budget in seconds (default: the planner's)"
    )
    p.add_argument("--out", required=True, metavar="PLAN.json", help="where to write the plan (JSON, atomically)")
    p.add_argument("--png", type=picture, metavar="FILE", help="also draw the plan (.png, .pdf or .svg)")
    p.add_argument("--scorer", metavar="DIR", help=SCORER_HELP)
    p.set_defaults(handler=run_plan)

    b = sub.add_parser(
        "bench",
        help="benchmark planners on instance suites",
        description="Run planners on every instance of the suites, in parallel worker processes (one instance per "
        "process), and write DIR/results.csv (one row per instance and planner, written as they finish: a rerun "
        "skips rows already there), DIR/summary.md (per family: success rate, planning times, lengths, beside the "
        "authors' reference figures), DIR/summary.png and DIR/plans/*.json. Failures are rows with their reason.",
    )
    b.add_argument("--suite", nargs="+", required=True, metavar="TARGET", help="instance suites: " + TARGET_HELP)
    b.add_argument(
        "--planners", type=name_list, default=["boss"], metavar="A,B", help="comma-separated planner names or files"
    )
    b.add_argument("--limit", type=positive_int, metavar="N", help="only the first N instances of each suite")
    b.add_argument(
        "--time-limit", type=positive_float, metavar="S", help="planning budget per instance, seconds (default: 120)"
    )
    b.add_argument("--out", required=True, metavar="DIR", help="output folder (created; reused to resume)")
    b.add_argument("--scorer", metavar="DIR", help=SCORER_HELP)
    add_batch_arguments(b)
    b.set_defaults(handler=run_bench_cmd)

    c = sub.add_parser(
        "scaling",
        help="the planners of bench folders against the number of boxes",
        description="Read the results.csv of one or more relopush bench folders, group the rows by planner and by "
        "the number of boxes of their instance, and write OUT/scaling.md and OUT/scaling.csv (per planner and box "
        "count: successes with the Wilson 95 % interval, the median planning time of the solved instances and, "
        "on witnessed instances, the median ratio of the pushing length to the witness plan's) and OUT/scaling.png "
        "(those three against the box count, a line per planner).",
    )
    c.add_argument("folders", nargs="+", metavar="DIR", help="relopush bench output folders (each job in one only)")
    c.add_argument("--out", required=True, metavar="OUT", help="output folder (created; its three files replaced)")
    c.set_defaults(handler=run_scaling_cmd)


def _order(plan: Any) -> str:
    parts = []
    for step in plan.steps:
        if step.kind == "push" and step.role == "delivery":
            parts.append(step.object)
    return ", ".join(parts)


def run_plan(args: argparse.Namespace) -> int:
    """Plan, validate, summarise, write; 0 when a plan was found, 1 otherwise."""
    from agents.learning.scorer import checked_scorer, scorer_for
    from planner.plans import save_plan
    from planner.registry import plan, resolve_planner
    from planner.validate import validate_plan
    from relopush_env.files import check_output_file
    from relopush_env.scenario import load_scenario

    check_output_file(args.out)
    if args.png:
        check_output_file(args.png)
    scenario = load_scenario(args.target)
    config = resolve_planner(args.planner, args.time_limit)
    checked_scorer([config], args.scorer)
    result = plan(scenario, config, scorer=scorer_for(config, args.scorer))
    written = [save_plan(result, args.out)]
    if args.png:
        from relopush_env.render import save_plan_picture

        written.append(save_plan_picture(scenario, result, args.png))
    m = result.metrics
    verdict = "succeeded" if result.success else f"failed: {result.reason}"
    print(f"{result.scenario} with {result.planner}: {verdict} ({result.planning_time_s:.2f} s)")
    if result.success:
        kinds = Counter(s.kind for s in result.steps)
        roles = Counter(s.role for s in result.steps if s.kind == "push")
        role_text = ", ".join(f"{n} {r}" for r, n in sorted(roles.items()))
        print(f"  pushing {m.push_length_m:.2f} m, transit {m.transit_length_m:.2f} m, total {m.total_length_m:.2f} m")
        print(
            f"  {m.n_prerelocations} prerelocations, {m.n_relocations} relocations, {m.n_backtracks} backtracks,"
            f" {m.n_expanded} search nodes"
        )
        print(f"  {len(result.steps)} steps: {kinds['transit']} transits, {kinds['push']} pushes ({role_text})")
        print(f"  delivery order: {_order(result)}")
        report = validate_plan(scenario, result)
        print(f"  validator: {report.summary()}")
    else:
        print(f"  {m.n_expanded} search nodes, {m.n_backtracks} backtracks")
    for path in written:
        print(f"wrote {path}")
    return 0 if result.success else 1


def run_bench_cmd(args: argparse.Namespace) -> int:
    """Run the benchmark with a progress bar and print where the results are."""
    from tqdm import tqdm

    from scripts.benchmarks.planners import run_bench

    check_batch_arguments(args)
    with tqdm(desc="bench", unit="run", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = run_bench(
            args.suite, args.planners, args.out, args.limit, args.time_limit, args.jobs, progress, args.scorer,
            args.backend, args.address,
        )  # fmt: skip
    solved = sum(1 for r in outcome.rows if r["success"] == "1")
    print(f"{outcome.ran} run, {outcome.skipped} already done; {solved}/{len(outcome.rows)} solved")
    out = outcome.out_dir
    print(f"wrote {out / 'results.csv'}, {out / 'summary.md'}, {out / 'summary.png'}, {out / 'plans'}/")
    return 0


def run_scaling_cmd(args: argparse.Namespace) -> int:
    """Write the scaling table and picture and print where they are."""
    from scripts.benchmarks.scaling import run_scaling

    outcome = run_scaling(args.folders, args.out)
    for p in outcome.points:
        print(f"{p.planner:>14} {p.n_boxes:3d} boxes: {p.solved}/{p.instances} solved, "
              f"median {p.median_time_s:.1f} s")  # fmt: skip
    print("wrote " + ", ".join(str(f) for f in outcome.files))
    return 0
