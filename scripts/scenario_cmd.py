"""``relopush scenario check|show``: validate and draw scenarios."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import picture

TARGET_HELP = (
    "a family (boss-8, boss-10, boss-12, boss-13, icra-2 ... icra-8, or a generated one: relopush families list), "
    "family#i, family#a:b, a legacy .txt file (optionally #i), or a .json/.yaml scenario file"
)


def register(sub: Any) -> None:
    """Add the ``scenario`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser("scenario", help="check or draw scenarios", description="Check or draw scenarios.")
    ssub = p.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND", required=True)

    check = ssub.add_parser(
        "check",
        help="load scenarios and report every problem",
        description="Load every scenario a target names and print one line per problem: malformed files, "
        "instances that violate the scenario model (a box partly outside the workspace, overlapping boxes or "
        "goals, the robot on a box), and instances the certificate of unsolvability proves unsolvable (a box that "
        "can never be pushed, or that no push can leave at its goal). For an instance of a witnessed family "
        "(dense-*) the witness plan is rebuilt from its pushes and checked by the validator, and reported. Exits 1 "
        "when anything is reported, 0 otherwise.",
    )
    check.add_argument("targets", nargs="+", metavar="TARGET", help=TARGET_HELP)
    check.add_argument("-q", "--quiet", action="store_true",
                       help="print only the problems: no per-target summary, no line per valid witness")  # fmt: skip
    check.add_argument("--no-witness", action="store_true",
                       help="do not rebuild the witnesses of witnessed instances (a quick check)")  # fmt: skip
    check.add_argument("--witness-out", metavar="DIR",
                       help="write every rebuilt witness plan to DIR/<instance>.json (# written as _)")  # fmt: skip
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
    """Check each target; print problems, witnesses and a summary; 1 if any problem was found."""
    from relopush_env.certificate import certify_unsolvable
    from relopush_env.errors import RelopushError
    from relopush_env.files import prepare_dir
    from relopush_env.scenario import load_scenarios

    out = prepare_dir(args.witness_out) if args.witness_out else None
    bad = 0
    for target in args.targets:
        try:
            scenarios = load_scenarios(target)
        except RelopushError as exc:
            print(f"{target}: error: {exc}")
            bad += 1
            continue
        invalid = unsolvable = witnesses = broken = 0
        for sc in scenarios:
            problems = sc.problems()
            if problems:
                invalid += 1
                for msg in problems:
                    print(f"{sc.name}: {msg}")
                continue
            proof = certify_unsolvable(sc)
            if proof:
                unsolvable += 1
                for msg in proof:
                    print(f"{sc.name}: unsolvable: {msg}")
            if not args.no_witness:
                verdict = _check_witness(sc, out)
                if verdict is not None:
                    witnesses += 1
                    broken += not verdict[0]
                    if not (verdict[0] and args.quiet):
                        print(f"{sc.name}: {verdict[1]}")
        bad += invalid + unsolvable + broken
        if not args.quiet:
            line = f"{target}: {len(scenarios)} scenario(s) loaded, {invalid} invalid, {unsolvable} proven unsolvable"
            if witnesses:
                line += f"; {witnesses} witness(es) rebuilt, {witnesses - broken} valid"
            print(line)
    return 1 if bad else 0


def _check_witness(scenario: Any, out: Any) -> tuple[bool, str] | None:
    """Rebuild and validate the witness of a witnessed instance: (valid, one line), or ``None`` if it has none."""
    from relopush_env.errors import RelopushError
    from relopush_env.families import witness_of

    instance = witness_of(scenario)
    if instance is None:
        return None
    from planner.plans import save_plan
    from planner.validate import validate_plan
    from planner.witness import witness_plan

    try:
        replay = witness_plan(instance)
    except RelopushError as exc:
        return False, f"witness cannot be rebuilt: {exc}"
    report = validate_plan(scenario, replay.plan)
    moves = instance.moves
    times = {1: "once", 2: "twice"}
    by_moves = ", ".join(f"{moves.count(k)} {times.get(k, f'{k} times')}" for k in range(1, max(moves) + 1))
    enabled = sum(replay.enabled)
    line = (
        f"witness of {len(instance.pushes)} pushes (boxes pushed {by_moves}; {enabled} pushes made possible by "
        f"earlier moves): {report.summary()}"
    )
    recorded = tuple(p.enabled for p in instance.pushes)
    if replay.enabled != recorded:
        return False, line + f"; recorded {sum(recorded)} pushes made possible by earlier moves, rebuilt {enabled}"
    if out is not None:
        save_plan(replay.plan, out / (scenario.name.replace("#", "_").replace("/", "_") + ".json"))
    return report.ok, line if report.ok else report.details(10)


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
