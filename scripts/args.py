"""Argument types shared by the sub-commands: each rejects bad input with a message naming the value."""

from __future__ import annotations

import argparse
import json
import math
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


def add_batch_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every batch command shares: parallelism, backend, progress bar."""
    parser.add_argument("--jobs", type=positive_int, default=1, metavar="J",
                        help="tasks at a time: worker processes, or the CPUs of a local Ray (default 1)")  # fmt: skip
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
    """Refuse flag combinations that make no sense (one line, before any work)."""
    from relopush_env.errors import RelopushError

    if args.address and args.backend != "ray":
        raise RelopushError("--address names a Ray cluster: use it with --backend ray")
