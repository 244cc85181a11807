"""``relopush validate SCENARIO PLAN``: check a plan with the independent validator (DESIGN section 3)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import non_negative_int, picture
from scripts.scenario_cmd import TARGET_HELP


def register(sub: Any) -> None:
    """Add the ``validate`` command to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "validate",
        help="check a plan against its scenario",
        description="Replay a plan (JSON, DESIGN section 3) in its scenario and check every rule at every sample. "
        "Prints a one-line verdict, one line per violation (step, sample, [rule], message), what each broken rule "
        "means, and the recomputed metrics. Exits 0 when the plan is valid, 1 when it is not, 2 on bad input.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="one scenario: " + TARGET_HELP)
    p.add_argument("plan", metavar="PLAN", help="the plan JSON file")
    p.add_argument(
        "--tolerance-file",
        metavar="YAML",
        help="validator tolerances (keys of planner.validate.ValidationTolerances; missing keys keep defaults)",
    )
    p.add_argument("--max-lines", type=non_negative_int, default=50, metavar="N", help="list at most N violations")
    p.add_argument("--png", type=picture, metavar="OUT", help="also draw the plan to this picture (.png, .pdf or .svg)")
    p.set_defaults(handler=run_validate)


def run_validate(args: argparse.Namespace) -> int:
    """Validate the plan; print the verdict, the violations and the recomputed metrics; 0 valid, 1 invalid."""
    import time

    from planner.plans import load_plan
    from planner.validate import RULES, ValidationTolerances, load_tolerances, validate_plan
    from relopush_env.files import check_output_file
    from relopush_env.scenario import load_scenario

    if args.png:
        check_output_file(args.png)
    scenario = load_scenario(args.scenario)
    plan = load_plan(args.plan)
    tolerances = load_tolerances(args.tolerance_file) if args.tolerance_file else ValidationTolerances()
    t0 = time.perf_counter()
    report = validate_plan(scenario, plan, tolerances)
    elapsed = time.perf_counter() - t0
    head, *listing = report.details(args.max_lines).splitlines()
    print(f"{args.plan}: {head} ({plan.planner} on {scenario.name}, checked in {1e3 * elapsed:.1f} ms)")
    for line in listing:
        print(line + (" (--max-lines N lists more)" if line.startswith("  ... and ") else ""))
    for rule in sorted(report.rules):
        print(f"  [{rule}]: {RULES[rule]}")
    m, c = report.recomputed, plan.metrics
    print(
        f"recomputed metrics: push {m.push_length_m:.4f} m, transit {m.transit_length_m:.4f} m, total"
        f" {m.total_length_m:.4f} m, prerelocations {m.n_prerelocations}, relocations {m.n_relocations}"
        f" (claimed: total {c.total_length_m:.4f} m; backtracks {c.n_backtracks}, expanded {c.n_expanded})"
    )
    if args.png:
        from relopush_env.render import save_plan_picture

        print(f"wrote {save_plan_picture(scenario, plan, args.png)}")
    return 0 if report.ok else 1
