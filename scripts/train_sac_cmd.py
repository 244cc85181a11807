"""``relopush train-sac``: SAC + HER on ``relopush/PushOne-v0`` or a preset, with its success-rate curve.

A shell over :func:`agents.learning.rl.train_sac_her`; ``--baselines`` and ``--evaluate`` only evaluate (the scripted
reference policies, or a saved ``model.zip``) on the evaluation seeds. Not part of the test suite at full length.
"""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import episodes, json_mapping

#: The defaults of agents.learning.rl.SacHerConfig, spelled out so that the command line loads no agent code before
#: it runs (tests/scripts/test_train_sac_cmd.py checks that they are the same).
DEFAULTS = {"env": "relopush/PushOne-v0", "steps": 60_000, "seed": 0, "eval_every": 5_000, "eval_episodes": 50,
            "eval_seed": 1_000_000}  # fmt: skip


def register(sub: Any) -> None:
    """Add ``train-sac`` to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "train-sac",
        help="train SAC + HER on relopush/PushOne-v0 or a preset (or evaluate policies there)",
        description="Train SAC with hindsight experience replay (stable-baselines3) on a goal-conditioned push "
        "environment, evaluating the deterministic policy every --eval-every steps on --eval-episodes seeds from "
        "--eval-seed, and write DIR/config.json, DIR/curve.csv, DIR/curve.png and DIR/model.zip. Presets: --env "
        "relopush/PushFew-v0, relopush/PushFewDense-v0, or relopush/PushFewCurriculum-v0 with --eval-env "
        "relopush/PushFew-v0. With --baselines or --evaluate MODEL nothing is trained: the scripted reference "
        "policies, or a saved model, are evaluated on the same seeds.",
    )
    p.add_argument("--env", default=DEFAULTS["env"], metavar="ID",
                   help="environment id of training (default %(default)s)")  # fmt: skip
    p.add_argument("--env-kwargs", type=json_mapping, default={}, metavar="JSON",
                   help="keyword arguments of gymnasium.make of the training environment, a JSON object "
                   "(e.g. '{\"n_boxes\": [1, 1]}')")  # fmt: skip
    p.add_argument("--eval-env", default=None, metavar="ID",
                   help="environment id of the evaluations (default: --env; needed for a curriculum)")  # fmt: skip
    p.add_argument("--eval-env-kwargs", type=json_mapping, default=None, metavar="JSON",
                   help="keyword arguments of the evaluation environment (default: --env-kwargs without "
                   "--eval-env, none with it)")  # fmt: skip
    p.add_argument("--steps", type=int, default=DEFAULTS["steps"], metavar="N",
                   help="training steps (default %(default)s)")  # fmt: skip
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"], metavar="S",
                   help="seed of the agent and of the training environment; of the random reference policy with "
                   "--baselines (default %(default)s)")  # fmt: skip
    p.add_argument("--eval-every", type=int, default=DEFAULTS["eval_every"], metavar="N",
                   help="training steps between evaluations (default %(default)s)")  # fmt: skip
    p.add_argument("--eval-episodes", type=episodes, default=DEFAULTS["eval_episodes"], metavar="N",
                   help="episodes per evaluation (default %(default)s)")  # fmt: skip
    p.add_argument("--eval-seed", type=int, default=DEFAULTS["eval_seed"], metavar="S",
                   help="seed of the first evaluation episode (default %(default)s)")  # fmt: skip
    p.add_argument("--out", default="out/pushone", metavar="DIR",
                   help="output folder of the training run (default %(default)s)")  # fmt: skip
    p.add_argument("--plain", action="store_true",
                   help="feed the networks the bare observation vectors (no egocentric features)")  # fmt: skip
    p.add_argument("--baselines", action="store_true",
                   help="only evaluate the scripted reference policies (random, straight, steer-to-goal); no "
                   "training")  # fmt: skip
    p.add_argument("--evaluate", metavar="MODEL",
                   help="only evaluate a saved model.zip (or the folder holding it); no training")  # fmt: skip
    p.set_defaults(handler=run_train_sac_cmd)


def run_train_sac_cmd(args: argparse.Namespace) -> int:
    """Train and print the curve as it grows, or evaluate and print one line per policy."""
    from dataclasses import replace

    from agents.learning.rl import CurvePoint, SacHerConfig, evaluate_success, reference_policies, train_sac_her

    config = replace(SacHerConfig(), env_id=args.env, env_kwargs=args.env_kwargs, total_steps=args.steps,
                     seed=args.seed, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
                     eval_seed=args.eval_seed, egocentric=not args.plain, eval_env_id=args.eval_env,
                     eval_env_kwargs=args.eval_env_kwargs)  # fmt: skip
    if args.evaluate or args.baselines:
        eval_id, eval_kwargs = config.evaluation_env
        if args.evaluate:
            from agents.learning.policies import load_policy

            model = load_policy("sac", args.evaluate, eval_id, eval_kwargs)
            policies = {"model": lambda o: model.predict(o, deterministic=True)[0]}
        else:
            policies = reference_policies(args.seed)
        for name, policy in policies.items():
            e = evaluate_success(policy, eval_id, eval_kwargs, args.eval_episodes, args.eval_seed)
            print(f"{name:<14} success {e.success_rate:.3f}  return {e.mean_return:7.2f}  length"
                  f" {e.mean_length:5.1f}{_by_boxes(e.success_by_boxes)}")  # fmt: skip
        return 0

    def show(point: CurvePoint) -> None:
        e = point.evaluation
        level = "" if point.level is None else f"  level {point.level}"
        print(f"step {point.steps:>7}  {point.wall_s:7.0f} s  success {e.success_rate:.2f}  return"
              f" {e.mean_return:7.2f}  length {e.mean_length:5.1f}{_by_boxes(e.success_by_boxes)}{level}",
              flush=True)  # fmt: skip

    result = train_sac_her(config, args.out, progress=show)
    print(f"wrote {result.curve_csv}, {result.curve_png}, {result.model_path}")
    return 0


def _by_boxes(rates: tuple[tuple[int, float], ...]) -> str:
    """The success rates by box count, when there is more than one count."""
    if len(rates) < 2:
        return ""
    return "  by boxes " + " ".join(f"{n}:{rate:.2f}" for n, rate in rates)
