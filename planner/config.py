"""Planner configurations: one frozen dataclass, one YAML file per named planner (``configs/planner/*.yaml``).

The planners of DESIGN 5.8 share the code and differ by configuration: the search (DFS with backtracking, greedy,
or plRS's search over box orders with buffers), the prerelocation mode, and the motion model (PT-graph of Dubins
pushes, direct Dubins pushes for plRS-Push, or hybrid A* pushes for the MP-only baseline).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from planner.blocking import BlockerConfig
from planner.motion.collision import CollisionConfig
from planner.motion.transit import TransitConfig
from planner.plrs import PlrsConfig
from planner.prerelocation import PrerelocationConfig
from planner.pt_graph import GraphConfig
from relopush_env.config import available_configs, check_choice, check_range, load_config
from relopush_env.errors import ConfigError

SearchMode = Literal["dfs", "greedy", "plrs"]
LazyMode = Literal["off", "bounds", "learned"]
MotionModel = Literal["pt_graph", "hybrid_astar", "dubins"]


@dataclass(frozen=True)
class PlannerConfig:
    """Everything that defines a planner.

    Attributes:
        name: Planner name written into plans and results.
        search: ``dfs`` (cost-ordered depth-first search with backtracking), ``greedy`` (first feasible
            candidate at each depth, no backtracking) or ``plrs`` (plRS-Push: depth-first search over box orders,
            blocking boxes pushed to buffers; :mod:`planner.plrs`).
        motion: ``pt_graph`` (Dubins pushes over the PT-graph), ``hybrid_astar`` (MP-only: every push planned
            by hybrid A* at ``r_push``, forward only, no graph) or ``dubins`` (plRS-Push: one direct Dubins push
            per delivery, no graph); ``dubins`` goes with ``search: plrs`` and only with it.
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
        prerelocation: Prerelocation mode (``none``, ``straight``, ``optimized`` or ``seeded``, DESIGN 5.5) and
            search settings.
        blockers: Blocking-box relocation settings.
        transit: Transit (robot without a box) planner settings.
        plrs: plRS-Push settings (buffers, recursion limits; ``search: plrs`` only).
    """

    name: str
    search: SearchMode = "dfs"
    motion: MotionModel = "pt_graph"
    time_limit_s: float = 120.0
    restart_backtracks: int = 16
    lazy: LazyMode = "off"
    learned_top_k: int = 1
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    prerelocation: PrerelocationConfig = field(default_factory=PrerelocationConfig)
    blockers: BlockerConfig = field(default_factory=BlockerConfig)
    transit: TransitConfig = field(default_factory=TransitConfig)
    plrs: PlrsConfig = field(default_factory=PlrsConfig)

    def __post_init__(self) -> None:
        owner = f"planner {self.name!r}"
        check_choice(owner, "search", self.search, get_args(SearchMode))
        check_choice(owner, "motion", self.motion, get_args(MotionModel))
        check_choice(owner, "lazy", self.lazy, get_args(LazyMode))
        check_range(owner, "time_limit_s", self.time_limit_s, 0.0, open_low=True)
        check_range(owner, "restart_backtracks", self.restart_backtracks, 0, integer=True)
        check_range(owner, "learned_top_k", self.learned_top_k, 1, integer=True)
        if (self.search == "plrs") != (self.motion == "dubins"):
            raise ConfigError(
                f"{owner}: search 'plrs' goes with motion 'dubins' and only with it, got search {self.search!r}"
                f" and motion {self.motion!r}"
            )


def load_planner_config(name_or_path: str | Path, **overrides: object) -> PlannerConfig:
    """Load a planner configuration by name (``boss``, ``relopush``, ...) or from a YAML file.

    Raises:
        ConfigError: Unknown name (the message lists the shipped ones), malformed file, unknown key, wrong type.
    """
    return load_config(PlannerConfig, "planner", name_or_path, **overrides)


def planner_names() -> tuple[str, ...]:
    """Names of the shipped planners: the files ``configs/planner/<name>.yaml`` (the one list of them)."""
    return available_configs("planner")
