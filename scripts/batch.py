"""One runner for every batch command (bench, execute-bench, traces, demos, evaluate): tasks in worker processes.

A batch is a list of independent tasks (one instance each) and a module-level function that does one task. The
runner calls ``finish(task, result)`` in the driver process as each task ends, so the caller writes its
resumable table after every task (only the driver writes). What it guarantees:

* **Failures are rows, never lost work**: an exception inside a task becomes ``fail(task, reason)``; a worker
  process that dies (killed, out of memory) is replaced and the task it was running retried once (the other
  tasks are not charged); a task whose worker dies twice becomes ``fail(task, reason)``. A reason is one line; it
  starts with :data:`ENVIRONMENT` when the task failed because of its surroundings rather than its inputs (a file
  system that refused, a model that did not load, a worker that died, a time-out), so that the tables run it again
  on the next run, and with ``"error: "`` otherwise.
* **Workers end with the driver**: a worker notices within a second that its driver is gone (even after
  ``kill -9``) and exits.
* **Ctrl-C stops within a second or two**: tasks not started are cancelled, running workers are terminated,
  every task finished before the interrupt has been handed to ``finish``; the ``KeyboardInterrupt`` then reaches
  the caller (the command line prints how many finished and exits 130; a rerun resumes).
* **One core per task**: worker processes start with one BLAS thread each.

Backends: ``process`` (a local pool, the default) and ``ray`` (:mod:`scripts.ray_backend`; a local Ray, or a
cluster with ``address``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing import connection, get_context
from multiprocessing.connection import Connection
from typing import Any, Generic, Literal, TypeVar

T = TypeVar("T")
R = TypeVar("R")

Backend = Literal["process", "ray"]
BACKENDS: tuple[Backend, ...] = ("process", "ray")

#: Attempts per task when its worker dies (the first run and one retry).
ATTEMPTS = 2
#: The start of the reason of a task that failed because of its surroundings, not its inputs: its rerun may succeed.
ENVIRONMENT = "environment: "
#: The most characters of a failure reason (a table cell; an exception can carry pages).
REASON_CHARS = 500


@dataclass(frozen=True)
class Batch(Generic[T, R]):
    """A batch to run.

    Attributes:
        tasks: The tasks, in the order they are submitted.
        work: Does one task (module level, so that worker processes can import it); its exceptions are caught.
        finish: Called in the driver with each task and its result, as tasks end.
        fail: Turns a task and the reason it failed into a result (a failure row).
    """

    tasks: Sequence[T]
    work: Callable[[T], R]
    finish: Callable[[T, R], None]
    fail: Callable[[T, str], R]


def run_guarded(work: Callable[[T], R], task: T) -> tuple[bool, R | str]:
    """Run one task (in a worker, of any backend); an exception becomes its one-line reason."""
    try:
        return True, work(task)
    except Exception as exc:
        from agents.learning.policies import ModelError

        where = traceback.extract_tb(exc.__traceback__)[-1]
        # A file system that refused, memory that ran out, a model file that could not be read: not the task's
        # inputs, so its row is made again on the next run (scripts.tables).
        start = ENVIRONMENT if isinstance(exc, OSError | MemoryError | ModelError) else "error: "
        return False, reason_line(
            f"{start}{type(exc).__name__}: {exc} ({os.path.basename(where.filename)}:{where.lineno})"
        )


def reason_line(text: str) -> str:
    """A failure reason as a table holds it: one line of at most :data:`REASON_CHARS` characters."""
    line = " ".join(text.split())
    return line if len(line) <= REASON_CHARS else line[: REASON_CHARS - 3] + "..."


def environmental(text: str) -> bool:
    """Whether a failure reason is of the task's surroundings (:data:`ENVIRONMENT`), so that a rerun runs it again."""
    return text.startswith(ENVIRONMENT)


def settle(batch: Batch[T, R], task: T, outcome: tuple[bool, R | str]) -> None:
    """Hand a task's outcome to the batch's ``finish`` (a failure through ``fail`` first), in the driver."""
    ok, value = outcome
    batch.finish(task, value if ok else batch.fail(task, str(value)))  # type: ignore[arg-type]


def counted(
    finish: Callable[[T, R], None], total: int, progress: Callable[[int, int], object] | None
) -> Callable[[T, R], None]:
    """``finish``, then ``progress(tasks finished, total)`` after every task (the batch commands' progress bars)."""
    finished = 0

    def done(task: T, result: R) -> None:
        nonlocal finished
        finish(task, result)
        finished += 1
        if progress is not None:
            progress(finished, total)

    return done


def run_batch(batch: Batch[T, R], jobs: int = 1, backend: Backend = "process", address: str | None = None) -> None:
    """Run every task of ``batch``; see the module docstring for what is guaranteed.

    Args:
        batch: The tasks and their callbacks.
        jobs: Tasks at a time (worker processes, or Ray CPUs when Ray starts locally); 1 runs in this process.
        backend: ``process`` or ``ray``.
        address: The Ray cluster to join (``ray`` only; default: ``RAY_ADDRESS``, else a local Ray).

    Raises:
        KeyboardInterrupt: After cancelling what had not finished.
        RelopushError: ``ray`` asked for without the extra installed.
    """
    if backend == "ray":
        from scripts.ray_backend import run_on_ray

        run_on_ray(batch, jobs, address)
        return
    if jobs <= 1 or len(batch.tasks) <= 1:
        for task in batch.tasks:
            settle(batch, task, run_guarded(batch.work, task))
        return
    _run_in_pool(batch, jobs)


def _run_in_pool(batch: Batch[T, R], jobs: int) -> None:
    # One BLAS thread per worker: one instance per core (the published experiments ran the same way).
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    attempts = [0] * len(batch.tasks)
    todo = deque(range(len(batch.tasks)))
    idle: list[_Worker] = []
    busy: dict[_Worker, int] = {}
    try:
        while todo or busy:
            idle = [w for w in idle if w.alive()]  # one killed while it waited is replaced, not given a task
            while todo and len(idle) + len(busy) < jobs:
                idle.append(_Worker(batch.work))
            while todo and idle:
                worker, i = idle.pop(), todo.popleft()
                attempts[i] += 1
                worker.start(batch.tasks[i])
                busy[worker] = i
            for worker in _ended(list(busy)):
                i = busy.pop(worker)
                outcome = worker.outcome()
                if outcome is not None:
                    idle.append(worker)
                    settle(batch, batch.tasks[i], outcome)
                elif attempts[i] < ATTEMPTS:
                    todo.appendleft(i)  # its worker died (killed, out of memory): once more, in a fresh worker
                else:
                    settle(
                        batch,
                        batch.tasks[i],
                        (False, f"{ENVIRONMENT}the worker process died {ATTEMPTS} times running it"),
                    )
    finally:
        # Normal end: the idle workers are told to exit. An interrupt or an error: every worker is terminated
        # (a task must not be waited for), whatever it was doing.
        for worker in [*idle, *busy]:
            worker.close(terminate=bool(busy))


class _Worker:
    """One worker process of the pool, running one task at a time sent through its own pipe.

    A death is charged to the task this worker held and to no other (a pool that breaks as a whole would charge
    every task in flight). The worker ignores Ctrl-C (the driver terminates it) and exits on its own when the
    driver is gone.
    """

    def __init__(self, work: Callable[[Any], Any]) -> None:
        ctx = get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, work, os.getpid()), daemon=True)
        self.process.start()
        child.close()

    def alive(self) -> bool:
        if self.process.is_alive():
            return True
        self.process.join()
        self.conn.close()
        return False

    def start(self, task: Any) -> None:
        # Already dead: its sentinel reports it, and the task is charged like any other death.
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            self.conn.send(task)

    def outcome(self) -> tuple[bool, Any] | None:
        """The outcome the worker sent, or ``None`` when it died before sending one."""
        try:
            if self.conn.poll():
                out: tuple[bool, Any] = self.conn.recv()
                return out
        except (EOFError, OSError):
            pass
        self.process.join()
        self.conn.close()
        return None

    def close(self, terminate: bool) -> None:
        if terminate and self.process.is_alive():
            self.process.terminate()
        else:
            with contextlib.suppress(OSError):
                self.conn.send(None)
        self.process.join()
        self.conn.close()


def _ended(workers: list[_Worker]) -> list[_Worker]:
    """The workers that sent an outcome or died (waits for at least one)."""
    waitables: dict[Any, _Worker] = {}
    for w in workers:
        waitables[w.conn] = w
        waitables[w.process.sentinel] = w
    ready = connection.wait(list(waitables))
    return list(dict.fromkeys(waitables[r] for r in ready))


def _serve(conn: Connection, work: Callable[[Any], Any], driver: int) -> None:
    """A worker's loop: run the tasks it is sent until told to stop (``None``) or the driver is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with, args=(driver,), daemon=True).start()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(run_guarded(work, task))


def _exit_with(driver: int) -> None:
    """Exit this worker soon after the driver process ends (killed with ``kill -9`` too)."""
    while os.getppid() == driver:
        time.sleep(0.5)
    os._exit(1)
