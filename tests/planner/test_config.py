"""Planner configurations: the shipped files load, and every bad value is refused in the one error format."""

import pytest

from planner.blocking import BlockerConfig
from planner.config import PlannerConfig, PtGraphConfig
from planner.motion.collision import CollisionConfig
from planner.motion.regrasp import RegraspConfig
from planner.motion.transit import TransitConfig
from planner.mp_only import MPOnlyConfig
from planner.plrs import PlrsPushConfig
from planner.prerelocation import PrerelocationConfig
from planner.pt_graph import GraphConfig
from planner.registry import load_planner_config, planner_names
from planner.validate import ValidationTolerances
from relopush_env.config import from_mapping
from relopush_env.errors import ConfigError

#: The configuration class of each shipped planner (its ``algorithm:``; DESIGN 5.8).
CLASSES = {"boss": PtGraphConfig, "boss-lazy": PtGraphConfig, "boss-learned": PtGraphConfig,
           "relopush": PtGraphConfig, "relopush-b": PtGraphConfig, "relopush-bo": PtGraphConfig,
           "mp-only": MPOnlyConfig, "plrs-push": PlrsPushConfig}  # fmt: skip
#: The prerelocation mode of each shipped PT-graph planner.
MODES = {"boss": "seeded", "boss-lazy": "seeded", "boss-learned": "seeded", "relopush": "straight",
         "relopush-b": "straight", "relopush-bo": "optimized"}  # fmt: skip


def test_every_shipped_planner_is_listed_here():
    assert set(planner_names()) == set(CLASSES)


@pytest.mark.parametrize("name", planner_names())
def test_shipped_planners_load_into_their_algorithms_class(name):
    cfg = load_planner_config(name)
    assert type(cfg) is CLASSES[name]
    assert cfg.name == name


@pytest.mark.parametrize("name", sorted(MODES))
def test_shipped_planners_carry_their_prerelocation_mode(name):
    cfg = load_planner_config(name)
    assert cfg.prerelocation.mode == MODES[name]
    # Only the mode is set in the files: every other prerelocation setting is the default.
    assert cfg.prerelocation == PrerelocationConfig(mode=MODES[name])


def test_the_mode_lives_in_the_prerelocation_settings():
    cfg = from_mapping(PtGraphConfig, {"name": "x", "prerelocation": {"mode": "straight", "n_keep": 3}})
    assert (cfg.prerelocation.mode, cfg.prerelocation.n_keep) == ("straight", 3)
    with pytest.raises(ConfigError, match=r"key 'prerelocation': expected PrerelocationConfig, got str 'seeded'"):
        from_mapping(PtGraphConfig, {"name": "x", "prerelocation": "seeded"})
    with pytest.raises(ConfigError, match="unknown key 'prerelocations' for PtGraphConfig"):
        from_mapping(PtGraphConfig, {"name": "x", "prerelocations": {}})
    # The settings of one algorithm are unknown keys of another's.
    with pytest.raises(ConfigError, match="unknown key 'prerelocation' for MPOnlyConfig"):
        from_mapping(MPOnlyConfig, {"name": "x", "prerelocation": {"mode": "none"}})


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: GraphConfig(max_blockers=-1), "graph: max_blockers must be an integer >= 0, got -1"),
        (lambda: GraphConfig(candidates_per_box=0), "graph: candidates_per_box must be an integer >= 1, got 0"),
        (lambda: GraphConfig(approach_room=-0.1), "graph: approach_room must be a number >= 0, got -0.1"),
        (lambda: BlockerConfig(step=0.0), "blocker: step must be a number > 0, got 0.0"),
        (lambda: BlockerConfig(step=2.0), "blocker: step must be <= max_distance (1.5), got 2.0"),
        (lambda: BlockerConfig(min_clear_distance=2.0), "blocker: min_clear_distance must be <= max_distance"),
        (lambda: BlockerConfig(keep_out_clearance=float("nan")), "blocker: keep_out_clearance must be a number >= 0"),
        (
            lambda: PrerelocationConfig(mode="sideways"),  # type: ignore[arg-type]
            "prerelocation: mode must be one of none, straight, optimized, seeded, got 'sideways'",
        ),
        (lambda: PrerelocationConfig(grid_step=0.0), "prerelocation: grid_step must be a number > 0, got 0.0"),
        (lambda: PrerelocationConfig(n_keep=0), "prerelocation: n_keep must be an integer >= 1, got 0"),
        (lambda: PrerelocationConfig(max_iter=1.5), "prerelocation: max_iter must be an integer >= 1, got 1.5"),
        (lambda: PrerelocationConfig(n_refine=-1), "prerelocation: n_refine must be an integer >= 0, got -1"),
        (lambda: PrerelocationConfig(margin=-0.1), "prerelocation: margin must be a number >= 0, got -0.1"),
        (
            lambda: PrerelocationConfig(reapproach="maybe"),  # type: ignore[arg-type]
            "prerelocation: reapproach must be one of library, search, both, none, got 'maybe'",
        ),
        (
            lambda: PrerelocationConfig(leg_test="short"),  # type: ignore[arg-type]
            "prerelocation: leg_test must be one of long_path, csc, got 'short'",
        ),
        (lambda: PlannerConfig("p", time_limit_s=0.0), "planner 'p': time_limit_s must be a number > 0, got 0.0"),
        (
            lambda: PtGraphConfig("p", restart_backtracks=-1),
            "planner 'p': restart_backtracks must be an integer >= 0, got -1",
        ),
        (
            lambda: PtGraphConfig("p", search="plrs"),  # type: ignore[arg-type]
            "planner 'p': search must be one of dfs, greedy, got 'plrs'",
        ),
        (
            lambda: PtGraphConfig("p", algorithm="mp-only"),
            "planner 'p': algorithm must be 'pt-graph' for its settings, got 'mp-only'",
        ),
        (
            lambda: PtGraphConfig("p", goal_conflict_m=-1.0),
            "planner 'p': goal_conflict_m must be a number >= 0, got -1.0",
        ),
        (
            lambda: PtGraphConfig("p", goal_conflict_min_boxes=-1),
            "planner 'p': goal_conflict_min_boxes must be an integer >= 0, got -1",
        ),
        (
            lambda: PtGraphConfig("p", lazy="learned", goal_conflict_m=2.0),
            "planner 'p': goal_conflict_m = 2.0 charges metres to costs, but lazy: learned orders by a scorer's",
        ),
        (lambda: MPOnlyConfig("p", time_limit_s=-1.0), "planner 'p': time_limit_s must be a number > 0, got -1.0"),
        (lambda: CollisionConfig(sample_step=0.1), "collision: sample_step must be a number in (0, 0.05], got 0.1"),
        (lambda: CollisionConfig(chunk=0), "collision: chunk must be an integer >= 1, got 0"),
        (lambda: TransitConfig(sample_step=0.06), "transit: sample_step must be a number in (0, 0.05], got 0.06"),
        (lambda: TransitConfig(heuristic_weight=0.5), "transit: heuristic_weight must be a number >= 1, got 0.5"),
        (lambda: TransitConfig(steering_samples=4), "transit: steering_samples must be odd, got 4"),
        (lambda: TransitConfig(reverse=1), "transit: reverse must be true or false, got 1"),  # type: ignore[arg-type]
        (
            lambda: TransitConfig(approach_lengths=(0.1, 0.0)),
            "transit: approach_lengths[1] must be a number > 0, got 0.0",
        ),
        (lambda: TransitConfig(primitive_length=0.1), "transit: primitive_length must exceed the cell diagonal"),
        (lambda: RegraspConfig(radii=(0.5, -1.0)), "regrasp: radii[1] must be a number > 0, got -1.0"),
        (lambda: RegraspConfig(radii=()), "regrasp: radii must be a non-empty list of distances"),
        (lambda: RegraspConfig(n_compact=-1), "regrasp: n_compact must be an integer >= 0, got -1"),
        (lambda: RegraspConfig(sample_step=0.06), "regrasp: sample_step must be a number in (0, 0.05], got 0.06"),
        (lambda: ValidationTolerances(goal_m=-1e-3), "validation tolerances: goal_m must be a number >= 0, got -0.001"),
        (
            lambda: ValidationTolerances(radius_rel=1.0),
            "validation tolerances: radius_rel must be a number in [0, 1), got 1.0",
        ),
        (
            lambda: ValidationTolerances(max_spacing_m=0.0),
            "validation tolerances: max_spacing_m must be a number > 0, got 0.0",
        ),
    ],
)
def test_bad_values_are_refused_naming_owner_field_range_and_value(build, message):
    with pytest.raises(ConfigError) as info:
        build()
    assert str(info.value).startswith(message), str(info.value)


def test_lazy_planners_differ_from_boss_only_in_their_laziness():
    from dataclasses import replace

    boss = load_planner_config("boss")
    assert boss.lazy == "bounds"
    assert boss.goal_conflict_m > 0.0
    assert replace(load_planner_config("boss-lazy"), name="boss") == boss
    # A scorer's order has no goal-conflict charge (metres are not scores).
    learned = load_planner_config("boss-learned")
    assert learned.goal_conflict_m == 0.0
    charge = {"goal_conflict_m": boss.goal_conflict_m, "goal_conflict_min_boxes": boss.goal_conflict_min_boxes}
    assert replace(learned, name="boss", lazy="bounds", **charge) == boss
