"""Resumable tables: the one job -> row -> table driver of every batch command.

``relopush bench``, ``execute-bench``, ``traces``, ``demos`` and both kinds of ``evaluate`` write one CSV row per job
(an instance and a planner, an episode, an agent) as the jobs finish, and a rerun on the same folder resumes. They
all run through :func:`open_table` and :meth:`OpenTable.run`::

    with open_table(Table(path, COLUMNS, "results", key=..., row_key=..., same_inputs=..., conflict=...)) as table:
        run = table.run(jobs, work, fail, n_jobs=2, progress=bar)
        write_summary(run.rows)


* **the table**: a CSV file of text rows identified by its header (reading a file whose header is not the expected
  one is an error: a folder of another version or another kind of table, never a silent mix-up), written atomically
  after every row, rows sorted so that files diff cleanly;
* **the lock**: a second run on the same table is refused while the first holds it (:func:`relopush_env.files.
  exclusive`);
* **the outputs, before any work**: the table, the files the command writes from its rows at the end
  (``summaries``: summary.md, report.png) and the file of every job still to run (``files``: a plan, a trace, an
  episode) must be writable regular files or not exist yet, and two rows never share a file (two scenario names
  that differ only in a character a file name cannot hold, ``#`` against ``_``): otherwise the run is refused
  before the first job;
* **the resume rule** (:func:`pending`): a job runs when it has no row or when its row must be made again: its
  task failed because of its surroundings (a file system that refused, a model that did not load, a worker that
  died, a time-out: :func:`scripts.batch.environmental`), or the table says so (``redo``: a failed row, a lost
  output file); a row made from other inputs under the same key is refused, not overwritten and not mixed in;
* **the batch** (:func:`scripts.batch.run_batch`): the jobs run on the chosen backend, a failure becomes a row
  through ``fail``, and progress is reported after every row;
* **the end**: what the command does with the rows (summaries, datasets) happens while it still holds the table.

A row is a mapping of column name to text.
"""

from __future__ import annotations

import contextlib
import csv
import io
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

from agents.evaluation.stats import instance_order
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text, check_output_file, exclusive
from scripts.batch import Backend, Batch, counted, environmental, run_batch

Row = dict[str, str]
J = TypeVar("J")
R = TypeVar("R")


def pending(jobs: Iterable[J], rows: Mapping[Any, Row], key: Callable[[J], Any], same_inputs: Callable[[J, Row], bool],
            conflict: Callable[[J], str], redo: Callable[[J, Row], bool] | None = None) -> list[J]:  # fmt: skip
    """The jobs a resumable table still has to run.

    Those without a row run, those whose task failed because of its surroundings (the row's ``reason``:
    :func:`scripts.batch.environmental`), and those whose row ``redo`` says to make again (a failed row, a lost
    output file).

    Raises:
        RelopushError: A job has a row made from other inputs (``same_inputs`` false); ``conflict(job)`` is the
            text, naming the table, the row and what to do.
    """
    todo = []
    for job in jobs:
        old = rows.get(key(job))
        if old is None or environmental(old.get("reason", "")) or (redo is not None and redo(job, old)):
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
        RelopushError: The file exists with another header, or is not a CSV table (bytes that are not UTF-8, a
            field longer than the csv module reads).
    """
    if not path.is_file():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != tuple(columns):
                raise RelopushError(
                    f"{path}: not a {what} file of this version (header {reader.fieldnames}); use another folder"
                )
            return list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise RelopushError(f"{path}: not a readable {what} file ({exc}); use another folder") from None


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


@dataclass(frozen=True)
class Table(Generic[J]):
    """A resumable table and the rule that resumes it.

    Attributes:
        path: The CSV file.
        columns: Its header.
        what: What it is, for messages (``results``, ``trace index``).
        key: The key of a job's row.
        row_key: The key of a row read back (the same key as ``key`` of the job that made it).
        same_inputs: Whether an existing row was made from the job's inputs (digests of the scenario, the
            configuration, the model...).
        conflict: The message refusing a job whose row was made from other inputs (naming the table, the row and
            what to do).
        redo: Whether an existing row must be made again although its inputs are the same (``None``: only when its
            task failed because of its surroundings, as for every table).
        order: Sort key of the rows in the file (``None``: in the order they were made).
        files: The files a row's job writes beside the table, by the row's key (paths relative to the table's
            folder: a plan, a trace, an episode); ``None``: none.
        summaries: The files the command writes from the rows at the end (relative to the table's folder).
    """

    path: Path
    columns: tuple[str, ...]
    what: str
    key: Callable[[J], Hashable]
    row_key: Callable[[Row], Hashable]
    same_inputs: Callable[[J, Row], bool]
    conflict: Callable[[J], str]
    redo: Callable[[J, Row], bool] | None = None
    order: Callable[[Row], Any] | None = instance_order
    files: Callable[[Hashable], tuple[str, ...]] | None = None
    summaries: tuple[str, ...] = ()

    def check_outputs(self) -> None:
        """Refuse, before any work, a table or summary that cannot be written as a regular file.

        Raises:
            RelopushError: One line naming the path (:func:`relopush_env.files.check_output_file`).
        """
        for path in (self.path, *(self.path.parent / name for name in self.summaries)):
            check_output_file(path)

    def check_files(self, keys: Iterable[Hashable], todo: Iterable[Hashable]) -> None:
        """Refuse, before any work, two rows that would write one file, and a job's file that cannot be written.

        Args:
            keys: The keys of every row, those already in the table and those of the jobs.
            todo: The keys of the jobs that will run.

        Raises:
            RelopushError: Naming the file and both rows, or the file and what is wrong with it.
        """
        if self.files is None:
            return
        owner: dict[str, Hashable] = {}
        for key in keys:
            for name in self.files(key):
                other = owner.setdefault(name, key)
                if other != key:
                    raise RelopushError(
                        f"{self.path.parent / name}: both {_shown(other)} and {_shown(key)} would write this file "
                        "(their names differ only in characters a file name cannot hold); rename one of them or "
                        "use another folder"
                    )
        for key in todo:
            for name in self.files(key):
                check_output_file(self.path.parent / name)


def _shown(key: Hashable) -> str:
    """A row's key in a message (``icra-3#0 / boss``)."""
    return " / ".join(map(str, key)) if isinstance(key, tuple) else str(key)


class InstanceJob(Protocol):
    """A job of one instance and one planner or agent (the bench and evaluation tables)."""

    @property
    def key(self) -> tuple[str, ...]:
        """The instance's name, the planner's or agent's, then the values of the table's other key columns."""

    def digests(self) -> tuple[str, str]:
        """Digests of the scenario's content and of the planner's or agent's inputs."""


IJ = TypeVar("IJ", bound=InstanceJob)


def instance_table(
    path: Path,
    columns: tuple[str, ...],
    what: str,
    who: str,
    inputs: str,
    more_keys: tuple[str, ...] = (),
    files: Callable[[Hashable], tuple[str, ...]] | None = None,
    summaries: tuple[str, ...] = (),
) -> Table[IJ]:
    """The table of one row per (instance, ``who``, ``more_keys``...), resumed when both digests match.

    Args:
        path: The CSV file.
        columns: Its header, with ``instance``, ``who``, ``more_keys``, ``scenario_digest`` and ``<who>_digest``.
        what: What it is, for messages (``results``).
        who: The column of the planner or agent (``planner``, ``agent``).
        inputs: What the second digest is of, for the message refusing other inputs (``planner configuration``).
        more_keys: Further key columns (the ``seed`` of a stochastic agent), in the order of the job's key.
        files: The files a row's job writes, by its key (:attr:`Table.files`).
        summaries: The files written from the rows at the end (:attr:`Table.summaries`).
    """
    return Table(
        path,
        columns,
        what,
        key=lambda job: job.key,
        row_key=lambda row: (row["instance"], row[who], *(row[c] for c in more_keys)),
        same_inputs=lambda job, old: (old["scenario_digest"], old[f"{who}_digest"]) == job.digests(),
        conflict=lambda job: (
            f"{path}: the row of {' / '.join(k for k in job.key if k)} was made from another scenario or {inputs} "
            "of the same name; use another folder (or delete the row)"
        ),
        files=files,
        summaries=summaries,
    )


def sorted_rows(rows: Iterable[Row]) -> tuple[Row, ...]:
    """Rows about instances in the order of the files: family, instance index, planner or agent."""
    return tuple(sorted(rows, key=instance_order))


@dataclass(frozen=True)
class TableRun:
    """What :meth:`OpenTable.run` did.

    Attributes:
        rows: Every row of the table after the run, by key (the rows of earlier runs included).
        ran: Jobs run in this call.
        skipped: Jobs whose rows were kept from an earlier run.
    """

    rows: Mapping[Hashable, Row]
    ran: int
    skipped: int


class OpenTable(Generic[J]):
    """A resumable table held by this run (:func:`open_table`): its rows, and :meth:`run` for the jobs left."""

    def __init__(self, table: Table[J]) -> None:
        self.table = table
        #: Every row, by key: those read back, then each one as its job finishes.
        self.rows: dict[Hashable, Row] = {table.row_key(r): r for r in read_table(table.path, table.columns,
                                                                                   table.what)}  # fmt: skip

    def run(
        self,
        jobs: Sequence[J],
        work: Callable[[J], R],
        fail: Callable[[J, str], R],
        *,
        to_row: Callable[[J, R], Row] | None = None,
        n_jobs: int = 1,
        backend: Backend = "process",
        address: str | None = None,
        progress: Callable[[int, int], object] | None = None,
    ) -> TableRun:
        """Run the jobs that still have to run (:func:`pending`), writing the table after every row.

        Args:
            jobs: Every job of the table (the ones with a row of the same inputs are skipped).
            work: Does one job in a worker (module level, so that worker processes can import it).
            fail: The result of a job whose work raised or whose worker died, from its reason.
            to_row: Turns a job's result into its row in the driver (default: the result is the row), for results
                that carry more than the row (an episode to save first).
            n_jobs: Jobs at a time (worker processes, or the CPUs of a local Ray).
            backend: ``process`` or ``ray`` (:mod:`scripts.batch`).
            address: Ray cluster address (``ray`` backend).
            progress: Called after every row with (rows made in this call, rows to make in this call).

        Raises:
            RelopushError: A row was made from other inputs, two rows would write one file, or a job's file cannot
                be written (before anything runs).
            KeyboardInterrupt: After keeping every row finished so far (a rerun resumes).
        """
        table, rows = self.table, self.rows
        todo = pending(jobs, rows, table.key, table.same_inputs, table.conflict, table.redo)
        table.check_files([*rows, *(table.key(job) for job in jobs)], [table.key(job) for job in todo])

        def record(job: J, result: R) -> None:
            rows[table.key(job)] = to_row(job, result) if to_row is not None else result  # type: ignore[assignment]
            write_table(table.path, rows.values(), table.columns, table.order)

        run_batch(Batch(todo, work, counted(record, len(todo), progress), fail), n_jobs, backend, address)
        return TableRun(rows, len(todo), len(jobs) - len(todo))


@contextlib.contextmanager
def open_table(table: Table[J]) -> Iterator[OpenTable[J]]:
    """Hold ``table`` for this run (refusing a second run) and read its rows.

    What follows :meth:`OpenTable.run` inside the ``with`` block (summaries, a dataset of the rows) still holds the
    table.

    Raises:
        RelopushError: The table or a summary cannot be written (:meth:`Table.check_outputs`), another run holds
            the table, or its file is of another version.
        OutputError: The lock file cannot be created.
    """
    table.check_outputs()
    with exclusive(table.path):
        yield OpenTable(table)
