"""``relopush families list|show|generate|certify``: the generated instance families."""

from __future__ import annotations

import argparse
import json
from typing import Any

from scripts.args import add_batch_arguments, check_batch_arguments, positive_int


def register(sub: Any) -> None:
    """Add the ``families`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "families",
        help="list, describe, generate and certify the generated instance families",
        description="The generated instance families of configs/families/: drawn families (gen-*: boxes and goals "
        "drawn at load time) and witnessed families (dense-*: goals made by a sequence of valid pushes, shipped "
        "with that witness).",
    )
    fsub = p.add_subparsers(dest="families_command", metavar="SUBCOMMAND", required=True)

    ls = fsub.add_parser("list", help="one line per family", description="Print one line per family: name, "
                         "purpose, size, box counts, rooms, and whether it is witnessed.")  # fmt: skip
    ls.set_defaults(handler=run_list)

    show = fsub.add_parser(
        "show",
        help="the settings of families, and a witnessed family's statistics",
        description="Print the settings of each family as YAML; for a witnessed family also the statistics of its "
        "shipped instances (boxes, rooms, moves per box, pushes made possible by earlier moves, goals on other "
        "boxes' starts, generation times).",
    )
    show.add_argument("names", nargs="+", metavar="NAME", help="family names (relopush families list)")
    show.set_defaults(handler=run_show)

    gen = fsub.add_parser(
        "generate",
        help="generate the instances of a witnessed family and write its file",
        description="Generate every instance of a witnessed family: box starts drawn from the family's seed, goals "
        "made by a random sequence of valid pushes with the planner's motion model (Dubins pushes at r_push, "
        "swept checks, transits), one work file per instance (a rerun resumes), then the family file: by default "
        "the shipped one, relopush_env/data/families/NAME.json.gz. Deterministic for the family's seed.",
    )
    gen.add_argument("name", metavar="NAME",
                     help="a witnessed family (dense-16, dense-20, dense-24, dense-train), or a family's YAML file "
                     "(with --out)")  # fmt: skip
    gen.add_argument("--work", default="out/families", metavar="DIR",
                     help="work folder, one file per instance in DIR/NAME/ (default out/families)")  # fmt: skip
    gen.add_argument("--out", metavar="FILE", help="family file to write (default: the shipped file of the family)")
    add_batch_arguments(gen)
    gen.set_defaults(handler=run_generate)

    cert = fsub.add_parser(
        "certify",
        help="count the instances a certificate proves unsolvable",
        description="Check the first instances of each family, as drawn (before an evaluation family replaces the "
        "draws the certificate rejects), with the certificate of unsolvability: a box that can never be pushed "
        "but is not at its goal, or whose goal leaves the robot no contact pose inside the workspace. Print the "
        "count and the first reasons. Sound: an instance it names has no valid plan at all.",
    )
    cert.add_argument("names", nargs="+", metavar="NAME", help="family names")
    cert.add_argument("--limit", type=positive_int, metavar="N",
                      help="instances checked per family (default: the first 1000, or all if fewer)")  # fmt: skip
    cert.set_defaults(handler=run_certify)


def run_list(args: argparse.Namespace) -> int:
    """One line per family."""
    from relopush_env.families import family_names, load_family

    for name in family_names():
        f = load_family(name)
        rooms = ", ".join(f"{w:g}x{h:g}" for w, h in f.rooms)
        kind = "witnessed" if f.is_witnessed else "drawn"
        print(f"{name}: {f.purpose}, {f.size} instances, {f.n_boxes[0]}-{f.n_boxes[1]} boxes, rooms {rooms}, {kind}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    """The settings of each family and a witnessed family's statistics, as YAML."""
    import yaml

    from relopush_env.config import to_mapping
    from relopush_env.families import load_family, shipped_witnessed

    for name in args.names:
        family = load_family(name)
        doc: dict[str, Any] = {"settings": to_mapping(family)}
        if family.is_witnessed:
            doc["stats"] = shipped_witnessed(family).stats
        print(yaml.safe_dump({name: doc}, sort_keys=False, default_flow_style=None), end="")
    return 0


def run_generate(args: argparse.Namespace) -> int:
    """Generate with a progress bar and print the family's statistics."""
    from tqdm import tqdm

    from scripts.families import generate_family

    check_batch_arguments(args)
    with tqdm(desc=args.name, unit="instance", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = generate_family(args.name, args.work, args.out, args.jobs, progress, args.backend, args.address)
    print(f"{outcome.ran} generated, {outcome.skipped} already done; wrote {outcome.path}")
    print(json.dumps(outcome.stats))
    return 0


def run_certify(args: argparse.Namespace) -> int:
    """Count certified-unsolvable instances per family."""
    from scripts.families import count_unsolvable

    for name in args.names:
        count = count_unsolvable(name, args.limit)
        print(f"{count.family}: {len(count.unsolvable)} of the first {count.checked} proven unsolvable")
        for index, reason in count.unsolvable[:10]:
            print(f"  {count.family}#{index}: {reason}")
    return 0
