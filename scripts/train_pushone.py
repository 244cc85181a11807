"""Train SAC + HER on ``relopush/PushOne-v0`` or a preset and write its success-rate curve (agents.learning.rl).

Run as ``python -m scripts.train_pushone --steps 60000 --out out/pushone``, or with ``--env relopush/PushFew-v0``
(``PushFewDense-v0``; ``PushFewCurriculum-v0 --eval-env relopush/PushFew-v0``) for the RL presets; not part of the
test suite.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from typing import Any


def _json_mapping(text: str) -> dict[str, Any]:
    """A JSON object given on the command line (environment keyword arguments)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the flags, train, print the curve; return the exit status."""
    from agents.learning.rl import CurvePoint, SacHerConfig, evaluate_success, reference_policies, train_sac_her
    from relopush_env.errors import RelopushError

    defaults = SacHerConfig()
    p = argparse.ArgumentParser(prog="train_pushone", description=__doc__.splitlines()[0])
    p.add_argument("--env", default=defaults.env_id, help="environment id (default %(default)s)")
    p.add_argument(
        "--env-kwargs",
        type=_json_mapping,
        default={},
        metavar="JSON",
        help="keyword arguments of gymnasium.make, a JSON object (e.g. '{\"n_boxes\": [1, 1]}')",
    )
    p.add_argument(
        "--eval-env",
        default=None,
        metavar="ID",
        help="environment id of the evaluations (default: --env; needed for a curriculum)",
    )
    p.add_argument(
        "--eval-env-kwargs",
        type=_json_mapping,
        default=None,
        metavar="JSON",
        help="keyword arguments of the evaluation environment (default: --env-kwargs without --eval-env)",
    )
    p.add_argument("--steps", type=int, default=defaults.total_steps, help="training steps (default %(default)s)")
    p.add_argument("--seed", type=int, default=defaults.seed, help="agent and environment seed (default %(default)s)")
    p.add_argument("--eval-every", type=int, default=defaults.eval_every, help="steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=defaults.eval_episodes, help="episodes per evaluation")
    p.add_argument("--out", default="out/pushone", help="output folder (default %(default)s)")
    p.add_argument(
        "--plain", action="store_true", help="feed the networks the bare observation vectors (no egocentric features)"
    )
    p.add_argument(
        "--baselines", action="store_true", help="only evaluate the scripted reference policies (no training)"
    )
    p.add_argument("--evaluate", metavar="MODEL", help="only evaluate a saved model.zip (no training)")
    p.add_argument(
        "--eval-seed", type=int, default=defaults.eval_seed, help="first evaluation seed (default %(default)s)"
    )
    args = p.parse_args(argv)

    try:
        config = replace(defaults, env_id=args.env, env_kwargs=args.env_kwargs, total_steps=args.steps,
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
    except RelopushError as exc:
        print(f"train_pushone: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {result.curve_csv}, {result.curve_png}, {result.model_path}")
    return 0


def _by_boxes(rates: tuple[tuple[int, float], ...]) -> str:
    """The success rates by box count, when there is more than one count."""
    if len(rates) < 2:
        return ""
    return "  by boxes " + " ".join(f"{n}:{rate:.2f}" for n, rate in rates)


if __name__ == "__main__":
    sys.exit(main())
