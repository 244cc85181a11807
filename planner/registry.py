"""Planners by name: the :class:`Planner` protocol, the :class:`Budget` every planner keeps, and the registry.

A planner is configured by one YAML file ``configs/planner/<name>.yaml`` whose ``algorithm:`` field names the
algorithm that runs it; the rest of the file is that algorithm's own typed configuration (a frozen dataclass
derived from :class:`PlannerConfig`). Each algorithm is one module that defines ``ALGORITHM``, an
:class:`Algorithm`: its configuration class and a factory that turns a configuration into a :class:`Planner`.
docs/design.md section 5.8 lists the shipped planners and shows how to add one.

* ``algorithm: pt-graph`` (:mod:`planner.search`): ReloPush-BOSS and the ReloPush ablations;
* ``algorithm: plrs`` (:mod:`planner.plrs.search`): plRS-Push, the literature baseline;
* ``algorithm: mp-only`` (:mod:`planner.mp_only`): the MP-only baseline;
* any other value is a module path (``mypackage.my_planner``) whose module defines ``ALGORITHM``: a planner of
  your own is that module plus a YAML file, nothing else to edit.

Every planning call shares one skeleton (:class:`PlanningCall`): refuse a scenario that violates the model, search
within the :class:`Budget` (whose :meth:`Budget.check` raises the one :class:`BudgetExceededError` of every
planner, inside every long loop and build), and turn the steps or the failure into a :class:`~planner.plans.Plan`.
"""

from __future__ import annotations

import importlib
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from planner.config import PlannerConfig
from planner.plans import FailureKind, Plan, Step, failed_plan, path_metrics, refusal
from relopush_env.config import available_configs, check_range, from_mapping, read_yaml_mapping, resolve_config
from relopush_env.errors import ConfigError
from relopush_env.scenario import Scenario

#: The shipped algorithms: an ``algorithm:`` value -> the module whose ``ALGORITHM`` it is.
BUILTIN_ALGORITHMS = {"pt-graph": "planner.search", "plrs": "planner.plrs.search", "mp-only": "planner.mp_only"}


class BudgetExceededError(Exception):
    """A planning call spent its time budget (raised by :meth:`Budget.check`; the call returns a failed plan)."""


class Budget:
    """The time budget of one planning call: ``seconds`` of wall-clock time from its creation.

    :meth:`check` is the deadline callback handed to every long build and search (transit worlds, transit
    searches, PT-graph builds, prerelocation searches), so a budget holds inside them, not only between them.
    """

    def __init__(self, seconds: float) -> None:
        """Start a budget of ``seconds`` (> 0; ``math.inf`` for none) now.

        Raises:
            ConfigError: A budget that is not a positive number.
        """
        if seconds != math.inf:
            check_range("budget", "seconds", seconds, 0.0, open_low=True)
        self.seconds = float(seconds)
        self.started = time.perf_counter()
        self.deadline = self.started + self.seconds

    @classmethod
    def unlimited(cls) -> Budget:
        """A budget that never runs out."""
        return cls(math.inf)

    def elapsed(self) -> float:
        """Seconds since the budget started."""
        return time.perf_counter() - self.started

    def check(self) -> None:
        """Raise :class:`BudgetExceededError` once the budget is spent."""
        if time.perf_counter() > self.deadline:
            raise BudgetExceededError


class Planner(Protocol):
    """A configured planner: plans a scenario within a budget and returns a plan.

    It never raises for an instance it cannot solve or a budget it spends: the plan carries the reason.
    """

    @property
    def config(self) -> PlannerConfig:
        """The planner's configuration."""

    def plan(self, scenario: Scenario, budget: Budget) -> Plan:
        """Plan ``scenario`` within ``budget``."""


@dataclass(frozen=True)
class Algorithm:
    """A planning algorithm as the registry knows it.

    Attributes:
        name: Its ``algorithm:`` value.
        config: Its configuration class (a frozen dataclass derived from :class:`PlannerConfig`, whose
            ``algorithm`` default is ``name``).
        make: Builds a planner from a configuration and the options below.
        options: Keyword options ``make`` takes beyond the configuration (``scorer``, ``trace``).
        summary: One line on what it is, for listings.
    """

    name: str
    config: type[PlannerConfig]
    make: Callable[..., Planner]
    options: tuple[str, ...] = ()
    summary: str = ""


@dataclass(frozen=True)
class Failure:
    """Why a search found no plan: its one-line reason and its class (a dead end unless a search knows better)."""

    reason: str
    kind: FailureKind = "dead_end"


class PlanningCall(ABC):
    """The skeleton of one planning call, shared by every algorithm.

    Subclasses implement :meth:`search`, counting ``n_expanded`` and ``n_backtracks`` as they go and calling
    ``self.budget.check()`` inside their loops; :meth:`run` does the rest.
    """

    def __init__(self, scenario: Scenario, config: PlannerConfig, budget: Budget | None = None) -> None:
        """One call planning ``scenario`` with ``config`` within ``budget`` (default: the configuration's, from now)."""
        self.scenario = scenario
        self.config = config
        self.name = config.name
        self.budget = budget or Budget(config.time_limit_s)
        self.n_expanded = 0
        self.n_backtracks = 0

    @abstractmethod
    def search(self) -> Sequence[Step] | Failure:
        """The steps of a plan, or why there is none; may raise :class:`BudgetExceededError`."""

    def finish(self, plan: Plan) -> None:  # noqa: B027 -- an optional hook; most planners hand nothing over
        """Sees the plan before :meth:`run` returns it (the PT-graph search hands its trace over here)."""

    def run(self) -> Plan:
        """Refuse an invalid scenario, search within the budget, and return the plan."""
        refused = refusal(self.scenario, self.name)
        if refused is not None:
            return refused
        try:
            found = self.search()
        except BudgetExceededError:
            found = Failure(f"time limit of {self.budget.seconds:g} s reached", "time_limit")
        elapsed = self.budget.elapsed()
        if isinstance(found, Failure):
            result = failed_plan(self.scenario, self.name, found.reason, elapsed, self.n_backtracks, self.n_expanded,
                                 failure=found.kind)  # fmt: skip
        else:
            metrics = path_metrics(found, self.n_backtracks, self.n_expanded)
            result = Plan(self.scenario.name, self.name, True, None, elapsed, metrics, tuple(found))
        self.finish(result)
        return result


# --------------------------------------------------------------------------------------------------- registry


def find_algorithm(name: object, where: str = "algorithm") -> Algorithm:
    """The :class:`Algorithm` of an ``algorithm:`` value.

    Raises:
        ConfigError: Naming ``where`` and the value: not a string, no such module, or a module without an
            ``ALGORITHM`` of that name.
    """
    known = ", ".join(BUILTIN_ALGORITHMS)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: expected an algorithm name ({known}) or a module path, got {name!r}")
    module_name = BUILTIN_ALGORITHMS.get(name, name)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        hint = "" if "." in name else f" (shipped algorithms: {known}; or a module path)"
        raise ConfigError(f"{where}: unknown algorithm {name!r}{hint}: {exc}") from None
    algorithm = getattr(module, "ALGORITHM", None)
    if not isinstance(algorithm, Algorithm) or algorithm.name != name:
        raise ConfigError(f"{where}: module {module_name!r} defines no ALGORITHM named {name!r}")
    return algorithm


def planner_names() -> tuple[str, ...]:
    """Names of the shipped planners: the files ``configs/planner/<name>.yaml`` (the one list of them)."""
    return available_configs("planner")


def load_planner_config(name_or_path: str | Path, **overrides: Any) -> PlannerConfig:
    """Load a planner configuration by name (``boss``, ``relopush``, ...) or from a YAML file.

    The file's ``algorithm:`` picks the configuration class; every other key must be one of its fields.

    Raises:
        ConfigError: Unknown name (the message lists the shipped ones), malformed file, missing or unknown
            algorithm, unknown key, wrong type.
    """
    path = resolve_config("planner", name_or_path)
    data = read_yaml_mapping(path)
    data.update(overrides)
    if "algorithm" not in data:
        raise ConfigError(f"{path}: missing key 'algorithm' (one of {', '.join(BUILTIN_ALGORITHMS)}, or a module path)")
    algorithm = find_algorithm(data["algorithm"], f"{path}: key 'algorithm'")
    return from_mapping(algorithm.config, data, where=str(path))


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


def make_planner(planner: str | Path | PlannerConfig, time_limit_s: float | None = None, **options: Any) -> Planner:
    """A :class:`Planner` from a name, a YAML file or a configuration, with the algorithm's options.

    Options whose value is ``None`` are left out; any other option the algorithm does not take is an error.

    Raises:
        ConfigError: As :func:`resolve_planner`; an option the algorithm does not take (such as a scorer for a
            planner without candidates to score).
    """
    config = resolve_planner(planner, time_limit_s)
    algorithm = find_algorithm(config.algorithm, f"planner {config.name!r}: algorithm")
    given = {k: v for k, v in options.items() if v is not None}
    extra = sorted(set(given) - set(algorithm.options))
    if extra:
        raise ConfigError(
            f"planner {config.name!r} (algorithm: {algorithm.name}) takes no {' or '.join(extra)}"
            f" (it takes: {', '.join(algorithm.options) or 'no options'})"
        )
    return algorithm.make(config, **given)


def plan(
    scenario: Scenario,
    planner: str | Path | PlannerConfig = "boss",
    time_limit_s: float | None = None,
    **options: Any,
) -> Plan:
    """Plan a scenario with a named planner.

    Args:
        scenario: The instance.
        planner: A planner name (docs/design.md 5.8), a YAML file, or a configuration.
        time_limit_s: Overrides the configuration's budget, seconds.
        **options: The algorithm's options: for the PT-graph planners ``scorer`` (orders the boxes and
            candidates of each search node; required by ``lazy: learned`` planners such as ``boss-learned``)
            and ``trace`` (receives a record of every expanded search node when planning ends).

    Returns:
        The plan; a failed plan carries the reason (infeasible, time limit, invalid scenario). Never raises for
        an instance that cannot be solved.

    Raises:
        ConfigError: A bad planner name, file or option.
    """
    configured = make_planner(planner, time_limit_s, **options)
    return configured.plan(scenario, Budget(configured.config.time_limit_s))
