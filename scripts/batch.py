"""One runner for every batch command (bench, execute-bench, traces, demos, evaluate): tasks in worker processes.

A batch is a list of independent tasks (one instance each) and a module-level function that does one task. The
runner calls ``finish(task, result)`` in the driver process as each task ends, so the caller writes its
resumable table after every task (only the driver writes). What it guarantees:

* **Failures are rows, never lost work**: an exception inside a task becomes ``fail(task, reason)``; a worker
  process that dies (killed, out of memory) is replaced and its task retried once; a task that fails twice
  becomes ``fail(task, reason)``.
* **Ctrl-C stops within a second or two**: tasks not started are cancelled, running workers are terminated,
  every task finished before the interrupt has been handed to ``finish``; the ``KeyboardInterrupt`` then reaches
  the caller (the command line prints how many finished and exits 130; a rerun resumes).
* **One core per task**: worker processes start with one BLAS thread each.

Backends: ``process`` (a local pool, the default) and ``ray`` (:mod:`scripts.ray_backend`; a local Ray, or a
cluster with ``address``).
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Generic, Literal, TypeVar

T = TypeVar("T")
R = TypeVar("R")

Backend = Literal["process", "ray"]
BACKENDS: tuple[Backend, ...] = ("process", "ray")

#: Attempts per task when its worker dies (the first run and one retry).
ATTEMPTS = 2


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
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return False, f"error: {type(exc).__name__}: {exc} ({os.path.basename(where.filename)}:{where.lineno})"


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
    todo = list(range(len(batch.tasks)))
    while todo:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=get_context("spawn"))
        running: dict[Future[tuple[bool, R | str]], int] = {}
        try:
            submitted = 0
            try:
                for i in todo:
                    attempts[i] += 1
                    running[pool.submit(run_guarded, batch.work, batch.tasks[i])] = i
                    submitted += 1
            except BrokenProcessPool:
                # A worker died while tasks were still being handed out: the rest were never submitted.
                running[_broken()] = todo[submitted]
                running.update({_broken(): j for j in todo[submitted + 1 :]})
            todo = []
            while running:
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    i = running.pop(fut)
                    try:
                        outcome = fut.result()
                    except BrokenProcessPool:
                        # A worker died: every task still in this pool goes to a fresh one (once more each).
                        lost = [i, *running.values()]
                        running.clear()
                        for j in lost:
                            if attempts[j] < ATTEMPTS:
                                todo.append(j)
                            else:
                                reason = f"error: the worker process died {ATTEMPTS} times running it"
                                settle(batch, batch.tasks[j], (False, reason))
                        break
                    settle(batch, batch.tasks[i], outcome)
        except BaseException:
            _stop(pool)
            raise
        pool.shutdown(wait=True)
        todo.sort()


def _broken() -> Future[Any]:
    """A future that failed as the tasks of a broken pool fail."""
    fut: Future[Any] = Future()
    fut.set_exception(BrokenProcessPool("a worker process died"))
    return fut


def _stop(pool: ProcessPoolExecutor) -> None:
    """Terminate the workers now (an interrupt must not wait for their tasks) and cancel what has not started."""
    for p in list(getattr(pool, "_processes", {}).values()):
        if p.is_alive():
            p.terminate()
    # The pool's manager thread reaps the workers too: joining them here raced with it and could leave a worker
    # reaped but not yet marked as ended. Waiting for the pool is quick now that they are terminated.
    pool.shutdown(wait=True, cancel_futures=True)
