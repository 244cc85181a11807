"""The Ray backend of the batch runner (:mod:`scripts.batch`): the same tasks on a local Ray or a cluster.

Ray starts locally with ``jobs`` CPUs when no cluster address is given (``address`` or ``RAY_ADDRESS``) and joins
the cluster otherwise. Each task is one Ray task with one CPU; at most as many tasks are in flight as the
cluster has CPUs, so a task starts soon after it is submitted and its timeout (``RELOPUSH_TASK_TIMEOUT_S``, or the
batch's) counts from then. Results come back to the driver, which alone writes the tables. A task whose worker
dies is retried once by Ray; a task that fails twice, or runs out of time, becomes ``fail(task, reason)`` with an
environmental reason (:data:`scripts.batch.ENVIRONMENT`: the tables run it again on the next run). Ctrl-C
cancels every task in flight. A cluster address must answer within :data:`CONNECT_TIMEOUT_S` (Ray itself would
retry an address that answers nothing for minutes).
"""

from __future__ import annotations

import math
import os
import socket
import sys
import time
from collections import deque
from typing import Any, TypeVar

from relopush_env.errors import RelopushError
from scripts.batch import ENVIRONMENT, Batch, run_guarded, settle

T = TypeVar("T")
R = TypeVar("R")

#: Seconds a Ray task may run before it is cancelled and becomes a failed row (environment override).
DEFAULT_TIMEOUT_S = 3600.0
#: Seconds a cluster address has to accept a connection before the run is refused.
CONNECT_TIMEOUT_S = 10.0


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
    limit = timeout_s if timeout_s is not None else task_timeout()
    started = False
    if not ray.is_initialized():
        if target:
            check_reachable(ray, target)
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


def task_timeout() -> float:
    """The timeout of a task, seconds: ``RELOPUSH_TASK_TIMEOUT_S``, else :data:`DEFAULT_TIMEOUT_S`.

    Raises:
        RelopushError: The variable is not a number of seconds above 0.
    """
    text = os.environ.get("RELOPUSH_TASK_TIMEOUT_S")
    if text is None:
        return DEFAULT_TIMEOUT_S
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise RelopushError(f"RELOPUSH_TASK_TIMEOUT_S: expected a number of seconds > 0, got {text!r}")
    return seconds


def check_reachable(ray: Any, address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Refuse a cluster address ``HOST:PORT`` (or ``ray://HOST:PORT``) that accepts no connection within the deadline.

    The address is tried as Ray will use it: ``127.0.0.1`` and ``localhost`` of a cluster address stand for this
    machine's outward address (``ray.util.get_node_ip_address``). Other forms (``auto``, ``local``) are Ray's to
    resolve.

    Raises:
        RelopushError: ``ray: cannot reach the cluster at ADDR within N s: REASON``.
    """
    client = address.startswith("ray://")
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return
    host = host.strip("[]")
    if not client and host in ("127.0.0.1", "localhost"):
        host = ray.util.get_node_ip_address()
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        reason = "no answer" if isinstance(exc, TimeoutError) else exc.strerror or str(exc)
        raise RelopushError(f"ray: cannot reach the cluster at {address} within {timeout_s:g} s: {reason}") from None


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
                    first = f"the Ray task failed twice: {type(exc).__name__}: {exc}".splitlines()[0]
                    outcome = (False, ENVIRONMENT + first)
                settle(batch, batch.tasks[i], outcome)
            now = time.monotonic()
            for ref, (i, t0) in list(flight.items()):
                if now - t0 > timeout_s:
                    ray.cancel(ref, force=True)
                    del flight[ref]
                    settle(batch, batch.tasks[i], (False, f"{ENVIRONMENT}timed out after {timeout_s:g} s on Ray"))
    except BaseException:
        for ref in flight:
            ray.cancel(ref, force=True)
        raise
