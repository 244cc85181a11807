"""The precedence order of a node's candidates, against a brute-force reference of the old pending-list rules."""

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from planner.agenda import Agenda, box_bound_free, waves


@dataclass(frozen=True, eq=False)
class Cand:
    box: int
    cost: float


def _reference(per_box, promoted, conflicts_at):
    """The old search's order: sort by (cost, box), promoted first (stable), then a stable sort per conflict."""
    pending = sorted((c for cs in per_box.values() for c in cs), key=lambda c: (c.cost, c.box))
    rank = {b: i for i, b in enumerate(promoted)}
    pending = sorted(pending, key=lambda c: rank.get(c.box, len(rank)))
    out = []
    step = 0
    while pending:
        c = pending.pop(0)
        out.append(c)
        moved = conflicts_at.get(step)
        if moved:
            pending.sort(key=lambda x: x.box not in moved)
        step += 1
    return out


def _drain(agenda, conflicts_at):
    out = []
    step = 0
    while (c := agenda.pop()) is not None:
        out.append(c)
        agenda.move_to_front(conflicts_at.get(step, set()))
        step += 1
    return out


def _instance(rng, n):
    per_box = {}
    for b in range(n):
        k = int(rng.integers(0, 3))
        # Some ties in cost, across and within boxes.
        per_box[b] = sorted((Cand(b, float(rng.integers(1, 6))) for _ in range(k)), key=lambda c: c.cost)
    return per_box


@pytest.mark.parametrize("seed", range(40))
def test_full_and_bounded_agendas_give_the_old_order(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    per_box = _instance(rng, n)
    promoted = list(rng.permutation(n)[: int(rng.integers(0, 3))])
    conflicts_at = {int(s): set(rng.choice(n, size=int(rng.integers(1, n + 1)), replace=False).tolist())
                    for s in rng.integers(0, 6, size=3)}  # fmt: skip
    expected = _reference(per_box, promoted, conflicts_at)
    built = []

    def build(b):
        built.append(b)
        return per_box[b]

    full = _drain(Agenda(range(n), lambda b: per_box[b], promoted=promoted), conflicts_at)
    assert full == expected

    def bound(b):  # admissible: at most the box's cheapest cost
        return min((c.cost for c in per_box[b]), default=math.inf) - float(rng.random() > 0.5)

    lazy = _drain(Agenda(range(n), build, bound, promoted=promoted), conflicts_at)
    assert lazy == expected
    assert sorted(built) == sorted(set(built))  # each box built at most once


def test_bounds_build_only_what_can_come_first():
    per_box = {0: [Cand(0, 1.0)], 1: [Cand(1, 5.0)], 2: [Cand(2, 3.0)]}
    bounds = {0: 1.0, 1: 4.0, 2: 2.0}
    built = []
    agenda = Agenda(range(3), lambda b: built.append(b) or per_box[b], bounds.__getitem__)
    assert agenda.pop() is per_box[0][0]
    assert built == [0]  # box 2's bound (2.0) is above the known 1.0: not built
    assert agenda.pop() is per_box[2][0]
    assert built == [0, 2]
    assert agenda.pop() is per_box[1][0]
    assert agenda.pop() is None
    assert agenda.complete


def test_waves_double_the_boxes_built():
    assert waves([5, 3, 1, 0, 2, 4, 6, 7, 8], 1) == {5: 0, 3: 1, 1: 2, 0: 2, 2: 3, 4: 3, 6: 3, 7: 3, 8: 4}
    assert waves([2, 0, 1], 2) == {2: 0, 0: 0, 1: 1}


def test_learned_waves_build_the_next_wave_only_when_the_first_is_exhausted():
    per_box = {b: [Cand(b, 10.0 - b)] for b in range(4)}
    built = []
    groups = waves([3, 1, 0, 2], 1)
    agenda = Agenda(range(4), lambda b: built.append(b) or per_box[b], box_bound_free, None, groups)
    assert agenda.pop() is per_box[3][0]
    assert built == [3]
    assert agenda.pop() is per_box[1][0]
    assert built == [3, 1]
    rest = [agenda.pop(), agenda.pop()]
    assert rest == [per_box[2][0], per_box[0][0]]  # wave 2 holds boxes 0 and 2: by value (cost) within it
    assert sorted(built) == [0, 1, 2, 3]


def test_scores_replace_costs_and_ties_keep_box_order():
    per_box = {b: [Cand(b, float(b))] for b in range(3)}
    agenda = Agenda(range(3), lambda b: per_box[b], score=lambda cs: [-c.cost for c in cs])
    assert [agenda.pop().box for _ in range(3)] == [2, 1, 0]
    tied = Agenda(range(3), lambda b: per_box[b], score=lambda cs: [0.0 for _ in cs])
    assert [tied.pop().box for _ in range(3)] == [0, 1, 2]


def test_every_permutation_of_conflicts_keeps_all_candidates():
    per_box = {0: [Cand(0, 1.0), Cand(0, 2.0)], 1: [Cand(1, 1.5)], 2: []}
    for moved in itertools.permutations([{1}, {0}, {0, 1}]):
        agenda = Agenda(range(3), lambda b: per_box[b], lambda b: 0.0)
        got = _drain(agenda, dict(enumerate(moved)))
        assert sorted(id(c) for c in got) == sorted(id(c) for cs in per_box.values() for c in cs)
