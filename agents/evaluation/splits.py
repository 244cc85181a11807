"""Evaluation splits: named, documented lists of what the protocol evaluates on, per level (docs/design.md 6d).

A split is a configuration ``configs/splits/<name>.yaml`` (:class:`SplitConfig`):

* a **task-level** split (``level: task``, ``relopush/Rearrange-v0`` and the planners) lists instance targets
  (``gen-eval-6-8#0:100``, a published family, a scenario file); a target of a generated *training* family is
  refused, so a split never holds a room a policy or a scorer was trained on;
* a **low-level** split (``level: low``, ``relopush/PushOne-v0``) is a fixed list of episode seeds, a range from
  :data:`HELD_OUT_SEEDS_FROM` on: the demonstrations use the seeds below 1,000,000 and the curves of training runs
  evaluate from 1,000,000, so no split episode was trained on or watched during training.

``relopush evaluate --split NAME`` runs every agent on a split and reports per split (:mod:`agents.evaluation.report`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from relopush_env.config import available_configs, check_range, load_config
from relopush_env.errors import ConfigError
from relopush_env.families import family_names, load_family
from relopush_env.scenario import Scenario, load_suites

Level = Literal["task", "low"]
#: The environment of each level.
LEVEL_ENVS: dict[str, str] = {"task": "relopush/Rearrange-v0", "low": "relopush/PushOne-v0"}
#: Episode seeds of the low level from here on are held out: never a demonstration's (below 1,000,000) nor one a
#: training curve evaluates on (1,000,000 on; agents.learning.rl and configs/train/bc.yaml).
HELD_OUT_SEEDS_FROM = 2_000_000


@dataclass(frozen=True)
class SeedRange:
    """Consecutive episode seeds ``first, first + 1, ..., first + count - 1``.

    Attributes:
        first: The first seed.
        count: How many.
    """

    first: int
    count: int

    def __post_init__(self) -> None:
        check_range("seeds", "first", self.first, integer=True)
        if self.first < HELD_OUT_SEEDS_FROM:
            raise ConfigError(f"seeds: first must be at least {HELD_OUT_SEEDS_FROM:,} (the held-out episode seeds), "
                              f"got {self.first}")  # fmt: skip
        check_range("seeds", "count", self.count, 1, integer=True)

    @property
    def seeds(self) -> tuple[int, ...]:
        """The seeds, in order."""
        return tuple(range(self.first, self.first + self.count))


@dataclass(frozen=True)
class SplitConfig:
    """A named evaluation split.

    Attributes:
        name: Split name (``rooms-6-8``), the section of the report.
        level: ``task`` (instance targets) or ``low`` (PushOne-v0 episode seeds).
        description: What the split holds and why, one or two sentences (printed in the report).
        targets: The instance targets of a task-level split, in order.
        seeds: The episode seeds of a low-level split.
    """

    name: str
    level: Level
    description: str
    targets: tuple[str, ...] = ()
    seeds: SeedRange | None = None

    def __post_init__(self) -> None:
        owner = f"split {self.name!r}"
        if self.level == "task":
            if not self.targets or self.seeds is not None:
                raise ConfigError(f"{owner}: a task-level split lists targets and no seeds")
            for target in self.targets:
                family = target.split("#", 1)[0]
                if family in family_names() and load_family(family).purpose == "training":
                    raise ConfigError(f"{owner}: target {target!r} is of the training family {family!r}")
        elif self.seeds is None or self.targets:
            raise ConfigError(f"{owner}: a low-level split has seeds and no targets")

    @property
    def env(self) -> str:
        """The environment of the split's level."""
        return LEVEL_ENVS[self.level]

    def instances(self, limit: int | None = None) -> list[Scenario]:
        """The rooms of a task-level split (the first ``limit`` of each target), each once.

        Raises:
            ConfigError: A low-level split.
            ScenarioError: A target that names no instance.
        """
        if self.level != "task":
            raise ConfigError(f"split {self.name!r} is a low-level split of episode seeds, not of rooms")
        return [m.scenario for m in load_suites(self.targets, limit)]

    def episode_seeds(self) -> tuple[int, ...]:
        """The episode seeds of a low-level split.

        Raises:
            ConfigError: A task-level split.
        """
        if self.seeds is None:
            raise ConfigError(f"split {self.name!r} is a task-level split of rooms, not of episode seeds")
        return self.seeds.seeds


def split_names() -> tuple[str, ...]:
    """Names of the shipped splits."""
    return available_configs("splits")


def load_split(name_or_path: str) -> SplitConfig:
    """A shipped split by name, or a split YAML file.

    Raises:
        ConfigError: No such split, a malformed file, or a shipped file whose ``name`` is not its file name.
    """
    split = load_config(SplitConfig, "splits", name_or_path)
    if name_or_path in split_names() and split.name != name_or_path:
        raise ConfigError(f"configs/splits/{name_or_path}.yaml: name must be {name_or_path!r}, got {split.name!r}")
    return split
