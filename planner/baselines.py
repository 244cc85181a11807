"""Planners by name (DESIGN 5.8): ReloPush-BOSS, its ablations and two baselines, sharing one code base.

| name | search | prerelocation | notes |
|---|---|---|---|
| ``relopush`` | greedy, first feasible candidate, no backtracking | straight | ReloPush (ICRA 2025) |
| ``relopush-b`` | DFS with backtracking | straight | ablation |
| ``relopush-bo`` | DFS | optimized, uninformed start | ablation |
| ``boss`` | DFS | seeded | ReloPush-BOSS (RA-L 2026), the default |
| ``mp-only`` | greedy | none | every push planned by hybrid A* at ``r_push``, forward only; no graph |
| ``plrs-push`` | plrs | none | plRS (Krontiris and Bekris, RSS 2015): box orders, blockers to buffers |

Each is a configuration file ``configs/planner/<name>.yaml`` (:mod:`planner.config`); :func:`plan` runs one.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from planner.config import PlannerConfig, load_planner_config
from planner.plans import Plan
from planner.scoring import CandidateScorer
from planner.search import Search, TraceCallback
from relopush_env.errors import ConfigError
from relopush_env.scenario import Scenario


def resolve_planner(planner: str | Path | PlannerConfig, time_limit_s: float | None = None) -> PlannerConfig:
    """A planner configuration from a name (``boss``), a YAML file, or a configuration, with an optional budget.

    Raises:
        ConfigError: Unknown name or bad file; a non-positive time limit.
    """
    config = planner if isinstance(planner, PlannerConfig) else load_planner_config(planner)
    if time_limit_s is not None:
        if not time_limit_s > 0.0:
            raise ConfigError(f"time limit must be > 0 s, got {time_limit_s!r}")
        config = replace(config, time_limit_s=float(time_limit_s))
    return config


def plan(
    scenario: Scenario,
    planner: str | Path | PlannerConfig = "boss",
    time_limit_s: float | None = None,
    scorer: CandidateScorer | None = None,
    trace: TraceCallback | None = None,
) -> Plan:
    """Plan a scenario with a named planner.

    Args:
        scenario: The instance.
        planner: A planner name of DESIGN 5.8, a YAML file, or a :class:`PlannerConfig`.
        time_limit_s: Overrides the configuration's budget, seconds.
        scorer: Orders the boxes and candidates of each search node (learned scorers; DESIGN 6b); PT-graph
            planners only, and required by ``lazy: learned`` planners such as ``boss-learned``.
        trace: Receives a record of every expanded search node when planning ends (PT-graph planners only).

    Returns:
        The plan; a failed plan carries the reason (infeasible, time limit, invalid scenario). Never raises for
        an instance that cannot be solved.
    """
    config = resolve_planner(planner, time_limit_s)
    if config.motion != "pt_graph" and (scorer is not None or trace is not None):
        raise ConfigError(f"planner {config.name!r} has no candidates to score or trace (motion: {config.motion})")
    if config.motion == "hybrid_astar":
        from planner.mp_only import plan_mp_only

        return plan_mp_only(scenario, config)
    if config.search == "plrs":
        from planner.plrs.search import plan_plrs

        return plan_plrs(scenario, config)
    return Search.create(scenario, config, scorer, trace).run()
