"""ReloPush-BOSS and its baselines: plan a scenario, check the plan.

Two layers (docs/design.md, section 4):

* :mod:`planner.motion`: motion of the robot alone or with one box attached (Dubins and Reeds-Shepp cores,
  swept collision checks, transit planning, regrasp manoeuvres, push poses); it knows nothing of rearrangement;
* the rearrangement layer: the world states of a search (:mod:`planner.world`), pushes and their checks
  (:mod:`planner.pushing`), the PT-graph (:mod:`planner.pt_graph`), prerelocations
  (:mod:`planner.prerelocation`), blocking boxes (:mod:`planner.blocking`), the search (:mod:`planner.search`),
  the MP-only baseline (:mod:`planner.mp_only`) and plRS-Push (:mod:`planner.plrs`);

and the contract every planner shares: plans (:mod:`planner.plans`), the independent validator
(:mod:`planner.validate`), the planner registry (:mod:`planner.registry`: the ``Planner`` protocol, the time
``Budget``, planners by name) and the configurations (:mod:`planner.config`).

Example::

    from planner import plan, validate_plan
    from relopush_env.scenario import load_scenario

    sc = load_scenario("boss-8#0")
    result = plan(sc, "boss")
    print(result.success, validate_plan(sc, result).summary())
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner.plans import Plan, PushStep, TransitStep, load_plan, save_plan
    from planner.registry import Budget, Planner, make_planner, plan, resolve_planner
    from planner.validate import validate_plan

__all__ = [
    "Budget", "Plan", "Planner", "PushStep", "TransitStep", "load_plan", "make_planner", "plan", "resolve_planner",
    "save_plan", "validate_plan",
]  # fmt: skip

# Resolved on first use, so that importing a motion-layer module (or the validator) does not load the search.
_EXPORTS = {
    "Budget": "planner.registry",
    "Planner": "planner.registry",
    "make_planner": "planner.registry",
    "plan": "planner.registry",
    "resolve_planner": "planner.registry",
    "Plan": "planner.plans",
    "PushStep": "planner.plans",
    "TransitStep": "planner.plans",
    "load_plan": "planner.plans",
    "save_plan": "planner.plans",
    "validate_plan": "planner.validate",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module), name)
