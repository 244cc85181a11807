"""The shared machinery of one planning call: the problem and the cached checks and planners built on it.

A PT-graph search (DESIGN 5.7) asks the same questions many times: the same swept pushes after a backtrack, the
same transits, the same prerelocations of a box that has not moved. :class:`PlanningContext` owns the caches that
answer them once per planning call: the push checker, the transit cache, the prerelocation planner and the
PT-graph builder (DESIGN 5.4-5.6). The search receives a context instead of building these itself, so that each
part can also be built and tested on its own (``PlanningContext.create(scenario, config).builder.build(state)``).
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.cache import CacheTable
from planner.config import PtGraphConfig
from planner.prerelocation import PrerelocationPlanner
from planner.pt_graph import PTGraphBuilder
from planner.pushing import PushChecker
from planner.transit_cache import TransitCache
from planner.world import Problem
from relopush_env.scenario import Scenario


@dataclass(frozen=True, eq=False)
class PlanningContext:
    """The problem of one planning call and its cached collaborators.

    Attributes:
        problem: The fixed data of the scenario.
        config: The planner configuration.
        checker: Swept checks of pushes (cached per push and world state).
        transits: Transit worlds and queries (cached per world state and query).
        prerelocations: Prerelocation search (DESIGN 5.5).
        builder: PT-graphs of world states and their candidates (DESIGN 5.4).
        lasting: The table given to :meth:`create` for the caches that may outlive the call (``None``: none).
    """

    problem: Problem
    config: PtGraphConfig
    checker: PushChecker
    transits: TransitCache
    prerelocations: PrerelocationPlanner
    builder: PTGraphBuilder
    lasting: CacheTable | None = None

    @classmethod
    def create(cls, scenario: Scenario, config: PtGraphConfig, cache: CacheTable | None = None) -> PlanningContext:
        """Collaborators for planning ``scenario`` with ``config``.

        Args:
            scenario: The scenario.
            config: The planner configuration.
            cache: Where the swept checks, clearing estimates, approachable sides and the search's solo worlds'
                answers go (tables named after this one). Their entries are pure functions of their keys (pushes,
                obstacle and box poses, one box's pose), so a table that outlives a planning call (an
                environment's, bounded in bytes) serves later contexts of the same scenario and configuration and
                changes none of their results. The transit and
                prerelocation caches are the context's own: their entries are keyed by every box pose (useless
                in another state) or depend on the states seen before. Default: fresh unbounded caches.
        """
        problem = Problem.from_scenario(scenario)
        checker = PushChecker(problem, config.collision, cache)
        transits = TransitCache(problem, config.transit)
        prerelocations = PrerelocationPlanner(problem, checker, transits, config.prerelocation)
        builder = PTGraphBuilder(problem, checker, prerelocations, config.graph, config.blockers, cache)
        return cls(problem, config, checker, transits, prerelocations, builder, cache)

    @property
    def scenario(self) -> Scenario:
        """The scenario being planned."""
        return self.problem.scenario
