import numpy as np
import pytest
from helpers import data_scenario

from planner.blocking import (
    BlockerConfig,
    chain_partners,
    clear_estimate,
    find_relocations,
    push_footprints,
    straight_pushes,
)
from planner.motion.collision import CollisionConfig
from planner.pushing import PushChecker, batch_of
from planner.world import Problem
from relopush_env.config import ConfigError
from relopush_env.geometry import rect_corners, rects_overlap


@pytest.fixture
def world():
    problem = Problem.from_scenario(data_scenario("blocker"))
    return problem, problem.initial_state(), PushChecker(problem, CollisionConfig())


def test_straight_pushes_are_straight(world):
    problem, state, _ = world
    batch = straight_pushes(problem, state, 1, [0.2, 0.5])
    assert len(batch) == 8
    assert np.allclose(batch.params[:, [0, 2]], 0.0)
    assert np.allclose(batch.lengths, np.tile([0.2, 0.5], 4))
    moved = np.hypot(*(batch.box_end[:, :2] - state.poses[1, :2]).T)
    assert np.allclose(moved, batch.lengths)


def _corridor():
    # Keep out: a's straight corridor to its goal (box-sized rectangles every 5 cm).
    xs = np.arange(1.0, 3.0, 0.05)
    return rect_corners(np.column_stack([xs, np.full_like(xs, 2.6), np.zeros_like(xs)]), 0.6, 0.3)


def test_relocation_clears_the_keep_out_zone(world):
    problem, state, checker = world
    cfg = BlockerConfig(per_side=1)
    zone = _corridor()
    found = find_relocations(problem, state, 1, zone, checker, cfg)
    assert found
    assert [p.length for p in found] == sorted(p.length for p in found)
    assert len({p.side for p in found}) == len(found)
    push = found[0]
    end = rect_corners(push.box_end, 0.15, 0.15)
    assert not rects_overlap(end[None], zone, cfg.keep_out_clearance).any()
    # Nothing shorter on the tried distances works: one step less along the same side is still in the zone.
    shorter = straight_pushes(problem, state, 1, [push.length - cfg.step])
    ends = rect_corners(shorter.box_end, 0.15, 0.15)
    assert rects_overlap(ends[:, None], zone[None], cfg.keep_out_clearance).any(axis=1)[push.side]


def test_farther_relocations_of_each_side_come_after_the_shortest_of_every_side(world):
    problem, state, checker = world
    zone = _corridor()
    one = find_relocations(problem, state, 1, zone, checker, BlockerConfig(per_side=1))
    three = find_relocations(problem, state, 1, zone, checker, BlockerConfig(per_side=3))
    assert [(p.side, p.length) for p in three[: len(one)]] == [(p.side, p.length) for p in one]
    assert len(three) == 3 * len(one)
    for k in {p.side for p in one}:
        lengths = [p.length for p in three if p.side == k]
        assert lengths == sorted(lengths)
        assert len(set(lengths)) == 3


def test_no_relocation_when_the_zone_covers_everything(world):
    problem, state, checker = world
    everywhere = rect_corners(np.array([2.0, 2.6, 0.0]), 8.0, 10.4)
    assert find_relocations(problem, state, 1, everywhere[None], checker, BlockerConfig()) == []
    # Sides the robot cannot approach are never proposed.
    none = np.zeros(4, dtype=bool)
    assert find_relocations(problem, state, 1, np.zeros((0, 4, 2)), checker, BlockerConfig(), none) == []


def test_clear_estimate(world):
    problem, state, checker = world
    assert clear_estimate(problem, state, 1, checker, BlockerConfig()) == pytest.approx(0.35)
    with pytest.raises(ConfigError, match="step"):
        BlockerConfig(step=0.0)


@pytest.fixture
def hemmed_in():
    # b sits in a band it must leave sideways; c stands on its upper side (its push up and the robot's spot for
    # a push down), e below it where the robot would stand to push it up.
    problem = Problem.from_scenario(data_scenario("blocker_chain"))
    band = rect_corners(np.array([2.0, 2.6, 0.0]), 4.0, 0.6)[None]
    return problem, problem.initial_state(), PushChecker(problem, CollisionConfig()), band


def _sides(problem, state):
    return lambda box, ignored: state.approachable(problem, box, 0.4, CollisionConfig().robot_clearance, ignored)


def test_a_hemmed_in_blocker_is_freed_by_the_box_in_its_way(hemmed_in):
    problem, state, checker, band = hemmed_in
    cfg = BlockerConfig(chain=3)
    own = find_relocations(problem, state, 1, band, checker, cfg, _sides(problem, state)(1, ()))
    assert own == []
    partners = chain_partners(problem, state, 1, band, checker, cfg, [2, 3], _sides(problem, state))
    # Moving e alone does not help: c still stands on both ways out. Every relocation found passes through c's
    # place or starts from a side c keeps the robot from.
    assert [other for other, _ in partners] == [2]
    relocs = partners[0][1]
    assert relocs
    batch = batch_of(relocs)
    ignore = np.zeros((len(batch), problem.n), dtype=bool)
    ignore[:, 1] = True
    hits = checker.check(batch, state.poses, ignore).hits
    with_c = hits[:, 2] | ~state.approachable(problem, 1, 0.4, CollisionConfig().robot_clearance)[batch.side]
    assert with_c.all()
    ends = rect_corners(batch.box_end, *problem.sizes[1])
    assert not rects_overlap(ends[:, None], band[None], cfg.keep_out_clearance).any()
    # Only the nearest ``chain`` boxes are tried (c is the nearest; 0 tries none).
    nearest = chain_partners(problem, state, 1, band, checker, BlockerConfig(chain=1), [3, 2], _sides(problem, state))
    assert [other for other, _ in nearest] == [2]
    assert (
        chain_partners(problem, state, 1, band, checker, BlockerConfig(chain=0), [2, 3], _sides(problem, state)) == []
    )
    with pytest.raises(ConfigError, match="chain"):
        BlockerConfig(chain=-1)


def test_push_footprints_reach_behind_the_push(world):
    problem, state, checker = world
    push = find_relocations(problem, state, 1, np.zeros((0, 4, 2)), checker, BlockerConfig(per_side=1))[0]
    step = 0.05
    along = push_footprints(problem, push, 0.0, step)
    room = 0.3
    behind = push_footprints(problem, push, room, step)
    assert np.array_equal(behind[: len(along)], along)
    extra = behind[len(along) :]
    assert len(extra) == round(room / step) + 1
    centres = extra.mean(axis=1)
    heading = push.robot_start[2]
    back = push.robot_start[:2] - room * np.array([np.cos(heading), np.sin(heading)])
    start = problem.spec.footprint.corners(push.robot_start[None])[0].mean(axis=0)
    assert np.allclose(centres[0], start)
    assert np.allclose(centres[-1] - centres[0], back - push.robot_start[:2])
