"""Per-group statistics of result rows, shared by the planner benchmarks and the evaluation (docs/design.md 3.4, 6b).

A result row is a mapping of column name to text, one row per instance and planner or agent (``results.csv`` of
``relopush bench``, ``evaluation.csv`` of ``relopush evaluate``). Both summaries group their rows by family and
planner or agent (:func:`groups`) and aggregate each group the same way: instances, successes, and medians and
means over the successes (:class:`Group`); the cells are written by :func:`fmt`.

The evaluation protocol (docs/design.md 6d) adds the statistics of a success rate and of two agents on the same
rooms or episodes: the Wilson score interval of a rate (:func:`wilson_interval`), the exact McNemar test of paired
outcomes (:func:`paired_outcomes`, :func:`mcnemar_p`) and the spread of rates over seeds (:func:`spread`). They are
computed exactly with the standard library (``scipy.stats.binomtest`` gives the same figures; the tests compare).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

Row = dict[str, str]
K = TypeVar("K", bound=Hashable)

#: The standard normal quantile of a two-sided 95 % interval (``scipy.stats.norm.ppf(0.975)``).
Z95 = 1.959963984540054


def family_of(instance: str) -> str:
    """The family part of an instance name (``boss-8#3`` -> ``boss-8``)."""
    return instance.split("#", 1)[0]


def instance_order(row: Row) -> tuple[str, int, str, int, str, int]:
    """Sort key of a row about an instance: family (``boss-8`` before ``boss-10``), index, planner or agent, seed.

    Rows without a seed (a planner, a deterministic agent) come before the seeds of the same agent.
    """
    family, _, index = row["instance"].partition("#")
    stem = family.rstrip("0123456789")
    number = family[len(stem) :]
    who = row.get("planner", row.get("agent", ""))
    return stem, int(number) if number else -1, family, int(index) if index.isdigit() else -1, who, seed_order(row)


def seed_order(row: Row) -> int:
    """Sort key of a row's ``seed`` column: its value, -1 for none."""
    seed = row.get("seed", "")
    return int(seed) if seed else -1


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


@dataclass(frozen=True)
class Interval:
    """A confidence interval of a rate (both ends in [0, 1]; NaN for a rate of no trials).

    Attributes:
        low: Lower end.
        high: Upper end.
    """

    low: float
    high: float


def wilson_interval(successes: int, n: int, z: float = Z95) -> Interval:
    """The Wilson score interval of ``successes`` out of ``n`` trials (95 % by default).

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or ``n`` successes: 0/n gives
    ``[0, z^2 / (n + z^2)]``, n/n gives ``[n / (n + z^2), 1]``.

    Raises:
        ValueError: ``successes`` outside ``0 .. n``.
    """
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in 0..{n}, got {successes}")
    if n == 0:
        return Interval(math.nan, math.nan)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # At 0 and n successes one end is exactly 0 or 1; rounding must not leave it a hair inside.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(low, high)


def mcnemar_p(only_a: int, only_b: int) -> float:
    """The exact McNemar test: two-sided p of ``only_a`` against ``only_b`` discordant pairs.

    Under the hypothesis that both agents succeed equally often, each discordant pair (one solved, the other not)
    falls either way with probability 1/2, so the smaller count is binomial(``only_a + only_b``, 1/2); the p value
    is twice its lower tail, at most 1 (``scipy.stats.binomtest(only_a, only_a + only_b).pvalue``), and 1 without
    discordant pairs. Computed in exact integers, then rounded once.

    Raises:
        ValueError: A negative count.
    """
    if only_a < 0 or only_b < 0:
        raise ValueError(f"counts must be >= 0, got {only_a} and {only_b}")
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1))
    return min(1.0, tail / (1 << (n - 1)))  # twice the tail over 2^n


@dataclass(frozen=True)
class PairedOutcomes:
    """Two agents' outcomes on the same rooms (or episodes): the four cells of McNemar's table.

    Attributes:
        both: Solved by both.
        only_a: Solved by A only.
        only_b: Solved by B only.
        neither: Solved by neither.
    """

    both: int
    only_a: int
    only_b: int
    neither: int

    @property
    def n(self) -> int:
        """Rooms both agents ran on."""
        return self.both + self.only_a + self.only_b + self.neither

    @property
    def p(self) -> float:
        """The exact McNemar p of the discordant pairs (:func:`mcnemar_p`)."""
        return mcnemar_p(self.only_a, self.only_b)


def paired_outcomes(a: Mapping[K, bool], b: Mapping[K, bool]) -> PairedOutcomes:
    """The paired table of two agents' successes by room, over the rooms both ran on (the others left out)."""
    shared = [k for k in a if k in b]
    return PairedOutcomes(
        sum(1 for k in shared if a[k] and b[k]),
        sum(1 for k in shared if a[k] and not b[k]),
        sum(1 for k in shared if b[k] and not a[k]),
        sum(1 for k in shared if not (a[k] or b[k])),
    )


@dataclass(frozen=True)
class Spread:
    """The spread of values over runs (success rates over seeds).

    Attributes:
        n: Values.
        mean: Their mean (NaN for none).
        std: Their sample standard deviation (``n - 1`` in the denominator; NaN for fewer than two).
        low: The least (NaN for none).
        high: The largest (NaN for none).
    """

    n: int
    mean: float
    std: float
    low: float
    high: float


def spread(values: Sequence[float]) -> Spread:
    """Mean, sample standard deviation, least and largest of ``values``."""
    if not values:
        return Spread(0, math.nan, math.nan, math.nan, math.nan)
    std = statistics.stdev(values) if len(values) > 1 else math.nan
    return Spread(len(values), statistics.fmean(values), std, min(values), max(values))
