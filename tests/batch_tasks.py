"""Module-level tasks for the batch runner tests (worker processes import them by name)."""

import os
import time
from pathlib import Path


def square(n: int) -> int:
    return n * n


def fail_on_three(n: int) -> int:
    if n == 3:
        raise ValueError("three is not allowed")
    return n


def die_once(marker: str) -> str:
    """Kill the worker the first time (a marker file remembers), succeed the second."""
    p = Path(marker)
    if not p.exists():
        p.write_text("died")
        os._exit(13)
    return "survived"


def always_die(_: str) -> str:
    os._exit(13)


def slow(n: int) -> int:
    time.sleep(0.5)
    return n


def report_pid_then_sleep(folder: str) -> int:
    """Write this worker's pid into ``folder`` and sleep far longer than any test waits."""
    Path(folder, f"{os.getpid()}.pid").write_text("")
    time.sleep(600)
    return os.getpid()


def raise_pages(n: int) -> int:
    """Raise an exception of many long lines (torch's state_dict errors are pages long)."""
    raise RuntimeError("\n".join(f"line {i}: " + "x" * 100 for i in range(n)))
