"""``relopush checkpoint ...``: the policy checkpoints shipped in the package, and how one is made (docs/design.md 6b).

``list`` shows the shipped checkpoints; ``export`` makes a checkpoint folder from a training folder (the inference
weights and the record); ``record`` adds a shipped checkpoint's evaluation on a split from the tables of
``relopush evaluate``; ``replace`` exports, evaluates and records a shipped name in one command. Shells over
:mod:`agents.learning.checkpoints` and :mod:`agents.evaluation.checkpoints`.
"""

from __future__ import annotations

import argparse
from typing import Any

from relopush_env.errors import RelopushError
from scripts.args import positive_float, positive_int

#: The kinds of checkpoint (agents.learning.checkpoints.FORMATS, spelled out so that --help loads no agent code).
KINDS = ("sac", "bc", "maskable-ppo")


def register(sub: Any) -> None:
    """Add the ``checkpoint`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "checkpoint",
        help="the policy checkpoints shipped in the package (list), and how one is made (export, record, replace)",
        description="Policy checkpoints: a trained policy's inference weights (policy.pt) with its record "
        "(checkpoint.json: the training commands, settings, data, seeds, times, versions and the recorded "
        "evaluation) and a README made from it. Shipped ones live in agents/data/checkpoints/NAME/ and are "
        "loaded by name (relopush evaluate --agents NAME; load_policy(KIND, NAME)); docs/guide/checkpoints.rst.",
    )
    csub = p.add_subparsers(dest="checkpoint_command", metavar="SUBCOMMAND", required=True)
    ls = csub.add_parser("list", help="list the shipped checkpoints", description="Print every shipped checkpoint: "
                         "its name, kind, environment and recorded success with its interval.")  # fmt: skip
    ls.set_defaults(handler=run_list_cmd)

    e = csub.add_parser(
        "export",
        help="make a checkpoint folder from a training folder",
        description="Load the model of a training folder (relopush train-sac, train-bc or train-rearrange), keep "
        "the state_dict of what inference needs (the actor of SAC + HER and BC, the policy of MaskablePPO) as "
        "DIR/policy.pt, and write DIR/checkpoint.json (the architecture, the training folder's settings, data, "
        "seeds and figures, the commands with their times, the machine, the versions) and DIR/README.md. DIR is "
        "replaced as a whole; its name is the checkpoint's. Then evaluate it by name (relopush evaluate --agents "
        "NAME) and record the evaluation (relopush checkpoint record).",
    )
    e.add_argument("--out", required=True, metavar="DIR",
                   help="the checkpoint folder, e.g. agents/data/checkpoints/NAME to ship it")  # fmt: skip
    _training_arguments(e)
    e.set_defaults(handler=run_export_cmd)

    r = csub.add_parser(
        "record",
        help="record a shipped checkpoint's evaluation on a split",
        description="Read the rows relopush evaluate wrote for the shipped checkpoint NAME (the agent of that "
        "name) on every unit of the split, and write into its checkpoint.json and README.md the protocol's "
        "figures: success with the Wilson 95 % interval, the paired comparison with the reference, the means, the "
        "other runs of the split, and the outcomes of its first units (which the tests measure again).",
    )
    r.add_argument("name", metavar="NAME", help="the shipped checkpoint")
    r.add_argument("--evaluation", required=True, metavar="DIR", help="the folder of relopush evaluate --out")
    r.add_argument("--split", required=True, metavar="NAME", help="the split it was evaluated on")
    r.add_argument("--command", required=True, metavar="CMD", help="the relopush evaluate command, as run")
    r.add_argument("--machine", required=True, metavar="TEXT", help="the machine and its load during the evaluation")
    _record_arguments(r)
    r.set_defaults(handler=run_record_cmd)

    s = csub.add_parser(
        "replace",
        help="ship a training folder's policy under a name: export, evaluate on a split, record (one command)",
        description="Export the model of a training folder as the shipped checkpoint NAME "
        "(agents/data/checkpoints/NAME, replaced as a whole), evaluate it and the reference on every unit of the "
        "split as relopush evaluate does (into --evaluation DIR, resumed there), and record that evaluation. The "
        "same as relopush checkpoint export, relopush evaluate --split SPLIT --agents REFERENCE,NAME and relopush "
        "checkpoint record run in turn; the recorded evaluation command is that relopush evaluate command.",
    )
    s.add_argument("name", metavar="NAME", help="the shipped checkpoint to make or replace")
    _training_arguments(s)
    s.add_argument("--split", required=True, metavar="NAME", help="the split to evaluate it on")
    s.add_argument("--evaluation", required=True, metavar="DIR",
                   help="the evaluation folder (relopush evaluate --out; a fresh one: rows of the replaced weights "
                   "under the name are refused)")  # fmt: skip
    s.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                   help="evaluation processes (default %(default)s)")  # fmt: skip
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    _record_arguments(s)
    s.set_defaults(handler=run_replace_cmd)


def _training_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of what made a model: its folder, kind, description, commands with their times, machine."""
    p.add_argument("--kind", required=True, choices=KINDS, help="the kind of the training folder's model")
    p.add_argument("--model", required=True, metavar="DIR", help="the training folder (its model.zip and record)")
    p.add_argument("--description", required=True, metavar="TEXT", help="a sentence or two on the policy")
    p.add_argument("--command", dest="commands", action="append", required=True, metavar="CMD",
                   help="a command that made the model, as run ('relopush train-sac ...'); repeat in order "
                   "(a dataset's first)")  # fmt: skip
    p.add_argument("--wall-s", action="append", type=positive_float, required=True, metavar="S",
                   help="the wall time of each --command, seconds (one each, in order)")  # fmt: skip
    p.add_argument("--cpu-s", action="append", type=positive_float, required=True, metavar="S",
                   help="the CPU time of each --command (user + system, children included), seconds")  # fmt: skip
    p.add_argument("--machine", required=True, metavar="TEXT",
                   help="the machine and its load while the commands ran")  # fmt: skip


def _record_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of what is recorded of an evaluation besides its rows."""
    p.add_argument(
        "--reference",
        metavar="AGENT",
        help="the agent it is paired with (default expert at the low level, boss at the task level)",
    )
    p.add_argument("--units", type=positive_int, default=10, metavar="N",
                   help="outcomes of the first N units to record (default %(default)s)")  # fmt: skip
    p.add_argument("--limit", type=positive_int, metavar="N",
                   help="only the first N rooms of each target of a task-level split (relopush evaluate --limit; "
                   "default: every room)")  # fmt: skip


def run_list_cmd(args: argparse.Namespace) -> int:
    """Print one line per shipped checkpoint."""
    from agents.learning.checkpoints import FORMATS, evaluation_summary, shipped_checkpoints

    for found in shipped_checkpoints():
        print(f"{found.name:<24} {FORMATS[found.kind].what:<18} {found.meta['model']['env_id']:<22} "
              f"{evaluation_summary(found.evaluation)}")  # fmt: skip
    return 0


def _export(args: argparse.Namespace, out: Any) -> None:
    """Export the training folder of ``args`` into ``out`` and say where."""
    from agents.learning.checkpoints import TrainingCommand, export_checkpoint

    if not len(args.commands) == len(args.wall_s) == len(args.cpu_s):
        raise RelopushError(f"give one --wall-s and one --cpu-s per --command ({len(args.commands)} commands, "
                            f"{len(args.wall_s)} and {len(args.cpu_s)} times)")  # fmt: skip
    commands = [TrainingCommand(c, w, u) for c, w, u in zip(args.commands, args.wall_s, args.cpu_s, strict=True)]
    found = export_checkpoint(args.kind, args.model, out, args.description, commands, args.machine)
    weights = found.meta["weights"]
    print(f"wrote {found.folder}/policy.pt ({weights['parameters']:,} parameters, {weights['bytes']:,} bytes), "
          "checkpoint.json, README.md")  # fmt: skip


def run_export_cmd(args: argparse.Namespace) -> int:
    """Export and say where."""
    _export(args, args.out)
    return 0


def run_record_cmd(args: argparse.Namespace) -> int:
    """Record and print the figures."""
    _record(args, args.command)
    return 0


def run_replace_cmd(args: argparse.Namespace) -> int:
    """Export as the shipped NAME, evaluate it with its reference on the split, record."""
    from agents.evaluation.checkpoints import REFERENCES
    from agents.evaluation.splits import load_split
    from agents.learning.checkpoints import FORMATS, NAME, checkpoints_root
    from scripts.benchmarks.evaluation import run_evaluation, run_low_level_evaluation

    if not NAME.fullmatch(args.name):
        raise RelopushError(f"{args.name}: a checkpoint's name is lower-case letters and digits joined by hyphens")
    level = FORMATS[args.kind].level
    if load_split(args.split).level != level:
        raise RelopushError(f"--split {args.split}: not a {level}-level split (a {FORMATS[args.kind].what} "
                            "checkpoint)")  # fmt: skip
    if level == "low" and args.limit is not None:
        raise RelopushError(f"--limit: the first rooms of a task-level split; {args.split} is of episode seeds")
    from tqdm import tqdm

    _export(args, checkpoints_root() / args.name)
    reference = args.reference or REFERENCES[level]
    agents = [reference, args.name]
    with tqdm(desc="evaluate", unit="run", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        common: dict[str, Any] = {"reference": reference, "jobs": args.jobs, "progress": progress}
        if level == "low":
            run_low_level_evaluation(agents, args.evaluation, split=args.split, **common)
        else:
            run_evaluation([], agents, args.evaluation, splits=[args.split], limit=args.limit, **common)
    # What was run, as the relopush evaluate command that runs it.
    limit = "" if args.limit is None else f" --limit {args.limit}"
    command = (f"relopush evaluate --split {args.split}{limit} --agents {','.join(agents)} --reference {reference} "
               f"--jobs {args.jobs} --out {args.evaluation}")  # fmt: skip
    _record(args, command)
    return 0


def _record(args: argparse.Namespace, command: str) -> None:
    from agents.evaluation.checkpoints import record_evaluation
    from agents.learning.checkpoints import evaluation_units

    found = record_evaluation(args.name, args.evaluation, args.split, command, args.machine, args.reference,
                              args.units, args.limit)  # fmt: skip
    evaluation = found.evaluation
    assert evaluation is not None
    s, paired = evaluation["success"], evaluation["paired"]
    print(f"{found.name}: {s['solved']} of {evaluation_units(evaluation)} of {evaluation['split']}, "
          f"Wilson 95 % [{100 * s['wilson95'][0]:.1f}, {100 * s['wilson95'][1]:.1f}] %; against "
          f"{paired['reference']}: only it {paired['only_checkpoint']}, only {paired['reference']} "
          f"{paired['only_reference']}, McNemar p {paired['mcnemar_p']:.3g}")  # fmt: skip
    print(f"wrote {found.folder}/checkpoint.json, README.md")
