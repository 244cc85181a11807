"""The transit planner on queries like the ones the search asks (``relopush microbench transit``).

Queries come from boss-13 instances. Each query is a world state and a start and a goal pose of the robot:

* from the robot's start pose, with every box where the instance puts it, or
* from a contact pose at a box's goal (the robot has just delivered that box with one of its sides), with that box
  at its goal and the others where the instance puts them,

to the pre-push pose of a side of another box; every box is an obstacle. Queries whose start or goal is not free
are skipped and counted. One transit world is built per world state.
"""

from __future__ import annotations

import collections
import cProfile
import os
import time
from dataclasses import dataclass, field

import numpy as np

from planner.motion.push_pose import robot_behind
from planner.motion.transit import TransitConfig, TransitWorld, plan_transit
from relopush_env.geometry import HALF_PI, rect_corners
from relopush_env.scenario import load_scenarios
from scripts.benchmarks.machine import machine_line


@dataclass
class TransitBenchResult:
    """Figures of one transit benchmark run (times in seconds).

    Attributes:
        instances: Instances used (the first ones of boss-13).
        queries_per_instance: Queries drawn per instance.
        seed: Seed of the draw.
        n_queries: Queries drawn.
        skipped: Queries skipped, by why (start or goal not free).
        build_times: Transit world build times.
        ok_times: Wall times of successful queries.
        fail_times: Wall times of failed queries.
        ok_cpu: CPU times of successful queries.
        fail_cpu: CPU times of failed queries.
        expansions: Expansions per planned query.
        lengths: Path lengths of successes, metres.
        reasons: Failure reasons, counted.
        profile: Where a cProfile of the queries was written, if asked.
    """

    instances: int
    queries_per_instance: int
    seed: int
    n_queries: int = 0
    skipped: collections.Counter[str] = field(default_factory=collections.Counter)
    build_times: list[float] = field(default_factory=list)
    ok_times: list[float] = field(default_factory=list)
    fail_times: list[float] = field(default_factory=list)
    ok_cpu: list[float] = field(default_factory=list)
    fail_cpu: list[float] = field(default_factory=list)
    expansions: list[int] = field(default_factory=list)
    lengths: list[float] = field(default_factory=list)
    reasons: collections.Counter[str] = field(default_factory=collections.Counter)
    profile: str | None = None

    def lines(self) -> list[str]:
        """The report, one line per figure."""
        planned = len(self.ok_times) + len(self.fail_times)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        out = [
            f"machine: {machine_line(numpy=np.__version__)}, load average {load:.2f} "
            "(wall times include waiting for the cpu; cpu times do not)",
            f"instances: boss-13#0:{self.instances}, {self.queries_per_instance} queries each, seed {self.seed}",
            f"queries: {self.n_queries} drawn, {sum(self.skipped.values())} skipped ({dict(self.skipped)}), "
            f"{planned} planned",
            f"world build ({len(self.build_times)} worlds): {_percentiles(self.build_times)}",
            f"success: {len(self.ok_times)}/{planned} = {len(self.ok_times) / max(planned, 1):.1%}",
            f"query time, successes:     {_percentiles(self.ok_times)}",
            f"query time, failures:      {_percentiles(self.fail_times)}",
            f"query cpu time, successes: {_percentiles(self.ok_cpu)}",
            f"query cpu time, failures:  {_percentiles(self.fail_cpu)}",
        ]
        if self.reasons:
            out.append("failure reasons: " + ", ".join(f"{k}: {v}" for k, v in self.reasons.most_common()))
        if self.expansions:
            e = self.expansions
            out.append(f"expansions: mean {np.mean(e):.0f}, median {np.median(e):.0f}, max {max(e)}")
        if self.lengths:
            out.append(f"path length (successes): mean {np.mean(self.lengths):.2f} m")
        if self.profile:
            out.append(f"profile written to {self.profile}")
        return out


def _percentiles(values: list[float]) -> str:
    if not values:
        return "n/a"
    a = np.asarray(values) * 1e3
    return f"median {np.median(a):.1f} ms, p95 {np.percentile(a, 95):.1f} ms, max {a.max():.1f} ms (n={len(a)})"


def bench_transit(
    instances: int, queries_per_instance: int, seed: int, config: TransitConfig, profile: str | None = None
) -> TransitBenchResult:
    """Draw and plan the queries.

    Args:
        instances: First boss-13 instances to draw from.
        queries_per_instance: Queries per instance.
        seed: Seed of the draw.
        config: Transit planner settings.
        profile: Write a cProfile of the queries (pstats format) to this file.
    """
    res = TransitBenchResult(instances, queries_per_instance, seed, profile=profile)
    rng = np.random.default_rng(seed)
    profiler = cProfile.Profile() if profile else None
    for sc in load_scenarios(f"boss-13#0:{instances}"):
        spec = sc.robot_spec
        sizes = sc.box_sizes()
        starts, goals = sc.box_poses(), sc.goal_poses()
        worlds: dict[int, TransitWorld] = {}  # -1: the instance's start state; i: box i delivered to its goal
        n = len(sc.objects)
        for _ in range(queries_per_instance):
            res.n_queries += 1
            delivered = int(rng.integers(-1, n))  # -1: from the robot's start pose
            if delivered >= 0:
                side = int(rng.integers(4))
                offset = spec.contact_offset(0.5 * sizes[delivered, side % 2])
                start = robot_behind(goals[delivered], goals[delivered, 2] + side * HALF_PI, offset)
            else:
                start = np.asarray(sc.robot.pose, dtype=float)
            others = [j for j in range(n) if j != delivered]
            j = others[int(rng.integers(len(others)))]
            side_j = int(rng.integers(4))
            offset_j = spec.prepush_offset(0.5 * sizes[j, side_j % 2])
            goal = robot_behind(starts[j], starts[j, 2] + side_j * HALF_PI, offset_j)
            world = worlds.get(delivered)
            if world is None:
                poses = starts.copy()
                if delivered >= 0:
                    poses[delivered] = goals[delivered]
                corners = rect_corners(poses, sizes[:, 0], sizes[:, 1])
                world = worlds[delivered] = TransitWorld(sc.workspace.bounds, corners, spec, config)
                res.build_times.append(world.build_time_s)
            free = world.is_free(np.array([start, goal]))
            if not free.all():
                res.skipped["start not free" if not free[0] else "goal not free"] += 1
                continue
            if profiler is not None:
                profiler.enable()
            t0, c0 = time.perf_counter(), time.process_time()
            out = plan_transit(world, start, goal)
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            if profiler is not None:
                profiler.disable()
            res.expansions.append(out.n_expanded)
            if out.success:
                res.ok_times.append(dt)
                res.ok_cpu.append(cpu)
                res.lengths.append(out.length_m)
            else:
                res.fail_times.append(dt)
                res.fail_cpu.append(cpu)
                res.reasons[(out.reason or "?").split(" (")[0]] += 1
    if profiler is not None and profile:
        profiler.dump_stats(profile)
    return res
