"""``relopush microbench env``: environment steps per second (BENCHMARKS.md, Environment steps)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import box_slots, positive_int

PUSHT_HINT = (
    "gym-pusht: not measured (pass --pusht-python PATH, a Python with gym-pusht installed in its own environment,"
    " e.g. python3 -m venv /work/venvs/pusht && /work/venvs/pusht/bin/pip install gym-pusht)"
)


def register(sub: Any) -> None:
    """Add the ``env`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "env",
        help="relopush/Push-v0 steps per second: random actions (one env, two vector copies), an expert episode,"
        " and gym-pusht for comparison",
        description="Step relopush/Push-v0 with random actions for each box count (8, 10, 12, 13: BOSS family "
        "instances drawn per reset; other counts: generated instances), one environment in this process (best of "
        "--repeat rounds), then two copies on the same work (the same seeds and actions), in turns of 250 steps: "
        "one at a time (each alone in a process of its own; the baseline of the speed-ups), in AsyncVectorEnv, in "
        "PushVectorEnv with one worker, and at once (the two lone processes together: the machine's ceiling); "
        "time an expert episode (a ReloPush-BOSS plan "
        "executed by agents.control.expert.execute_plan); relopush/PushOne-v0 with each observation type (state, "
        "pixels, pixels_agent_pos: --pixel-size images), one env in this process on the same seed and actions, "
        "taking turns; and, with --pusht-python, gym-pusht's "
        "PushT-v0 (state observations) in that Python in the same run. Episode ends reset inside the timing.",
    )
    p.add_argument("--boxes", type=_counts, default=(1, 8, 13), metavar="N,N,..",
                   help="box counts, comma-separated (default 1,8,13)")  # fmt: skip
    p.add_argument("--steps", type=positive_int, default=2000, metavar="N",
                   help="steps per environment copy (default 2000)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of resets and actions (default 0)")
    p.add_argument("--repeat", type=positive_int, default=3, metavar="R",
                   help="rounds of every measurement (default 3; one env and gym-pusht: the best kept, and their"
                   " ratio the median of the rounds' ratios; vector envs: the median of their blocks of 250"
                   " steps)")  # fmt: skip
    p.add_argument("--no-vector", dest="vector", action="store_false", help="skip the two-copy vector envs")
    p.add_argument("--expert", default="boss-8#0", metavar="TARGET",
                   help="instance of the expert episode (default boss-8#0)")  # fmt: skip
    p.add_argument("--no-expert", dest="expert", action="store_const", const=None, help="skip the expert episode")
    p.add_argument("--pixel-size", type=positive_int, default=96, metavar="PX",
                   help="side of the PushOne-v0 observation images, pixels (default 96)")  # fmt: skip
    p.add_argument("--no-pixels", dest="pixels", action="store_false",
                   help="skip PushOne-v0 with pixel observations")  # fmt: skip
    p.add_argument("--pusht-python", default=None, metavar="PATH",
                   help="a Python with gym-pusht (in its own environment: it pins Pymunk 6)")  # fmt: skip
    p.set_defaults(handler=run_env)


def _counts(text: str) -> tuple[int, ...]:
    return tuple(box_slots(part.strip()) for part in text.split(",") if part.strip()) or (box_slots(text),)


def run_env(args: argparse.Namespace) -> int:
    """Run the benchmark and print its figures."""
    import numpy as np

    from scripts.benchmarks.env import (
        Rate,
        bench_expert,
        load_average,
        machine_line,
        setting_for,
        time_observations,
        time_pusht,
        time_single,
        time_vectors,
        vector_speedup,
    )

    print(f"relopush/Push-v0, random actions, {args.steps} steps per copy, seed {args.seed}, best of {args.repeat}")
    print(f"machine: {machine_line()}")
    load_start = load_average()
    singles: dict[int, list[Rate]] = {n: [] for n in args.boxes}
    pusht = []
    for _ in range(args.repeat):  # gym-pusht's rounds interleaved with ours: each pair sees the same machine
        if args.pusht_python:
            pusht.append(time_pusht(args.pusht_python, args.steps, args.seed))
        for n in args.boxes:
            singles[n].append(time_single(n, args.steps, args.seed))
    best = {n: max(singles[n], key=lambda r: r.wall) for n in args.boxes}
    names = f" {'x2 one at a time':>16} {'AsyncVectorEnv x2':>19} {'PushVectorEnv x2':>19} {'x2 at once':>19}"
    vector_head = names if args.vector else ""
    print(f"  {'setting':<20} {'1 env steps/s':>13} {'per CPU s':>10} {'resets':>7}{vector_head}")
    for n in args.boxes:
        single = best[n]
        cells = f"{single.wall:13.0f} {single.cpu:10.0f} {single.resets:7d}"
        if args.vector:
            rates = time_vectors(n, args.steps, args.seed, args.repeat)
            typical = {kind: float(np.median([rate.wall for rate in r])) for kind, r in rates.items()}
            cells += f" {typical['alone']:16.0f}"
            cells += "".join(
                f" {typical[k]:11.0f} ({vector_speedup(rates, k):.2f}x)" for k in ("async", "push", "together")
            )
        print(f"  {setting_for(n)[0]:<20} {cells}")
    if args.vector:
        print("  (two copies on the same work, the same seeds and actions for all: steps/s of both, median of blocks"
              " of 250 steps; one at a time / at once: each copy alone in a process of its own, the two taking"
              " turns / stepping together; in brackets, over one at a time on the same block, median of the"
              " blocks)")  # fmt: skip
    if args.expert:
        ex = bench_expert(args.expert, args.seed)
        outcome = "success" if ex.success else "failed"
        print(f"expert: {ex.target}, ReloPush-BOSS plan (planned in {ex.plan_s:.1f} s, not timed) executed by"
              f" agents.control.expert.execute_plan, replanning off: {ex.actions} steps ({outcome}), {ex.rate.wall:.0f}"
              f" steps/s ({ex.rate.cpu:.0f} per CPU s)")  # fmt: skip
    if pusht:
        top = max(pusht, key=lambda p: p.rate.wall)
        print(f"gym-pusht {top.versions['gym_pusht']} (gym_pusht/PushT-v0, state observations, pymunk"
              f" {top.versions['pymunk']}), random actions: {top.rate.wall:.0f} steps/s ({top.rate.cpu:.0f} per CPU"
              f" s), {top.rate.resets} resets")  # fmt: skip
        paired = {
            n: np.median([s.wall / p.rate.wall for s, p in zip(singles[n], pusht, strict=True)]) for n in args.boxes
        }
        ratios = ", ".join(f"{setting_for(n)[0]} {paired[n]:.2f}x" for n in args.boxes)
        print(f"Push-v0 / gym-pusht, steps/s (median over the rounds of the ratio within a round): {ratios}")
    else:
        print(PUSHT_HINT)
    if args.pixels:
        size = args.pixel_size
        by_type = time_observations(args.steps, args.seed, size, args.repeat)
        state = by_type["state"]
        print(f"relopush/PushOne-v0, one env, random actions, {args.steps} steps, best of {args.repeat} (images"
              f" {size} x {size}): steps/s (per CPU s), the drawing's CPU time per step")  # fmt: skip
        for obs_type, rate in by_type.items():
            extra = f", +{1e6 * (1 / rate.cpu - 1 / state.cpu):.0f} us" if obs_type != "state" else ""
            print(f"  {obs_type:<18} {rate.wall:7.0f} ({rate.cpu:.0f}{extra}), {rate.resets} resets")
    print(f"load average (1 min): {load_start} at the start, {load_average()} at the end")
    return 0
