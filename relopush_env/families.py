"""Generated instance families: named, seeded, reproducible sets of random scenarios (docs/design.md 3.1).

A family is a configuration ``configs/families/<name>.yaml`` (:class:`FamilyConfig`): a seed, a number of
instances, and the ranges its instances are drawn from (box counts, rooms, box sizes, goal placement). Instance
``i`` is drawn by :func:`relopush_env.scenario.generate_scenario` from ``numpy.random.default_rng([seed, i, d])``
(``d`` counts the draws of the index until one places every box), so every instance is fixed by the family and
its index alone, whatever else is drawn, and targets such as ``gen-train#0:500`` or ``gen-eval-8#3`` work wherever
a published family does.

Families have a purpose: ``training`` families feed traces and demonstrations; ``evaluation`` families are never
trained on. Their seeds must differ (tests check it), so no evaluation instance can appear in a training set.
An evaluation family holds no instance that :func:`relopush_env.certificate.certify_unsolvable` proves unsolvable:
a draw it rejects is replaced by the next draw of the same index (``default_rng([seed, i, draw + 1])``), so index
``i`` still names one instance, found by drawing alone.

A family with a ``witness`` section is *witnessed* (:mod:`relopush_env.witnessed`): its goals are made by pushes
with the planner's motion model when the family is generated (``relopush families generate NAME``), and its
instances are read from the shipped file of the family, not drawn at load time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Literal

import numpy as np

from relopush_env.certificate import certify_unsolvable
from relopush_env.config import available_configs, check_range, config_digest, load_config, to_mapping
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.scenario.generator import GeneratorConfig, GoalPlacement, generate_scenario
from relopush_env.scenario.model import Scenario
from relopush_env.scenario.selection import select_indices
from relopush_env.witnessed import WitnessConfig, WitnessedFile, WitnessedInstance, read_witnessed, shipped_path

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
        goals: Goal placement (``walls``, ``inside`` or ``mixed``; a witnessed family's pushes make its goals).
        clearance: Least gap between boxes and between goals.
        start_margin: Least gap between a box's start and the walls (goals may lie along the walls).
        robot_spec: Robot configuration name.
        witness: How the goals are made by pushes (a witnessed family), or ``None`` (goals drawn).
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
    witness: WitnessConfig | None = None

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

    @property
    def is_witnessed(self) -> bool:
        """Whether the family's goals are made by pushes (its instances are shipped, not drawn)."""
        return self.witness is not None

    def generation_digest(self) -> str:
        """A hash of the settings the instances depend on (everything but the name, purpose and size)."""
        settings = to_mapping(self)
        for key in ("name", "purpose", "size"):
            del settings[key]
        return config_digest(settings)

    def draw(self, rng: np.random.Generator, index: int) -> Scenario:
        """One draw of instance ``index``: its box count, room and box size, then the placement, all from ``rng``.

        Raises:
            ScenarioError: The boxes do not fit (:func:`relopush_env.scenario.generate_scenario`).
        """
        n = int(rng.integers(self.n_boxes[0], self.n_boxes[1] + 1))
        width, height = self.rooms[int(rng.integers(len(self.rooms)))]
        box = self.box_sizes[int(rng.integers(len(self.box_sizes)))]
        cfg = GeneratorConfig(n_boxes=n, workspace=(0.0, 0.0, width, height), box_size=box,
                              clearance=self.clearance, start_margin=self.start_margin, goals=self.goals,
                              robot_spec=self.robot_spec,
                              max_attempts=500)  # fmt: skip
        return generate_scenario(rng, cfg, name=f"{self.name}#{index}")

    def _check_index(self, index: int) -> None:
        if not 0 <= index < self.size:
            raise ScenarioError(f"{self.name}: no instance #{index} ({self.name} has {self.size}, numbered from 0)")

    def instance(self, index: int) -> Scenario:
        """Instance ``index`` of the family, named ``<name>#<index>``.

        A drawn family's instance is the first draw ``d`` (``default_rng([seed, index, d])``) that places every box
        and, in an evaluation family, that the certificate of unsolvability does not reject; a witnessed family's
        is read from its shipped file.

        Raises:
            ScenarioError: The index is outside the family, no draw of it is kept, or a witnessed family's file
                is missing or was generated with other settings.
        """
        if self.is_witnessed:
            return self.witnessed(index).scenario
        return self._kept(index, certified=self.purpose == "evaluation")

    def first_placement(self, index: int) -> Scenario:
        """The first draw of ``index`` that places every box, whatever the certificate of unsolvability says.

        It is a training family's instance, and an evaluation family's unless the certificate rejects it.

        Raises:
            ScenarioError: The index is outside the family, or no draw places every box.
        """
        return self._kept(index, certified=False)

    def _kept(self, index: int, certified: bool) -> Scenario:
        self._check_index(index)
        last = "no draw"
        for draw in range(MAX_DRAWS):
            rng = np.random.default_rng([self.seed, index, draw])
            try:
                scenario = self.draw(rng, index)
            except ScenarioError as exc:
                last = str(exc)
                continue
            proof = certify_unsolvable(scenario) if certified else ()
            if not proof:
                return scenario
            last = f"draw {draw} is unsolvable: {proof[0]}"
        raise ScenarioError(f"{self.name}#{index}: no instance kept in {MAX_DRAWS} draws ({last})")

    def witnessed(self, index: int) -> WitnessedInstance:
        """Instance ``index`` of a witnessed family with its witness.

        Raises:
            ScenarioError: The family is not witnessed, the index is outside it, or its shipped file is missing,
                malformed, or was generated with other settings or another size.
        """
        self._check_index(index)
        if not self.is_witnessed:
            raise ScenarioError(f"{self.name}: not a witnessed family (its goals are drawn, not made by pushes)")
        return shipped_witnessed(self).instances[index]

    def instances(self, selection: slice | int | None = None) -> list[Scenario]:
        """The instances a selection names (all, one index, or a slice of indices; indices count from 0).

        Raises:
            ScenarioError: A negative index, an index beyond the family, or a slice that names no instance
                (:func:`relopush_env.scenario.select_indices`).
        """
        return [self.instance(i) for i in self.indices(selection)]

    def indices(self, selection: slice | int | None = None) -> Sequence[int]:
        """The indices a selection names (see :meth:`instances`)."""
        if selection is None:
            target = self.name
        elif isinstance(selection, int):
            target = f"{self.name}#{selection}"
        else:
            start, stop = ("" if v is None else v for v in (selection.start, selection.stop))
            target = f"{self.name}#{start}:{stop}"
        return select_indices(selection, self.size, target)


def witness_of(scenario: Scenario) -> WitnessedInstance | None:
    """The shipped witness of a scenario loaded from a witnessed family (``dense-20#3``), else ``None``.

    Raises:
        ScenarioError: The scenario names a witnessed family whose shipped file cannot be read.
    """
    base, sep, index = scenario.name.partition("#")
    if not sep or not index.isdigit() or base not in family_names():
        return None
    family = load_family(base)
    if not family.is_witnessed or int(index) >= family.size:
        return None
    found = family.witnessed(int(index))
    return found if found.scenario.digest() == scenario.digest() else None


@cache
def shipped_witnessed(family: FamilyConfig) -> WitnessedFile:
    """The shipped file of a witnessed family, read once per process and checked against the family's settings.

    Raises:
        ScenarioError: The file is missing or malformed, or holds instances of other settings or another count.
    """
    path = shipped_path(family.name)
    regenerate = f"regenerate them with `relopush families generate {family.name}`"
    if not path.exists():
        raise ScenarioError(f"{family.name}: no shipped instances ({path} is missing); {regenerate}")
    data = read_witnessed(path, family.name, family.robot_spec)
    if data.settings != family.generation_digest():
        raise ScenarioError(f"{path}: made with other settings than configs/families/{family.name}.yaml; {regenerate}")
    if len(data.instances) != family.size:
        raise ScenarioError(
            f"{path}: holds {len(data.instances)} instances, the family has {family.size}; {regenerate}"
        )
    return data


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
