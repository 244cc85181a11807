"""``relopush microbench transit``: the transit planner on queries like the ones the search asks (BENCHMARKS.md).

Queries come from boss-13 instances. Each query is a world state and a start and a goal pose of the robot:

* from the robot's start pose, with every box where the instance puts it, or
* from a contact pose at a box's goal (the robot has just delivered that box with one of its sides), with that box
  at its goal and the others where the instance puts them,

to the pre-push pose of a side of another box; every box is an obstacle. Queries whose start or goal is not free
are skipped and counted. One transit world is built per world state.
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    """Add the ``transit`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "transit",
        help="transit planner (hybrid A* with Reeds-Shepp) on boss-13 queries",
        description="Time the transit planner on queries drawn from boss-13 instances: from the robot start and "
        "from contact poses at box goals to pre-push poses of other boxes, every box an obstacle. Prints world "
        "build times, query times of successes and failures, the success rate and expansions.",
    )
    p.add_argument("--instances", type=int, default=20, metavar="N", help="first N boss-13 instances (default 20)")
    p.add_argument(
        "--queries-per-instance", type=int, default=10, metavar="K", help="queries drawn per instance (default 10)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the query draw (default 0)")
    p.add_argument("--config", metavar="YAML", help="a TransitConfig YAML file (default: the built-in defaults)")
    p.add_argument("--profile", metavar="FILE", help="write a cProfile of the queries to FILE (pstats format)")
    p.set_defaults(handler=run)


def _percentiles(values: list[float]) -> str:
    import numpy as np

    if not values:
        return "n/a"
    a = np.asarray(values) * 1e3
    return f"median {np.median(a):.1f} ms, p95 {np.percentile(a, 95):.1f} ms, max {a.max():.1f} ms (n={len(a)})"


def _robot_at(box: Any, side: int, offset: float) -> Any:
    """The robot pose ``offset`` metres behind a box's centre, pushing its side ``side`` (DESIGN section 2)."""
    import math

    import numpy as np

    psi = float(box[2]) + side * 0.5 * math.pi
    return np.array([box[0] - offset * math.cos(psi), box[1] - offset * math.sin(psi), psi])


def run(args: argparse.Namespace) -> int:
    """Draw the queries, plan them, print the figures."""
    import collections
    import cProfile
    import os
    import platform
    import time

    import numpy as np

    from planner.transit import TransitConfig, TransitWorld, plan_transit
    from relopush_env.config import from_mapping, read_yaml_mapping
    from relopush_env.errors import ConfigError
    from relopush_env.geometry import rect_corners
    from relopush_env.scenario import load_scenarios

    if args.instances < 1 or args.queries_per_instance < 1:
        raise ConfigError("--instances and --queries-per-instance must be >= 1")
    config = TransitConfig()
    if args.config:
        from pathlib import Path

        path = Path(args.config)
        config = from_mapping(TransitConfig, read_yaml_mapping(path), where=str(path))
    scenarios = load_scenarios(f"boss-13#0:{args.instances}")
    rng = np.random.default_rng(args.seed)
    profiler = cProfile.Profile() if args.profile else None

    build_times: list[float] = []
    ok_times: list[float] = []
    fail_times: list[float] = []
    ok_cpu: list[float] = []
    fail_cpu: list[float] = []
    expansions: list[int] = []
    lengths: list[float] = []
    reasons: collections.Counter[str] = collections.Counter()
    skipped: collections.Counter[str] = collections.Counter()
    n_queries = 0
    for sc in scenarios:
        spec = sc.robot_spec
        sizes = sc.box_sizes()
        starts, goals = sc.box_poses(), sc.goal_poses()
        worlds: dict[int, TransitWorld] = {}  # -1: the instance's start state; i: box i delivered to its goal
        n = len(sc.objects)
        for _ in range(args.queries_per_instance):
            n_queries += 1
            delivered = int(rng.integers(-1, n))  # -1: from the robot's start pose
            if delivered >= 0:
                side = int(rng.integers(4))
                start = _robot_at(goals[delivered], side, spec.contact_offset(0.5 * sizes[delivered, side % 2]))
            else:
                start = np.asarray(sc.robot.pose, dtype=float)
            others = [j for j in range(n) if j != delivered]
            j = others[int(rng.integers(len(others)))]
            side_j = int(rng.integers(4))
            goal = _robot_at(starts[j], side_j, spec.prepush_offset(0.5 * sizes[j, side_j % 2]))
            world = worlds.get(delivered)
            if world is None:
                poses = starts.copy()
                if delivered >= 0:
                    poses[delivered] = goals[delivered]
                corners = rect_corners(poses, sizes[:, 0], sizes[:, 1])
                world = worlds[delivered] = TransitWorld(sc.workspace.bounds, corners, spec, config)
                build_times.append(world.build_time_s)
            free = world.is_free(np.array([start, goal]))
            if not free.all():
                skipped["start not free" if not free[0] else "goal not free"] += 1
                continue
            if profiler is not None:
                profiler.enable()
            t0, c0 = time.perf_counter(), time.process_time()
            res = plan_transit(world, start, goal)
            dt = time.perf_counter() - t0
            cpu = time.process_time() - c0
            if profiler is not None:
                profiler.disable()
            expansions.append(res.n_expanded)
            if res.success:
                ok_times.append(dt)
                ok_cpu.append(cpu)
                lengths.append(res.length_m)
            else:
                fail_times.append(dt)
                fail_cpu.append(cpu)
                reasons[(res.reason or "?").split(" (")[0]] += 1

    planned = len(ok_times) + len(fail_times)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cpus, python {platform.python_version()}, "
        f"load average {load:.2f} (wall times include waiting for the cpu; cpu times do not)"
    )
    print(f"instances: boss-13#0:{args.instances}, {args.queries_per_instance} queries each, seed {args.seed}")
    print(f"queries: {n_queries} drawn, {sum(skipped.values())} skipped ({dict(skipped)}), {planned} planned")
    print(f"world build ({len(build_times)} worlds): {_percentiles(build_times)}")
    print(f"success: {len(ok_times)}/{planned} = {len(ok_times) / max(planned, 1):.1%}")
    print(f"query time, successes:     {_percentiles(ok_times)}")
    print(f"query time, failures:      {_percentiles(fail_times)}")
    print(f"query cpu time, successes: {_percentiles(ok_cpu)}")
    print(f"query cpu time, failures:  {_percentiles(fail_cpu)}")
    if reasons:
        print("failure reasons: " + ", ".join(f"{k}: {v}" for k, v in reasons.most_common()))
    if expansions:
        print(f"expansions: mean {np.mean(expansions):.0f}, median {np.median(expansions):.0f}, max {max(expansions)}")
    if lengths:
        print(f"path length (successes): mean {np.mean(lengths):.2f} m")
    if profiler is not None:
        profiler.dump_stats(args.profile)
        print(f"profile written to {args.profile}")
    return 0
