"""The Ray backend of the batch runner (:mod:`scripts.batch`): the same tasks on a local Ray or a cluster.

Ray starts locally with ``jobs`` CPUs when no cluster address is given (``address`` or ``RAY_ADDRESS``) and joins
the cluster otherwise. Each task is one Ray task with one CPU; at most as many tasks are in flight as the
cluster has CPUs, so a task starts soon after it is submitted and its timeout (``RELOPUSH_TASK_TIMEOUT_S``, or the
batch's) counts from then. Results come back to the driver, which alone writes the tables. A task whose worker
dies is retried once by Ray; a task that fails twice, or runs out of time, becomes ``fail(task, reason)``. Ctrl-C
cancels every task in flight.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from typing import Any, TypeVar

from relopush_env.errors import RelopushError
from scripts.batch import Batch, run_guarded, settle

T = TypeVar("T")
R = TypeVar("R")

#: Seconds a Ray task may run before it is cancelled and becomes a failed row (environment override).
DEFAULT_TIMEOUT_S = 3600.0


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise RelopushError("--backend ray needs the 'ray' extra: pip install 'relopush[ray]'") from None
    return ray


def local_options() -> dict[str, Any]:
    """``ray.init`` options of a local Ray: quiet, and workers that import the driver's code (its ``sys.path``)."""
    return {
        "include_dashboard": False,
        "logging_level": "ERROR",
        "log_to_driver": False,
        "runtime_env": {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}},
    }


def run_on_ray(batch: Batch[T, R], jobs: int, address: str | None = None, timeout_s: float | None = None) -> None:
    """Run a batch on Ray (see the module docstring).

    Raises:
        RelopushError: Ray is not installed, or the cluster cannot be reached.
        KeyboardInterrupt: After cancelling the tasks in flight.
    """
    ray = _ray()
    target = address or os.environ.get("RAY_ADDRESS")
    limit = timeout_s if timeout_s is not None else float(os.environ.get("RELOPUSH_TASK_TIMEOUT_S", DEFAULT_TIMEOUT_S))
    started = False
    if not ray.is_initialized():
        try:
            if target:
                ray.init(address=target, logging_level="ERROR")
            else:
                ray.init(num_cpus=max(1, jobs), **local_options())
                started = True
        except Exception as exc:
            raise RelopushError(f"ray: cannot start or join a cluster ({target or 'local'}): {exc}") from None
    try:
        _run(ray, batch, limit)
    finally:
        if started:
            ray.shutdown()


def _run(ray: Any, batch: Batch[T, R], timeout_s: float) -> None:
    task_fn = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False)(run_guarded)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
    queue = deque(range(len(batch.tasks)))
    flight: dict[Any, tuple[int, float]] = {}
    try:
        while queue or flight:
            while queue and len(flight) < slots:
                i = queue.popleft()
                flight[task_fn.remote(batch.work, batch.tasks[i])] = (i, time.monotonic())
            done, _ = ray.wait(list(flight), num_returns=1, timeout=1.0)
            for ref in done:
                i, _ = flight.pop(ref)
                try:
                    outcome = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    outcome = (False, f"error: the Ray task failed twice: {type(exc).__name__}: {exc}".splitlines()[0])
                settle(batch, batch.tasks[i], outcome)
            now = time.monotonic()
            for ref, (i, t0) in list(flight.items()):
                if now - t0 > timeout_s:
                    ray.cancel(ref, force=True)
                    del flight[ref]
                    settle(batch, batch.tasks[i], (False, f"error: timed out after {timeout_s:g} s on Ray"))
    except BaseException:
        for ref in flight:
            ray.cancel(ref, force=True)
        raise
