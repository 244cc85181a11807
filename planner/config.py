"""Planner configurations: the fields every planner has, and the typed settings of the PT-graph planners.

Each planner is one YAML file ``configs/planner/<name>.yaml`` loaded by :func:`planner.registry.load_planner_config`
into the configuration class of its ``algorithm:`` (docs/design.md 5.8): :class:`PtGraphConfig` here for
ReloPush-BOSS and the ReloPush ablations (``algorithm: pt-graph``), :class:`planner.plrs.config.PlrsPushConfig` for
plRS-Push and :class:`planner.mp_only.MPOnlyConfig` for the MP-only baseline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from planner.blocking import BlockerConfig
from planner.motion.collision import CollisionConfig
from planner.motion.transit import TransitConfig
from planner.prerelocation import PrerelocationConfig
from planner.pt_graph import GraphConfig
from relopush_env.config import check_choice, check_range
from relopush_env.errors import ConfigError

SearchMode = Literal["dfs", "greedy"]
LazyMode = Literal["off", "bounds", "learned"]


@dataclass(frozen=True)
class PlannerConfig:
    """What every planner configuration has; each algorithm derives its own typed configuration from it.

    Attributes:
        name: Planner name written into plans and results.
        algorithm: The algorithm that runs the planner (``pt-graph``, ``plrs``, ``mp-only``, or the module path of
            an algorithm of your own; :mod:`planner.registry`). Each configuration class defaults it to its own.
        time_limit_s: Planning time budget, seconds (120 in the published experiments).
    """

    name: str
    algorithm: str = ""
    time_limit_s: float = 120.0

    def __post_init__(self) -> None:
        check_range(f"planner {self.name!r}", "time_limit_s", self.time_limit_s, 0.0, open_low=True)

    def _check_algorithm(self, expected: str) -> None:
        """Refuse a configuration of this class that names another algorithm (the registry builds by the name)."""
        if self.algorithm != expected:
            raise ConfigError(f"planner {self.name!r}: algorithm must be {expected!r} for its settings, got "
                              f"{self.algorithm!r}")  # fmt: skip


@dataclass(frozen=True)
class PtGraphConfig(PlannerConfig):
    """The PT-graph planners (``algorithm: pt-graph``): ReloPush-BOSS, ReloPush and their ablations.

    Attributes:
        search: ``dfs`` (cost-ordered depth-first search with backtracking) or ``greedy`` (first feasible
            candidate at each depth, no backtracking).
        restart_backtracks: Backtracks a DFS pass may spend before it restarts with the box most often found
            unreachable promoted (doubled at every restart; 0: one plain DFS pass). See ``planner.search.Search``.
        lazy: Candidate construction at a node (DESIGN 5.7): ``off`` builds every box's candidates;
            ``bounds`` builds boxes in order of a lower bound of their cost and stops once the cheapest known
            candidate beats every remaining bound (the same plans as ``off``); ``learned`` builds the boxes a
            scorer ranks first, ``learned_top_k`` of them, then widens (needs a scorer).
        learned_top_k: Boxes built in the first wave of ``lazy: learned`` (each further wave doubles them).
        goal_conflict_m: Metres added to the cost of every candidate of a box per other box still to deliver
            whose cheapest delivery alone sweeps over this box's goal (0: off; cost-ordered modes only, DESIGN
            5.7): a goal that lies across the others' ways is filled after them.
        goal_conflict_min_boxes: The charge applies in rooms of at least this many boxes (0: every room). In
            sparser rooms the cost order seldom dead-ends and the charge only trades pushing length for an order
            it does not need (BENCHMARKS.md, "goal conflicts").
        backjump: At a dead end, learn a nogood (the stuck boxes at their poses and the fewest boxes delivered
            first that keep them stuck, :mod:`planner.conflicts`), look every later state up in the learned ones,
            and resume at the decision that put the nogood's last fact in place instead of the one just before
            (conflict-directed backjumping; ``dfs`` only). ``false``: chronological backtracking.
        collision: Swept-check settings of pushes.
        graph: PT-graph settings.
        prerelocation: Prerelocation mode (``none``, ``straight``, ``optimized`` or ``seeded``, DESIGN 5.5) and
            search settings.
        blockers: Blocking-box relocation settings.
        transit: Transit (robot without a box) planner settings.
    """

    algorithm: str = "pt-graph"
    search: SearchMode = "dfs"
    restart_backtracks: int = 16
    lazy: LazyMode = "off"
    learned_top_k: int = 1
    goal_conflict_m: float = 0.0
    goal_conflict_min_boxes: int = 0
    backjump: bool = True
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    prerelocation: PrerelocationConfig = field(default_factory=PrerelocationConfig)
    blockers: BlockerConfig = field(default_factory=BlockerConfig)
    transit: TransitConfig = field(default_factory=TransitConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_algorithm("pt-graph")
        owner = f"planner {self.name!r}"
        check_choice(owner, "search", self.search, get_args(SearchMode))
        check_choice(owner, "lazy", self.lazy, get_args(LazyMode))
        check_range(owner, "restart_backtracks", self.restart_backtracks, 0, integer=True)
        check_range(owner, "learned_top_k", self.learned_top_k, 1, integer=True)
        check_range(owner, "goal_conflict_m", self.goal_conflict_m, 0.0)
        check_range(owner, "goal_conflict_min_boxes", self.goal_conflict_min_boxes, 0, integer=True)
        if self.goal_conflict_m > 0.0 and self.lazy == "learned":
            raise ConfigError(
                f"{owner}: goal_conflict_m = {self.goal_conflict_m} charges metres to costs, but lazy: learned "
                "orders by a scorer's scores; set goal_conflict_m: 0"
            )

    @property
    def needs_scorer(self) -> bool:
        """Whether the planner ranks boxes with a learned scorer (``lazy: learned``)."""
        return self.lazy == "learned"
