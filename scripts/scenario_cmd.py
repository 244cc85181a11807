"""``relopush scenario check|show``: validate and draw scenarios."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import picture

TARGET_HELP = (
    "a family (boss-8, boss-10, boss-12, boss-13, icra-2 ... icra-8), family#i, family#a:b, "
    "a legacy .txt file (optionally #i), or a .json/.yaml scenario file"
)


def register(sub: Any) -> None:
    """Add the ``scenario`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser("scenario", help="check or draw scenarios", description="Check or draw scenarios.")
    ssub = p.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND", required=True)

    check = ssub.add_parser(
        "check",
        help="load scenarios and report every problem",
        description="Load every scenario a target names and print one line per problem: malformed files, and "
        "instances that violate the scenario model (a box partly outside the workspace, overlapping boxes or "
        "goals, the robot on a box). Exits 1 when anything is reported, 0 otherwise.",
    )
    check.add_argument("targets", nargs="+", metavar="TARGET", help=TARGET_HELP)
    check.add_argument("-q", "--quiet", action="store_true", help="print only the problems, no per-target summary")
    check.set_defaults(handler=run_check)

    show = ssub.add_parser(
        "show",
        help="draw one scenario to a picture",
        description="Draw the workspace, the boxes (a tick marks each pushable face), the goals (dashed) and "
        "the robot footprint (bumper thick) of one scenario.",
    )
    show.add_argument("target", metavar="TARGET", help="one scenario: " + TARGET_HELP)
    show.add_argument("--out", required=True, type=picture, metavar="FILE", help="output picture (.png, .pdf or .svg)")
    show.set_defaults(handler=run_show)


def run_check(args: argparse.Namespace) -> int:
    """Check each target; print problems and a summary; 1 if any problem was found."""
    from relopush_env.errors import RelopushError
    from relopush_env.scenario import load_scenarios

    bad = 0
    for target in args.targets:
        try:
            scenarios = load_scenarios(target)
        except RelopushError as exc:
            print(f"{target}: error: {exc}")
            bad += 1
            continue
        invalid = 0
        for sc in scenarios:
            problems = sc.problems()
            if problems:
                invalid += 1
                for msg in problems:
                    print(f"{sc.name}: {msg}")
        bad += invalid
        if not args.quiet:
            print(f"{target}: {len(scenarios)} scenario(s) loaded, {invalid} invalid")
    return 1 if bad else 0


def run_show(args: argparse.Namespace) -> int:
    """Draw one scenario to ``--out``."""
    from relopush_env.files import check_output_file
    from relopush_env.render import save_scenario_picture
    from relopush_env.scenario import load_scenario

    check_output_file(args.out)
    scenario = load_scenario(args.target)
    path = save_scenario_picture(scenario, args.out)
    print(f"wrote {path}")
    return 0
