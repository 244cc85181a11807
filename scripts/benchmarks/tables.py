"""Shared code of the benchmark harnesses: result tables and the machine line.

Result tables are CSV files of text rows, written atomically and read back to resume.

A row is a mapping of column name to text. A table is identified by its header: reading a file whose header is
not the expected one is an error (a results folder of another version, or another kind of table), never a
silent mix-up. Rows about instances sort by (family, instance index, planner), so files diff cleanly. Their
aggregates (families, success counts, medians and means over successes) are :mod:`agents.evaluation.stats`.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from agents.evaluation.stats import instance_order
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text

Row = dict[str, str]
J = TypeVar("J")


def pending(jobs: Iterable[J], rows: Mapping[Any, Row], key: Callable[[J], Any], same_inputs: Callable[[J, Row], bool],
            conflict: Callable[[J], str], redo: Callable[[J, Row], bool] | None = None) -> list[J]:  # fmt: skip
    """The jobs a resumable table still has to run.

    Those without a row run, and those whose row ``redo`` says to make again (a failed row, a lost output file).

    Raises:
        RelopushError: A job has a row made from other inputs (``same_inputs`` false); ``conflict(job)`` is the
            text, naming the table, the row and what to do.
    """
    todo = []
    for job in jobs:
        old = rows.get(key(job))
        if old is None or (redo is not None and redo(job, old)):
            todo.append(job)
        elif not same_inputs(job, old):
            raise RelopushError(conflict(job))
    return todo


def read_table(path: Path, columns: Sequence[str], what: str) -> list[Row]:
    """Rows of an existing table (empty if there is none).

    Args:
        path: The CSV file.
        columns: The expected header.
        what: What the table is, for the error message (``results``, ``execution``).

    Raises:
        RelopushError: The file exists with another header.
    """
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != tuple(columns):
            raise RelopushError(
                f"{path}: not a {what} file of this version (header {reader.fieldnames}); use another folder"
            )
        return list(reader)


def write_table(
    path: Path, rows: Iterable[Row], columns: Sequence[str], order: Callable[[Row], Any] | None = instance_order
) -> None:
    """Write a table atomically, rows sorted by ``order`` (``None``: as given); missing columns left empty."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for r in rows if order is None else sorted(rows, key=order):
        w.writerow({k: r.get(k, "") for k in columns})
    atomic_write_text(path, buf.getvalue())


def machine_line(**versions: str) -> str:
    """One line naming the processor, the core count, Python and the given package versions."""
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            names = [line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")]
        if names:
            cpu = names[0]
    except OSError:
        pass
    extra = "".join(f", {name} {version}" for name, version in versions.items())
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}{extra}"
