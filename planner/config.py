"""Planner configurations: one frozen dataclass, one YAML file per named planner (``configs/planner/*.yaml``).

The five planners of DESIGN 5.8 share the code and differ by configuration: the search (DFS with backtracking
or greedy), the prerelocation mode, and the motion model (PT-graph of Dubins pushes, or hybrid A* pushes for the
MP-only baseline).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from planner.blocking import BlockerConfig
from planner.motion.collision import CollisionConfig
from planner.motion.transit import TransitConfig
from planner.prerelocation import PRERELOCATION_MODES, PrerelocationConfig, PrerelocationMode
from planner.pt_graph import GraphConfig
from relopush_env.config import available_configs, load_config
from relopush_env.errors import ConfigError

SearchMode = Literal["dfs", "greedy"]
LazyMode = Literal["off", "bounds", "learned"]
MotionModel = Literal["pt_graph", "hybrid_astar"]

#: The planners of DESIGN 5.8, by name; each has ``configs/planner/<name>.yaml``.
PLANNER_NAMES = ("boss", "boss-lazy", "boss-learned", "relopush", "relopush-b", "relopush-bo", "mp-only")


@dataclass(frozen=True)
class PlannerConfig:
    """Everything that defines a planner.

    Attributes:
        name: Planner name written into plans and results.
        search: ``dfs`` (cost-ordered depth-first search with backtracking) or ``greedy`` (first feasible
            candidate at each depth, no backtracking).
        prerelocation: Prerelocation mode: ``none``, ``straight``, ``optimized`` or ``seeded`` (DESIGN 5.5).
        motion: ``pt_graph`` (Dubins pushes over the PT-graph) or ``hybrid_astar`` (MP-only: every push planned
            by hybrid A* at ``r_push``, forward only, no graph).
        time_limit_s: Planning time budget, seconds (120 in the published experiments).
        restart_backtracks: Backtracks a DFS pass may spend before it restarts with the box most often found
            unreachable promoted (doubled at every restart; 0: one plain DFS pass). See ``Search``.
        lazy: Candidate construction at a node (DESIGN 5.7): ``off`` builds every box's candidates;
            ``bounds`` builds boxes in order of a lower bound of their cost and stops once the cheapest known
            candidate beats every remaining bound (the same plans as ``off``); ``learned`` builds the boxes a
            scorer ranks first, ``learned_top_k`` of them, then widens (needs a scorer).
        learned_top_k: Boxes built in the first wave of ``lazy: learned`` (each further wave doubles them).
        collision: Swept-check settings of pushes.
        graph: PT-graph settings.
        prerelocations: Prerelocation search settings.
        blockers: Blocking-box relocation settings.
        transit: Transit (robot without a box) planner settings.
    """

    name: str
    search: SearchMode = "dfs"
    prerelocation: PrerelocationMode = "seeded"
    motion: MotionModel = "pt_graph"
    time_limit_s: float = 120.0
    restart_backtracks: int = 16
    lazy: LazyMode = "off"
    learned_top_k: int = 1
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    prerelocations: PrerelocationConfig = field(default_factory=PrerelocationConfig)
    blockers: BlockerConfig = field(default_factory=BlockerConfig)
    transit: TransitConfig = field(default_factory=TransitConfig)

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0.0:
            raise ConfigError(f"planner {self.name!r}: time_limit_s must be > 0, got {self.time_limit_s!r}")
        if self.restart_backtracks < 0:
            raise ConfigError(
                f"planner {self.name!r}: restart_backtracks must be >= 0, got {self.restart_backtracks!r}"
            )
        if self.lazy not in ("off", "bounds", "learned"):
            raise ConfigError(f"planner {self.name!r}: lazy must be off, bounds or learned, got {self.lazy!r}")
        if self.learned_top_k < 1:
            raise ConfigError(f"planner {self.name!r}: learned_top_k must be >= 1, got {self.learned_top_k!r}")
        if self.prerelocation not in PRERELOCATION_MODES:
            raise ConfigError(f"planner {self.name!r}: unknown prerelocation mode {self.prerelocation!r}")


def load_planner_config(name_or_path: str | Path, **overrides: object) -> PlannerConfig:
    """Load a planner configuration by name (``boss``, ``relopush``, ...) or from a YAML file.

    Raises:
        ConfigError: Unknown name (the message lists the shipped ones), malformed file, unknown key, wrong type.
    """
    return load_config(PlannerConfig, "planner", name_or_path, **overrides)


def planner_names() -> tuple[str, ...]:
    """Names of the shipped planner configurations."""
    return available_configs("planner")
