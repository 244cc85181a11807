"""Micro-benchmark of the Dubins core against OMPL (``relopush microbench dubins``; figures in BENCHMARKS.md).

The same random pairs go through :func:`planner.motion.dubins.shortest_length`,
:func:`planner.motion.dubins.shortest` and two Python loops over ``ompl.base.DubinsStateSpace.distance``: the *OMPL
loop* sets two reused OMPL states from each pair and calls ``distance`` (what a caller holding poses in arrays
writes), and the *OMPL distance calls* loop runs over states built before the clock starts (the bare cost of the
calls, a lower bound for any Python caller). All four are timed in turn in every round (best of the rounds,
``time.perf_counter``) so that a change of machine load hits them alike. Nothing global is set: numpy elementwise
code runs on one core.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.motion.dubins import shortest, shortest_length
from relopush_env.errors import RelopushError
from relopush_env.geometry import Bounds, FloatArray
from scripts.benchmarks import machine

#: The workspace of the published instances (DESIGN section 3), metres.
BENCH_WORKSPACE = Bounds(0.0, 0.0, 4.0, 5.2)


@dataclass(frozen=True)
class DubinsBenchResult:
    """Best wall times of one benchmark run, seconds for the whole batch.

    Attributes:
        pairs: Number of start/goal pairs.
        radius: Turning radius, metres.
        seed: Seed of the pair generator.
        repeat: Rounds timed (each figure is the best round).
        shortest_length_s: One :func:`~planner.motion.dubins.shortest_length` call on every pair.
        shortest_s: One :func:`~planner.motion.dubins.shortest` call on every pair.
        ompl_loop_s: The Python loop that sets two OMPL states per pair and calls ``distance``.
        ompl_calls_s: The Python loop of ``distance`` calls over OMPL states built beforehand.
        max_rel_diff: Largest ``|ours - OMPL| / OMPL`` over the pairs (lengths of :func:`shortest_length`).
    """

    pairs: int
    radius: float
    seed: int
    repeat: int
    shortest_length_s: float
    shortest_s: float
    ompl_loop_s: float
    ompl_calls_s: float
    max_rel_diff: float

    def rate(self, seconds: float) -> float:
        """Pairs per second for a batch time in seconds."""
        return self.pairs / seconds


def random_pairs(rng: np.random.Generator, n: int, bounds: Bounds = BENCH_WORKSPACE) -> tuple[FloatArray, FloatArray]:
    """``n`` start and ``n`` goal poses ``(n, 3)``, uniform in ``bounds`` and in yaw (-pi, pi]."""

    def poses() -> FloatArray:
        x = rng.uniform(bounds.x_min, bounds.x_max, n)
        y = rng.uniform(bounds.y_min, bounds.y_max, n)
        yaw = rng.uniform(-np.pi, np.pi, n)
        return np.stack([x, y, yaw], axis=-1)

    return poses(), poses()


def _import_ompl_base() -> Any:
    try:
        import ompl.base as ob  # the optional oracle of the ``test`` extra
    except ImportError:
        raise RelopushError(
            "the Dubins benchmark compares against OMPL, which is not installed: pip install 'relopush[test]'"
        ) from None
    return ob


def ompl_loops(
    q0: FloatArray, q1: FloatArray, radius: float
) -> tuple[Callable[[], FloatArray], Callable[[], FloatArray]]:
    """The two OMPL baselines over the same pairs, as functions returning OMPL's Dubins distances ``(n,)``.

    The first sets two reused states from each pair and calls ``distance``; the second calls ``distance`` on
    states allocated and set here, once. Both use OMPL's default (asymmetric) space: the distance from ``q0``
    to ``q1``.
    """
    ob = _import_ompl_base()
    space = ob.DubinsStateSpace(radius)

    def state(pose: list[float]) -> Any:
        s = space.allocState()
        s.setX(pose[0])
        s.setY(pose[1])
        s.setYaw(pose[2])
        return s

    starts_list: list[list[float]] = q0.tolist()
    goals_list: list[list[float]] = q1.tolist()
    a, b = space.allocState(), space.allocState()
    starts = [state(p) for p in starts_list]
    goals = [state(p) for p in goals_list]

    def loop() -> FloatArray:
        out = []
        for (x0, y0, yaw0), (x1, y1, yaw1) in zip(starts_list, goals_list, strict=True):
            a.setX(x0)
            a.setY(y0)
            a.setYaw(yaw0)
            b.setX(x1)
            b.setY(y1)
            b.setYaw(yaw1)
            out.append(space.distance(a, b))
        return np.array(out)

    def calls() -> FloatArray:
        distance = space.distance
        return np.array([distance(s, g) for s, g in zip(starts, goals, strict=True)])

    return loop, calls


def bench_dubins(pairs: int = 100_000, radius: float = 1.43, seed: int = 0, repeat: int = 5) -> DubinsBenchResult:
    """Time the Dubins core and the OMPL baselines on the same random pairs.

    Args:
        pairs: Number of start/goal pairs (>= 1), drawn in :data:`BENCH_WORKSPACE`.
        radius: Turning radius, metres (> 0).
        seed: Seed of the pair generator.
        repeat: Rounds (>= 1); each figure is the best round.

    Returns:
        The best times and the largest relative length difference to OMPL.

    Raises:
        RelopushError: For a bad argument, or when OMPL (the ``test`` extra) is missing.
    """
    if pairs < 1:
        raise RelopushError(f"pairs must be >= 1, got {pairs}")
    if repeat < 1:
        raise RelopushError(f"repeat must be >= 1, got {repeat}")
    if not (np.isfinite(radius) and radius > 0.0):
        raise RelopushError(f"radius must be a positive number of metres, got {radius}")
    q0, q1 = random_pairs(np.random.default_rng(seed), pairs)
    ompl_loop, ompl_calls = ompl_loops(q0, q1, radius)
    runs: dict[str, Callable[[], Any]] = {
        "shortest_length": lambda: shortest_length(q0, q1, radius),
        "shortest": lambda: shortest(q0, q1, radius),
        "ompl_loop": ompl_loop,
        "ompl_calls": ompl_calls,
    }
    best = dict.fromkeys(runs, np.inf)
    results: dict[str, Any] = {}
    for _ in range(repeat):
        for name, run in runs.items():
            t = time.perf_counter()
            results[name] = run()
            best[name] = min(best[name], time.perf_counter() - t)
    ours, reference = results["shortest_length"], results["ompl_loop"]
    rel = np.abs(ours - reference) / np.maximum(reference, np.finfo(float).tiny)
    return DubinsBenchResult(
        pairs,
        float(radius),
        seed,
        repeat,
        best["shortest_length"],
        best["shortest"],
        best["ompl_loop"],
        best["ompl_calls"],
        float(rel.max()),
    )


def machine_line() -> str:
    """One line naming the processor, the core count and the Python and numpy versions."""
    return machine.machine_line(numpy=np.__version__)
