"""Generated instance families: named, seeded, reproducible sets of random scenarios (docs/design.md 3.1).

A family is a configuration ``configs/families/<name>.yaml`` (:class:`FamilyConfig`): a seed, a number of
instances, and the ranges its instances are drawn from (box counts, rooms, box sizes, goal placement). Instance
``i`` is drawn by :func:`relopush_env.scenario.generate_scenario` from ``numpy.random.default_rng([seed, i])``, so
every instance is fixed by the family and its index alone, whatever else is drawn, and targets such as
``gen-train#0:500`` or ``gen-eval-8#3`` work wherever a published family does.

Families have a purpose: ``training`` families feed traces and demonstrations; ``evaluation`` families are never
trained on. Their seeds must differ (tests check it), so no evaluation instance can appear in a training set.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal

import numpy as np

from relopush_env.config import available_configs, check_range, load_config
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.scenario.generator import GeneratorConfig, GoalPlacement, generate_scenario
from relopush_env.scenario.model import Scenario
from relopush_env.scenario.selection import select_indices

Purpose = Literal["training", "evaluation"]

#: Draws of one instance before the family gives up on it (a dense room can fail to place its boxes).
MAX_DRAWS = 20


@dataclass(frozen=True)
class FamilyConfig:
    """A generated instance family (lengths in metres).

    Attributes:
        name: Family name, the target prefix (``gen-train``).
        purpose: ``training`` or ``evaluation``.
        seed: Seed of the family; instance ``i`` comes from ``default_rng([seed, i])``.
        size: Number of instances (indices ``0 .. size - 1``).
        n_boxes: Least and largest box count (inclusive), drawn uniformly per instance.
        rooms: Room sizes ``[width, height]`` to draw from (the workspace is ``[0, 0, width, height]``).
        box_sizes: Box sizes ``[length, width]`` to draw from (one size per instance).
        goals: Goal placement (``walls``, ``inside`` or ``mixed``).
        clearance: Least gap between boxes and between goals.
        start_margin: Least gap between a box's start and the walls (goals may lie along the walls).
        robot_spec: Robot configuration name.
    """

    name: str
    purpose: Purpose
    seed: int
    size: int
    n_boxes: tuple[int, int]
    rooms: tuple[tuple[float, float], ...]
    box_sizes: tuple[tuple[float, float], ...] = ((0.15, 0.15),)
    goals: GoalPlacement = "mixed"
    clearance: float = 0.3
    start_margin: float = 0.7
    robot_spec: str = "mushr"

    def __post_init__(self) -> None:
        owner = f"family {self.name!r}"
        check_range(owner, "seed", self.seed, 0, integer=True)
        check_range(owner, "size", self.size, 1, integer=True)
        check_range(owner, "n_boxes[0]", self.n_boxes[0], 1, integer=True)
        check_range(owner, "n_boxes[1]", self.n_boxes[1], self.n_boxes[0], integer=True)
        check_range(owner, "clearance", self.clearance, 0.0)
        check_range(owner, "start_margin", self.start_margin, 0.0)
        if not self.rooms or not self.box_sizes:
            raise ConfigError(f"{owner}: rooms and box_sizes must each list at least one size")
        for what, sizes in (("rooms", self.rooms), ("box_sizes", self.box_sizes)):
            for i, (a, b) in enumerate(sizes):
                check_range(owner, f"{what}[{i}][0]", a, 0.0, open_low=True)
                check_range(owner, f"{what}[{i}][1]", b, 0.0, open_low=True)

    def instance(self, index: int) -> Scenario:
        """Instance ``index`` of the family, named ``<name>#<index>``.

        Raises:
            ScenarioError: The index is outside the family, or no draw of it places every box.
        """
        if not 0 <= index < self.size:
            raise ScenarioError(f"{self.name}: no instance #{index} ({self.name} has {self.size}, numbered from 0)")
        last: ScenarioError | None = None
        for draw in range(MAX_DRAWS):
            rng = np.random.default_rng([self.seed, index, draw])
            n = int(rng.integers(self.n_boxes[0], self.n_boxes[1] + 1))
            width, height = self.rooms[int(rng.integers(len(self.rooms)))]
            box = self.box_sizes[int(rng.integers(len(self.box_sizes)))]
            cfg = GeneratorConfig(n_boxes=n, workspace=(0.0, 0.0, width, height), box_size=box,
                                  clearance=self.clearance, start_margin=self.start_margin, goals=self.goals,
                                  robot_spec=self.robot_spec,
                                  max_attempts=500)  # fmt: skip
            try:
                return generate_scenario(rng, cfg, name=f"{self.name}#{index}")
            except ScenarioError as exc:
                last = exc
        raise ScenarioError(f"{self.name}#{index}: no placement in {MAX_DRAWS} draws ({last})")

    def instances(self, selection: slice | int | None = None) -> list[Scenario]:
        """The instances a selection names (all, one index, or a slice of indices; indices count from 0).

        Raises:
            ScenarioError: A negative index, an index beyond the family, or a slice that names no instance
                (:func:`relopush_env.scenario.select_indices`).
        """
        if selection is None:
            target = self.name
        elif isinstance(selection, int):
            target = f"{self.name}#{selection}"
        else:
            start, stop = ("" if v is None else v for v in (selection.start, selection.stop))
            target = f"{self.name}#{start}:{stop}"
        return [self.instance(i) for i in select_indices(selection, self.size, target)]


def family_names() -> tuple[str, ...]:
    """Names of the shipped generated families."""
    return available_configs("families")


@cache
def load_family(name: str) -> FamilyConfig:
    """A shipped generated family by name.

    Raises:
        ConfigError: No such family, or a malformed file.
    """
    family = load_config(FamilyConfig, "families", name)
    if family.name != name:
        raise ConfigError(f"configs/families/{name}.yaml: name must be {name!r}, got {family.name!r}")
    return family
