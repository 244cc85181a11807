import numpy as np

from planner.conflicts import Nogood, NogoodStore, establishing_depth, smallest_prefix
from planner.world import WorldState


def _state(poses, delivered):
    return WorldState(np.array(poses, dtype=float), tuple(delivered), np.zeros(3))


def test_smallest_prefix_is_the_first_stuck_one_with_few_calls():
    for n in range(0, 20):
        for first in range(0, n + 1):
            calls = []

            def stuck(j, first=first, calls=calls):
                calls.append(j)
                return j >= first

            assert smallest_prefix(n, stuck) == first
            assert len(calls) <= 1 + max(1, n).bit_length()
            assert n not in calls or first == n  # stuck(n) is known, never asked unless it is the answer


def test_a_nogood_holds_where_its_boxes_are_in_place_and_its_deliveries_made():
    poses = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    state = _state(poses, [False, False, True])
    nogood = Nogood(((0, state.poses[0].tobytes()),), frozenset({2}))
    assert nogood.holds(state)
    assert nogood.boxes == {0, 2}
    moved = state.moved(0, [0.1, 0.0, 0.0], state.robot)
    assert not nogood.holds(moved)
    assert not nogood.holds(_state(poses, [False, False, False]))  # box 2 not delivered
    assert not nogood.holds(_state(poses, [True, False, True]))  # box 0 delivered: no longer stuck


def test_the_store_finds_a_nogood_that_holds_and_only_such():
    poses = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    state = _state(poses, [False, False, True])
    store = NogoodStore()
    assert store.match(state) is None
    far = Nogood(((1, np.array([5.0, 0.0, 0.0]).tobytes()),), frozenset())
    here = Nogood(((1, state.poses[1].tobytes()), (0, state.poses[0].tobytes())), frozenset({2}))
    store.add(far)
    store.add(here)
    store.add(Nogood((), frozenset({2})))  # nothing to index it by: not kept
    assert store.n_learned == 2
    assert list(store) == [far, here]
    assert store.match(state) is here
    assert store.match(state.moved(0, [0.0, 0.5, 0.0], state.robot)) is None


def test_the_establishing_depth_is_the_latest_decision_that_moved_a_named_box():
    moved_at = {0: -1, 1: 3, 2: 1}.__getitem__
    assert establishing_depth([0, 2], moved_at) == 1
    assert establishing_depth([0, 1, 2], moved_at) == 3
    assert establishing_depth([0], moved_at) == -1
    assert establishing_depth([], moved_at) == -1
