"""``relopush evaluate``: planners and policies side by side on the same rooms or episodes (docs/design.md 6d)."""

from __future__ import annotations

import argparse
from typing import Any

from relopush_env.config import available_configs
from relopush_env.errors import RelopushError
from scripts.args import add_batch_arguments, check_batch_arguments, episodes, int_in, name_list, positive_int
from scripts.scenario_cmd import TARGET_HELP

#: The environments of the two levels (agents.evaluation.splits.LEVEL_ENVS; spelled out so that the command line
#: loads no agent code before it runs).
TASK_ENV = "relopush/Rearrange-v0"
LOW_LEVEL_ENV = "relopush/PushOne-v0"
#: The first held-out PushOne-v0 episode seed (agents.evaluation.splits.HELD_OUT_SEEDS_FROM).
FIRST_SEED = 2_000_000
#: The most seeds of a stochastic agent (--n-seeds: each a run of every room).
MAX_SEEDS = 1000


def seed_list(text: str) -> list[int]:
    """Comma-separated whole numbers >= 0 (``0,1,2``)."""
    try:
        seeds = [int(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"expected seeds >= 0, got {text!r}")
    return seeds


def group_spec(text: str) -> tuple[str, list[str]]:
    """``LABEL=A,B``: a group label and its member agents."""
    label, sep, members = text.partition("=")
    if not sep or not label.strip():
        raise argparse.ArgumentTypeError(f"expected LABEL=AGENT,AGENT, got {text!r}")
    return label.strip(), name_list(members)


def register(sub: Any) -> None:
    """Add ``evaluate`` to the sub-parsers of ``relopush``."""
    from agents.learning.checkpoints import shipped_names

    splits = ", ".join(available_configs("splits"))
    task_checkpoints = ", ".join(shipped_names("task")) or "none yet"
    low_checkpoints = ", ".join(shipped_names("low")) or "none"
    e = sub.add_parser(
        "evaluate",
        # --seed would otherwise be read as an abbreviation of --seeds (it was the first episode seed).
        allow_abbrev=False,
        help="compare planners and policies on evaluation splits, with intervals and paired tests",
        description="Evaluate every agent on every room of the splits or suites (task level) or on every "
        "episode of a PushOne-v0 split (low level) and report per split: each run's successes with the Wilson "
        "95 % interval, the spread over seeds and trainings, and the paired comparison with a reference agent "
        "on the same rooms (both solved, only one, neither, exact McNemar p; lengths and times over the rooms "
        "both solved). Task level: DIR/evaluation.csv (one row per room, agent and seed), DIR/report.md, "
        "DIR/report.png; agents: planner names (boss, boss-learned, relopush-b, ...), maskable-ppo:PATH (a "
        "relopush train-rearrange run, its most likely choice), maskable-ppo-sample:PATH (the same policy "
        "sampling), planner-choice (the planner's first choice at every state, no backtracking), conflict-choice "
        "(the same with boss's goal-conflict charge in every room; conflict-choice:M charges M metres per "
        "conflict), random (a "
        f"uniform choice among the realisable boxes) and the shipped MaskablePPO checkpoints ({task_checkpoints}). "
        "Low level (--env relopush/PushOne-v0 or a low-level split): DIR/low_level.csv (one row per episode, agent "
        "and seed), DIR/low_level.md, DIR/low_level.png; agents: expert, sac:PATH (a SAC + HER or "
        "behaviour-cloning model.zip, or a checkpoint folder), the shipped checkpoints by name "
        f"({low_checkpoints}; relopush checkpoint list), random, straight, steer-to-goal. PATH may also be a "
        "shipped checkpoint's name. "
        "Stochastic agents (random, maskable-ppo-sample) run once per seed, the others once. A rerun skips the "
        "rows already there; a report covers every row of DIR on its splits.",
    )
    e.add_argument("--split", nargs="+", metavar="NAME",
                   help=f"evaluation splits: {splits}, or a split YAML file (docs/guide/evaluation.rst); "
                   "one low-level split at a time")  # fmt: skip
    e.add_argument("--suite", nargs="+", metavar="TARGET",
                   help="instance suites instead of (or beside) splits, a report section each: "
                   + TARGET_HELP)  # fmt: skip
    e.add_argument("--env", choices=(TASK_ENV, LOW_LEVEL_ENV),
                   help="the level compared: task-level choices on rooms (the default) or low-level policies on "
                   "PushOne-v0 episodes (the default with a low-level split)")  # fmt: skip
    e.add_argument("--agents", type=name_list, default=[], metavar="A,B",
                   help="comma-separated agents (group members are added)")  # fmt: skip
    seeds = e.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=seed_list, metavar="S,S",
                       help="seeds of the stochastic agents, each its own run (default 0,1,2)")  # fmt: skip
    seeds.add_argument("--n-seeds", type=int_in(1, MAX_SEEDS), metavar="N",
                       help=f"seeds 0 to N-1 of the stochastic agents (at most {MAX_SEEDS})")  # fmt: skip
    e.add_argument("--reference", metavar="AGENT",
                   help="the deterministic agent every other run is paired with (default boss at the task level, "
                   "expert at the low level, when it has rows)")  # fmt: skip
    e.add_argument("--group", type=group_spec, action="append", default=[], metavar="LABEL=A,B",
                   help="report agents together as LABEL, the mean and spread of their success (several "
                   "trainings of one method, e.g. ppo=maskable-ppo:s0/model.zip,maskable-ppo:s1/model.zip); "
                   "repeatable; the members run as agents")  # fmt: skip
    e.add_argument("--limit", type=positive_int, metavar="N", help="only the first N rooms of each target")
    e.add_argument("--physics", action="store_true",
                   help="also execute each plan (or each macro step) in relopush/Push-v0 with the expert")  # fmt: skip
    e.add_argument("--scorer", metavar="DIR",
                   help="learned scorer of boss-learned: a model folder or a shipped one's name, dense (default: "
                   "the shipped model)")  # fmt: skip
    e.add_argument("--episodes", type=episodes, metavar="N",
                   help="low level without a split: N PushOne-v0 episodes from --first-seed on")  # fmt: skip
    e.add_argument("--first-seed", type=int, default=FIRST_SEED, metavar="S",
                   help=f"seed of the first of --episodes (default {FIRST_SEED}; seeds below it are seeds of "
                   "demonstrations or training curves)")  # fmt: skip
    e.add_argument("--out", required=True, metavar="DIR", help="output folder (created; reused to resume)")
    add_batch_arguments(e)
    e.set_defaults(handler=run_evaluate_cmd)


def _level(args: argparse.Namespace) -> str:
    """The environment compared: --env, else the splits' level (all the same), else the task level."""
    from agents.evaluation.splits import load_split

    envs = {load_split(s).env for s in args.split or ()}
    if len(envs) > 1:
        raise RelopushError("--split: task-level and low-level splits cannot be evaluated together")
    env = args.env or next(iter(envs), TASK_ENV)
    if envs and env not in envs:
        raise RelopushError(f"--split {' '.join(args.split)}: splits of {envs.pop()}, not of --env {env}")
    return str(env)


def _check_flags(args: argparse.Namespace, low: bool) -> None:
    """Refuse the flags of the other level."""
    for name in ("suite", "limit", "physics", "scorer") if low else ("episodes", "first_seed"):
        value = getattr(args, name)
        if value != FIRST_SEED if name == "first_seed" else value:
            flag, level = "--" + name.replace("_", "-"), "task" if low else "low"
            raise RelopushError(f"{flag} is a flag of the {level} level, not of {LOW_LEVEL_ENV if low else TASK_ENV}")


def run_evaluate_cmd(args: argparse.Namespace) -> int:
    """Evaluate with a progress bar and print where the report is."""
    from tqdm import tqdm

    from scripts.benchmarks.evaluation import DEFAULT_SEEDS, run_evaluation, run_low_level_evaluation

    check_batch_arguments(args)
    low = _level(args) == LOW_LEVEL_ENV
    _check_flags(args, low)
    groups = dict(args.group)
    if len(groups) != len(args.group):
        raise RelopushError("--group: a label given twice")
    agents = list(dict.fromkeys([*args.agents, *(m for members in groups.values() for m in members)]))
    if not agents:
        raise RelopushError("--agents (or --group) names no agent")
    seeds = args.seeds if args.seeds is not None else (list(range(args.n_seeds)) if args.n_seeds else DEFAULT_SEEDS)
    with tqdm(desc="evaluate", unit="run", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        common: dict[str, Any] = {"seeds": seeds, "reference": args.reference, "groups": groups, "jobs": args.jobs,
                                  "progress": progress, "backend": args.backend, "address": args.address}  # fmt: skip
        if low:
            if args.split and len(args.split) > 1:
                raise RelopushError("--split: one low-level split at a time")
            split = args.split[0] if args.split else None
            outcome = run_low_level_evaluation(agents, args.out, split=split, episodes=args.episodes,
                                               first_seed=args.first_seed, **common)  # fmt: skip
            stem = "low_level"
        else:
            outcome = run_evaluation(args.suite or [], agents, args.out, splits=args.split or [], limit=args.limit,
                                     physics=args.physics, scorer=args.scorer, **common)  # fmt: skip
            stem = "report"
    solved = sum(1 for r in outcome.rows if r["success"] == "1")
    print(f"{outcome.ran} run, {outcome.skipped} already done; {solved}/{len(outcome.rows)} rows solved; "
          f"reference {outcome.reference or 'none'}")  # fmt: skip
    out = outcome.out_dir
    table = "low_level.csv" if low else "evaluation.csv"
    print(f"wrote {out / table}, {out / (stem + '.md')}, {out / (stem + '.png')}")
    return 0
