"""Train SAC + HER on ``relopush/PushOne-v0`` and write its success-rate curve (a thin shell over agents.rl).

Run as ``python -m scripts.train_pushone --steps 60000 --out out/pushone``; not part of the test suite.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import replace


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the flags, train, print the curve; return the exit status."""
    from agents.rl import CurvePoint, SacHerConfig, evaluate_success, reference_policies, train_sac_her
    from relopush_env.errors import RelopushError

    defaults = SacHerConfig()
    p = argparse.ArgumentParser(prog="train_pushone", description=__doc__.splitlines()[0])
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

    if args.evaluate:
        from agents.rl import load_sac_her

        model = load_sac_her(args.evaluate, defaults.env_id, defaults.env_kwargs)
        policies = {"model": lambda o: model.predict(o, deterministic=True)[0]}
    elif args.baselines:
        policies = reference_policies(args.seed)
    if args.evaluate or args.baselines:
        for name, policy in policies.items():
            e = evaluate_success(policy, defaults.env_id, defaults.env_kwargs, args.eval_episodes, args.eval_seed)
            print(f"{name:<14} success {e.success_rate:.3f}  return {e.mean_return:7.2f}  length {e.mean_length:5.1f}")
        return 0

    def show(point: CurvePoint) -> None:
        e = point.evaluation
        print(f"step {point.steps:>7}  {point.wall_s:7.0f} s  success {e.success_rate:.2f}  return"
              f" {e.mean_return:7.2f}  length {e.mean_length:5.1f}", flush=True)  # fmt: skip

    try:
        config = replace(defaults, total_steps=args.steps, seed=args.seed, eval_every=args.eval_every,
                         eval_episodes=args.eval_episodes, eval_seed=args.eval_seed,
                         egocentric=not args.plain)  # fmt: skip
        result = train_sac_her(config, args.out, progress=show)
    except RelopushError as exc:
        print(f"train_pushone: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {result.curve_csv}, {result.curve_png}, {result.model_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
