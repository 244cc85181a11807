"""The order in which the search tries the candidates of one node, with candidates built lazily (DESIGN 5.7).

Every candidate of a node has a precedence key, compared lexicographically:

1. **conflict-directed moves**, newest first: each time a subtree below the node fails, the boxes it could not
   rearrange (a box shut out by the deliveries before it) move ahead of the others (one flag per failure, the
   latest failure the most significant, so that repeated moves compose like repeated stable sorts);
2. **restart promotions**: the boxes a restart promoted, in promotion order, ahead of the rest;
3. a **group** (the widening wave of the ``learned`` mode; 0 otherwise);
4. a **value**: the candidate's cost, or a scorer's score (lower first);
5. the box index, then the build order: a stable tie-break.

A box whose candidates are not built yet enters with a key bound: the same flags, promotion and group, and a value
no candidate of the box can beat (an admissible lower bound of its cost in ``bounds`` mode, minus infinity in
``learned`` mode). The agenda always hands out the item with the least key; a box is built when its bound comes
first. So in ``bounds`` mode candidates come out in exactly the order a full build would give them, while boxes
whose bound is above a candidate that works are never built; in ``learned`` mode the boxes of the first wave (the
scorer's best ``k``) are built first and the next wave only when every candidate of the first has failed (the
widening of PLOI), and every box is built before the node gives up. The agenda holds a handful of items; keys are
recomputed at each step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from planner.pt_graph import Candidate
from relopush_env.geometry import FloatArray

#: Builds the candidates of one box.
BuildBox = Callable[[int], Sequence[Candidate]]
#: Scores newly built candidates (lower first); ``None``: their costs.
ScoreCandidates = Callable[[Sequence[Candidate]], FloatArray]

Key = tuple[tuple[bool, ...], int, int, float, int, int]


@dataclass(frozen=True)
class _Built:
    candidate: Candidate
    value: float
    order: int


class Agenda:
    """The candidates of one search node, handed out in precedence order (see the module docstring).

    Args:
        boxes: The boxes still to deliver.
        build: Builds one box's candidates (called at most once per box).
        bound: Per box, a value no candidate of the box can beat (``None``: every box is built at once, in box
            order, as the search has always done).
        score: Scores candidates as they are built (``None``: their costs).
        group: Per box, its widening wave (absent: 0).
        promoted: Boxes promoted by restarts, in promotion order.
        on_build: Called with each box and its candidates once it is built (may raise to abandon the node).
    """

    def __init__(
        self,
        boxes: Sequence[int],
        build: BuildBox,
        bound: Callable[[int], float] | None = None,
        score: ScoreCandidates | None = None,
        group: Mapping[int, int] | None = None,
        promoted: Sequence[int] = (),
        on_build: Callable[[int, Sequence[Candidate]], None] | None = None,
    ) -> None:
        self._build = build
        self._on_build = on_build
        self._bound = bound
        self._score = score
        self._group = dict(group or {})
        self._promoted = {b: i for i, b in enumerate(promoted)}
        self._conflicts: list[frozenset[int]] = []
        self._pending: list[_Built] = []
        self._unbuilt: list[int] = list(boxes)
        #: Every candidate built at this node, in build order.
        self.built: list[Candidate] = []
        if bound is None:
            self.build_all()

    @property
    def complete(self) -> bool:
        """Whether every box has been built."""
        return not self._unbuilt

    def _flags(self, box: int) -> tuple[bool, ...]:
        return tuple(box not in moved for moved in reversed(self._conflicts))

    def _prefix(self, box: int) -> tuple[tuple[bool, ...], int, int]:
        return self._flags(box), self._promoted.get(box, len(self._promoted)), self._group.get(box, 0)

    def _key(self, item: _Built) -> Key:
        c = item.candidate
        return (*self._prefix(c.box), item.value, c.box, item.order)

    def _box_key(self, box: int) -> Key:
        assert self._bound is not None
        return (*self._prefix(box), self._bound(box), box, -1)

    def _add(self, candidates: Sequence[Candidate]) -> None:
        if not candidates:
            return
        values = [c.cost for c in candidates] if self._score is None else [float(v) for v in self._score(candidates)]
        for c, v in zip(candidates, values, strict=True):
            self._pending.append(_Built(c, v, len(self.built)))
            self.built.append(c)

    def build_box(self, box: int) -> None:
        """Build one box's candidates now (no-op if built)."""
        if box in self._unbuilt:
            self._unbuilt.remove(box)
            found = self._build(box)
            if self._on_build is not None:
                self._on_build(box, found)
            self._add(found)

    def build_all(self) -> None:
        """Build every box not built yet, in box order (their candidates scored together)."""
        found: list[Candidate] = []
        for box in sorted(self._unbuilt):
            cands = self._build(box)
            if self._on_build is not None:
                self._on_build(box, cands)
            found.extend(cands)
        self._unbuilt.clear()
        self._add(found)

    def add(self, candidates: Sequence[Candidate]) -> None:
        """Candidates found later for boxes already built (the thorough look of a node without any)."""
        self._add(candidates)

    def pop(self) -> Candidate | None:
        """The next candidate to try, building boxes as their bounds come first; ``None`` when none is left."""
        while True:
            best = min(self._pending, key=self._key, default=None)
            best_key = None if best is None else self._key(best)
            if self._unbuilt:
                box = min(self._unbuilt, key=self._box_key)
                if best_key is None or self._box_key(box) <= best_key:
                    self.build_box(box)
                    continue
            if best is None:
                return None
            self._pending.remove(best)
            return best.candidate

    def move_to_front(self, boxes: set[int]) -> None:
        """A subtree failed and could not rearrange ``boxes``: they go ahead of the others (conflict-directed)."""
        if boxes:
            self._conflicts.append(frozenset(boxes))


def waves(order: Sequence[int], first: int) -> dict[int, int]:
    """Widening waves of boxes ranked best first: the first ``first`` boxes, then as many again, then doubling.

    Wave ``w`` ends at rank ``first * 2**w``, so each wave doubles the boxes built so far.
    """
    out: dict[int, int] = {}
    end, wave = first, 0
    for rank, box in enumerate(order):
        while rank >= end:
            end *= 2
            wave += 1
        out[box] = wave
    return out


def box_bound_free(box: int) -> float:
    """The bound of a box in ``learned`` mode: below every candidate value, so the box's wave alone decides."""
    del box
    return -math.inf
