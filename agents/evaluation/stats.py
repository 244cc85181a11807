"""Per-group statistics of result rows, shared by the planner benchmarks and the evaluation (docs/design.md 3.4, 6b).

A result row is a mapping of column name to text, one row per instance and planner or agent (``results.csv`` of
``relopush bench``, ``evaluation.csv`` of ``relopush evaluate``). Both summaries group their rows by family and
planner or agent (:func:`groups`) and aggregate each group the same way: instances, successes, and medians and
means over the successes (:class:`Group`); the cells are written by :func:`fmt`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

Row = dict[str, str]


def family_of(instance: str) -> str:
    """The family part of an instance name (``boss-8#3`` -> ``boss-8``)."""
    return instance.split("#", 1)[0]


def instance_order(row: Row) -> tuple[str, int, str, int, str]:
    """Sort key of a row about an instance: family (``boss-8`` before ``boss-10``), index, planner or agent."""
    family, _, index = row["instance"].partition("#")
    stem = family.rstrip("0123456789")
    number = family[len(stem) :]
    who = row.get("planner", row.get("agent", ""))
    return stem, int(number) if number else -1, family, int(index) if index.isdigit() else -1, who


def floats(rows: Iterable[Row], key: str) -> list[float]:
    """The non-empty values of a column as floats."""
    return [float(r[key]) for r in rows if r.get(key, "") != ""]


def mean(values: Sequence[float]) -> float:
    """The mean, NaN for no values."""
    return statistics.fmean(values) if values else math.nan


def median(values: Sequence[float]) -> float:
    """The median, NaN for no values."""
    return statistics.median(values) if values else math.nan


def fmt(value: float, digits: int = 1, scale: float = 1.0) -> str:
    """A table cell: ``value * scale`` with ``digits`` decimals, ``-`` for NaN."""
    return "-" if math.isnan(value) else f"{value * scale:.{digits}f}"


def count(rows: Iterable[Row], key: str) -> int:
    """The rows whose flag column ``key`` is ``1``."""
    return sum(1 for r in rows if r.get(key) == "1")


@dataclass(frozen=True)
class Group:
    """The rows of one family and one planner or agent.

    Attributes:
        family: Family name (:func:`family_of` of the instances).
        who: The planner or agent.
        rows: Its rows, in the order given.
        ok: The rows of its successes (``success`` is ``1``).
    """

    family: str
    who: str
    rows: tuple[Row, ...]
    ok: tuple[Row, ...]

    @property
    def n(self) -> int:
        """Instances."""
        return len(self.rows)

    @property
    def successes(self) -> int:
        """Instances solved."""
        return len(self.ok)

    def values(self, key: str) -> list[float]:
        """The values of a column over the successes."""
        return floats(self.ok, key)

    def median(self, key: str) -> float:
        """The median of a column over the successes (NaN for none)."""
        return median(self.values(key))

    def mean(self, key: str) -> float:
        """The mean of a column over the successes (NaN for none)."""
        return mean(self.values(key))


def groups(rows: Iterable[Row], who: str) -> list[Group]:
    """The rows grouped by (family, column ``who``: ``planner`` or ``agent``), in order of first appearance."""
    found: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        found.setdefault((family_of(r["instance"]), r[who]), []).append(r)
    return [Group(family, name, tuple(rs), tuple(r for r in rs if r["success"] == "1"))
            for (family, name), rs in found.items()]  # fmt: skip
