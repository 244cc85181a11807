"""Learned dead ends of the search: nogoods, and the smallest delivered prefix that explains a dead end (DESIGN 5.7).

A dead end of the depth-first search is a node where no box left has a candidate. Two facts keep a box from
moving there: delivered boxes never move again, and a box that is not delivered moves only when it is delivered or
pushed out of the way. So a dead end is explained by a *nogood*: some undelivered boxes at their poses, none of
which has a candidate in a world of only them and some delivered boxes. Every later state with those boxes at
those poses and those boxes delivered is a dead end too, since more boxes only take options away. This
generalises the search's rule for a box with no candidate even alone (DESIGN 5.7): delivered boxes are obstacles
as lasting as the walls. Like that rule, it does not wait for another box's relocation to push a stuck box
elsewhere by chance.

The search keeps the nogoods of a planning call in a :class:`NogoodStore` and looks a state up before building
it. The decision that last put one of a nogood's facts in place is where the search resumes
(conflict-directed backjumping): the choices made after it cannot undo the facts, so they are not tried.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from planner.world import WorldState


@dataclass(frozen=True)
class Nogood:
    """Facts that make every state holding them a dead end.

    Attributes:
        poses: Undelivered boxes and their poses (``pose.tobytes()``), none of which has a candidate.
        delivered: Boxes that are delivered.
    """

    poses: tuple[tuple[int, bytes], ...]
    delivered: frozenset[int]

    @property
    def boxes(self) -> frozenset[int]:
        """Every box the facts name."""
        return frozenset(b for b, _ in self.poses) | self.delivered

    def holds(self, state: WorldState) -> bool:
        """Whether every fact holds in ``state``."""
        flags = state.delivered
        return all(flags[b] for b in self.delivered) and all(
            not flags[b] and state.poses[b].tobytes() == pose for b, pose in self.poses
        )


class NogoodStore:
    """The nogoods learned in one planning call, indexed by the pose of their first box."""

    def __init__(self) -> None:
        """An empty store."""
        self._by_pose: dict[tuple[int, bytes], list[Nogood]] = {}
        self.n_learned = 0

    def add(self, nogood: Nogood) -> None:
        """Remember a nogood (one with no undelivered box is never stored: nothing can index it)."""
        if not nogood.poses:
            return
        self._by_pose.setdefault(nogood.poses[0], []).append(nogood)
        self.n_learned += 1

    def __iter__(self) -> Iterator[Nogood]:
        """The nogoods, grouped by their first box's pose."""
        return (n for group in self._by_pose.values() for n in group)

    def match(self, state: WorldState) -> Nogood | None:
        """A stored nogood that holds in ``state``, if any (the first learned)."""
        for b in state.undelivered:
            for nogood in self._by_pose.get((b, state.poses[b].tobytes()), ()):
                if nogood.holds(state):
                    return nogood
        return None


def smallest_prefix(n: int, stuck: Callable[[int], bool]) -> int:
    """The smallest ``j`` in ``0..n`` with ``stuck(j)``, assuming ``stuck(n)`` and that ``stuck`` is monotone.

    Used with ``stuck(j)``: the stuck boxes still have no candidate when only the first ``j`` boxes delivered on
    the path are there. More delivered boxes only take options away, so ``stuck`` is monotone in ``j`` (up to
    the heuristics of the prerelocation search; the answer is always one at which ``stuck`` was seen to hold, or
    ``n``). ``1 + log2(n)`` calls.
    """
    if n == 0 or stuck(0):
        return 0
    lo, hi = 0, n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stuck(mid):
            hi = mid
        else:
            lo = mid
    return hi


def establishing_depth(boxes: Sequence[int], moved_at: Callable[[int], int]) -> int:
    """The depth of the latest decision that put one of the facts about ``boxes`` in place (-1: none did)."""
    return max((moved_at(b) for b in boxes), default=-1)
