"""Argument types shared by the sub-commands: each rejects bad input with a message naming the value."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable
from typing import Any


def non_negative_int(text: str) -> int:
    """A whole number >= 0."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {n}")
    return n


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {n}")
    return n


def int_in(low: int, high: int, what: str = "") -> Callable[[str], int]:
    """A whole number in ``[low, high]``: the argument type of a size flag (no flag asks for unbounded memory).

    Args:
        low: The least value.
        high: The largest value.
        what: Why ``high`` is the limit, appended to the message (``, the most box slots of an environment``).
    """

    def parse(text: str) -> int:
        n = _whole(text)
        if not low <= n <= high:
            raise argparse.ArgumentTypeError(f"expected a whole number in [{low}, {high:,}]{what}, got {n:,}")
        return n

    return parse


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


#: The most episodes one flag asks for (``--episodes``, ``--eval-episodes``): the seeds of a range of a million.
MAX_EPISODES = 1_000_000


def episodes(text: str) -> int:
    """A number of episodes: 1 to :data:`MAX_EPISODES`."""
    return int_in(1, MAX_EPISODES)(text)


def box_slots(text: str) -> int:
    """Box slots of an environment (``--max-boxes``): 1 to :data:`relopush_env.envs.push.MAX_BOXES`."""
    from relopush_env.envs.push import MAX_BOXES

    return int_in(1, MAX_BOXES, ", the most box slots of an environment")(text)


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def picture(text: str) -> str:
    """A picture file name (.png, .pdf or .svg)."""
    if not text.lower().endswith((".png", ".pdf", ".svg")):
        raise argparse.ArgumentTypeError(f"expected a .png, .pdf or .svg file name, got {text!r}")
    return text


def name_list(text: str) -> list[str]:
    """A comma-separated list of names (no empty entries)."""
    names = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not n for n in names):
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def json_mapping(text: str) -> dict[str, Any]:
    """A JSON object given on the command line (environment keyword arguments)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
    return value


#: The most tasks at a time (``--jobs``): worker processes are started up to that many.
MAX_JOBS = 256


def add_batch_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every batch command shares: parallelism, backend, progress bar."""
    parser.add_argument("--jobs", type=int_in(1, MAX_JOBS), default=1, metavar="J",
                        help="tasks at a time: worker processes, or the CPUs of a local Ray (default 1; more than "
                        "the machine's cores share them, with a warning)")  # fmt: skip
    parser.add_argument(
        "--backend",
        choices=("process", "ray"),
        default="process",
        help="where tasks run: local worker processes (default) or Ray (pip install 'relopush[ray]')",
    )
    parser.add_argument(
        "--address",
        metavar="ADDR",
        help="Ray cluster to join (default: RAY_ADDRESS, else a local Ray with --jobs CPUs); --backend ray only",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_batch_arguments(args: argparse.Namespace) -> None:
    """Refuse flag combinations that make no sense (one line, before any work); warn of more jobs than cores.

    Tasks on this machine (worker processes, or a local Ray) beyond its cores share them: each runs slower, and the
    planning times of the rows are not comparable with those of a run of one task per core.
    """
    from relopush_env.errors import RelopushError

    if args.address and args.backend != "ray":
        raise RelopushError("--address names a Ray cluster: use it with --backend ray")
    cores = available_cores()
    local = args.backend == "process" or not (args.address or os.environ.get("RAY_ADDRESS"))
    if local and args.jobs > cores:
        print(f"relopush: warning: --jobs {args.jobs} is more than the {cores} cores of this machine: the tasks share "
              "them (each runs slower, and planning times are not those of one task per core)",
              file=sys.stderr)  # fmt: skip


def available_cores() -> int:
    """The cores this process may run on (Linux: its affinity), else the machine's."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
