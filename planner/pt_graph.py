"""The push-traversability (PT) graph of one world state, and the rearrangement candidates it yields (DESIGN 5.4).

Vertices (per undelivered box ``i``): ``("s", j, k)`` is a box at box ``j``'s current pose pushed in direction
``theta_j + k pi/2``; ``("g", i, q)`` is box ``i`` at its goal, arriving with the robot heading
``goal_yaw_i + q pi/2``; ``("z", i, r)`` is the ``r``-th prerelocation pose found for box ``i``. Arriving at a
vertex and leaving it keep the robot heading, so a path through ``("s", j, k)`` is one continuous push of box
``i`` through ``j``'s place (which must be cleared first).

Edges (weight = pushing length, metres):

* ``("s", i, k) -> ("g", i, q)``: box ``i`` pushed to its goal, swept check with the other boxes in place;
* ``("s", i, k) -> ("s", j, q)`` and ``("s", j, k) -> ("g", i, q)``: box ``i`` pushed into ``j``'s place and on
  to its goal, checked without ``j``; the estimated cost of clearing ``j`` (DESIGN 5.6) is added;
* ``("s", i, k) -> ("z", i, r) -> ("g", i, q)``: a prerelocation (DESIGN 5.5), when the direct push fails or is
  not a long-path case.

An edge whose swept check hits at most ``max_blockers`` undelivered boxes (and no wall) is kept with those boxes as
blockers and their clearing estimates added; its candidate clears them first. Each box is one networkx
``DiGraph``; a multi-source Dijkstra from its start vertices (so a path never passes its own other start vertices)
to its goal vertices gives its rearrangement candidate and cost.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import networkx as nx
import numpy as np

from planner.blocking import BlockerConfig, clear_estimate
from planner.cache import CacheTable, unbounded_table
from planner.motion.dubins import IntArray
from planner.motion.push_pose import arrival_headings
from planner.prerelocation import Prerelocation, PrerelocationPlanner
from planner.pushing import Push, PushBatch, PushChecker, batch_of, concat_pushes, make_pushes
from planner.world import Problem, WorldState
from relopush_env.config import check_range
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray

Vertex = tuple[str, int, int]
CandidateKind = Literal["direct", "via", "prerelocation"]
LegRole = Literal["delivery", "prerelocation"]


@dataclass(frozen=True)
class GraphConfig:
    """PT-graph settings.

    Attributes:
        via_boxes: Add the edges through other boxes' places (box-to-box edges).
        max_blockers: Boxes an edge's swept check may hit and still be kept (they are cleared first).
        prerelocate_loops: Also look for prerelocations when the best direct push is free but not a long-path
            case (a loop); otherwise only when no direct push is free.
        candidates_per_box: Candidates listed per box (its shortest path, then its prerelocations), cheapest
            first.
        approach_room: A box's first push from a side needs the robot to fit this far straight behind that
            side's pre-push pose (``WorldState.approachable``), metres; sides without the room start no push.
    """

    via_boxes: bool = True
    max_blockers: int = 1
    prerelocate_loops: bool = True
    candidates_per_box: int = 2
    approach_room: float = 0.4

    def __post_init__(self) -> None:
        check_range("graph", "max_blockers", self.max_blockers, 0, integer=True)
        check_range("graph", "candidates_per_box", self.candidates_per_box, 1, integer=True)
        check_range("graph", "approach_room", self.approach_room, 0.0)


@dataclass(frozen=True, eq=False)
class Leg:
    """Pushes of the box being rearranged without letting go, one plan step.

    Attributes:
        pushes: Consecutive pushes (each starts where the previous ends).
        role: ``delivery`` if the leg ends at the box's goal, else ``prerelocation``.
        approach: Whether the robot must transit to the first push's pre-push pose before this leg.
        transit: A verified transit to that pre-push pose (rows ``[x, y, yaw, dir]``), if one is known.
    """

    pushes: tuple[Push, ...]
    role: LegRole
    approach: bool
    transit: FloatArray | None = None

    @property
    def length(self) -> float:
        """Pushing length, metres."""
        return float(sum(p.length for p in self.pushes))


@dataclass(frozen=True, eq=False)
class Candidate:
    """One way to rearrange one box next.

    Attributes:
        box: The box.
        cost: Pushing length plus clearing estimates, metres.
        legs: The legs in order.
        blockers: Boxes to clear out of the way first, in order.
        kind: ``direct``, ``via`` (through other boxes' places) or ``prerelocation``.
    """

    box: int
    cost: float
    legs: tuple[Leg, ...]
    blockers: tuple[int, ...]
    kind: CandidateKind


@dataclass(frozen=True, eq=False)
class PTGraph:
    """The PT-graph of one state: one DiGraph per undelivered box and the candidates, cheapest first.

    Attributes:
        state: The world state the graph was built for.
        graphs: Per undelivered box, its graph.
        candidates: Every box's candidates, sorted by (cost, box index).
        unreachable: Boxes with no candidate.
    """

    state: WorldState
    graphs: dict[int, nx.DiGraph]
    candidates: tuple[Candidate, ...]
    unreachable: tuple[int, ...] = field(default=())


@dataclass(frozen=True, eq=False)
class _Rows:
    """Edge rows: the pushes and their vertices, with what a node asks of them (cached with them)."""

    pushes: PushBatch
    source: list[Vertex]
    target: list[Vertex]
    via: list[int]  # the box whose place the edge enters or leaves, or -1
    keys: list[bytes]  # the pushes' cache keys (PushBatch.keys)
    long: BoolArray  # whether each push is a long-path case
    own_start: BoolArray  # whether each push starts from the pushed box's own place
    side: IntArray  # the side each push starts from


class PTGraphBuilder:
    """Builds PT-graphs for the states of one planning call (sharing the push checks and prerelocations)."""

    def __init__(
        self,
        problem: Problem,
        checker: PushChecker,
        prerelocations: PrerelocationPlanner,
        graph_config: GraphConfig,
        blocker_config: BlockerConfig,
        cache: CacheTable | None = None,
    ) -> None:
        """Bind the shared caches and settings.

        The clearing estimates and approachable sides (pure functions of the box poses) go to ``cache`` (default:
        an unbounded one).
        """
        self.problem = problem
        self.checker = checker
        self.prerelocations = prerelocations
        self.graph_config = graph_config
        self.blocker_config = blocker_config
        root = unbounded_table() if cache is None else cache
        self._clear = root.child("clearing")
        self._approach = root.child("approachable")
        # Found per box pose in earlier states and reused (prerelocations_of): they depend on the states seen
        # before, so they live with this builder (one planning call), never in a cache kept longer.
        self._prereloc: dict[tuple[bytes, int, bool], tuple[Prerelocation, ...]] = {}
        self._prereloc_by_pose: dict[tuple[bytes, int, bool], tuple[Prerelocation, ...]] = {}
        self._blocks: dict[tuple[int, int, bytes, bytes], _Rows] = {}
        sizes = problem.sizes
        #: Per box, the other boxes of its size (whose places it can be pushed through).
        self._same_size = [
            {j for j in range(problem.n) if j != i and np.allclose(sizes[i], sizes[j])} for i in range(problem.n)
        ]

    # ----------------------------------------------------------------------------------------------- rows

    def _quarter(self, heading: np.ndarray, yaw: float | np.ndarray) -> np.ndarray:
        """Index ``q`` of headings ``yaw + q pi/2``."""
        return np.asarray(np.round((heading - yaw) / HALF_PI).astype(np.int64) % 4)

    def _rows(self, state: WorldState, boxes: tuple[int, ...]) -> _Rows:
        """The direct and via pushes of ``boxes`` (through the places of every undelivered box).

        Per box: its direct rows, then for every other undelivered box ``j`` of the same size the rows into ``j``'s
        place and on from there, side by side. Each block depends only on the poses of the boxes it names, so it
        is built once per planning call (:meth:`_block`) and a node only concatenates the blocks of its boxes.
        """
        blocks: list[_Rows] = []
        for i in boxes:
            blocks.append(self._block(state, i, -1))
            if not self.graph_config.via_boxes:
                continue
            blocks += [self._block(state, i, j) for j in state.undelivered if j in self._same_size[i]]
        return _Rows(
            concat_pushes([b.pushes for b in blocks]),
            [v for b in blocks for v in b.source],
            [v for b in blocks for v in b.target],
            [v for b in blocks for v in b.via],
            [k for b in blocks for k in b.keys],
            np.concatenate([b.long for b in blocks]),
            np.concatenate([b.own_start for b in blocks]),
            np.concatenate([b.side for b in blocks]),
        )

    def _block(self, state: WorldState, i: int, j: int) -> _Rows:
        """The rows of box ``i`` to its goal (``j`` = -1), or into box ``j``'s place and from there to its goal.

        The latter interleaved by side: for each side ``k``, the rows into ``j``'s place, then those from it; each
        (side, target) pair has one row per arrival heading (``push_pose.arrival_headings``). Cached per the poses
        of ``i`` and ``j``.
        """
        p = self.problem
        key = (i, j, state.poses[i].tobytes(), b"" if j < 0 else state.poses[j].tobytes())
        found = self._blocks.get(key)
        if found is not None:
            return found
        # Per side: (place the push starts from, its start pose, target box (-1: the goal), target pose).
        if j < 0:
            per_side = [(i, state.poses[i], -1, p.goals[i])]
        else:
            per_side = [(i, state.poses[i], j, state.poses[j]), (j, state.poses[j], -1, p.goals[i])]
        legs = per_side * 4
        sym = float(p.symmetry[i])
        n_arr = round(2.0 * math.pi / sym)
        side = np.repeat(np.arange(4), len(per_side) * n_arr)
        tgt = np.repeat(np.array([leg[3] for leg in legs]), n_arr, axis=0)
        start = np.repeat(np.array([leg[1] for leg in legs]), n_arr, axis=0)
        heads = arrival_headings(tgt[::n_arr, 2], side[::n_arr], sym).reshape(-1)
        quarter = self._quarter(heads, tgt[:, 2]).tolist()
        src: list[Vertex] = []
        dst: list[Vertex] = []
        via: list[int] = []
        for r in range(len(side)):
            u, _, target_box, _ = legs[r // n_arr]
            src.append(("s", u, int(side[r])))
            dst.append(("g", i, quarter[r]) if target_box < 0 else ("s", target_box, quarter[r]))
            via.append(target_box if target_box >= 0 else (u if u != i else -1))
        batch = make_pushes(p, np.full(len(side), i), side, start, tgt, heads)
        own = np.array([u[1] == i for u in src], dtype=bool)
        found = _Rows(batch, src, dst, via, batch.keys(), batch.long_path(), own, side)
        self._blocks[key] = found
        return found

    # ----------------------------------------------------------------------------------------------- costs

    def approachable(self, state: WorldState, box: int, ignore: tuple[int, ...] = ()) -> BoolArray:
        """Which sides of ``box`` the robot can approach in ``state`` with the ``ignore`` boxes left out (cached).

        See ``WorldState.approachable``.
        """
        key = (state.poses.tobytes(), box, *ignore)
        ok = self._approach.get(key)
        if ok is None:
            ok = state.approachable(
                self.problem, box, self.graph_config.approach_room, self.checker.config.robot_clearance, ignore
            )
            self._approach[key] = ok
        return ok

    def clearing_cost(self, state: WorldState, box: int) -> float:
        """Estimated pushing length to clear ``box`` out of the way in ``state`` (cached)."""
        key = (state.poses.tobytes(), box)
        c = self._clear.get(key)
        if c is None:
            c = clear_estimate(self.problem, state, box, self.checker, self.blocker_config)
            self._clear[key] = c
        return c

    def prerelocations_of(self, state: WorldState, box: int, thorough: bool = False) -> tuple[Prerelocation, ...]:
        """Verified prerelocations of ``box`` in ``state`` (``thorough``: see ``PrerelocationPlanner.find``).

        Found once per box pose: in a later state (other boxes moved) the earlier ones whose pushes still pass
        the swept checks are reused, and the search runs again only when none does (a box that moved away can
        make a cheaper one possible; the reuse trades that for speed, DESIGN 5.7 "lazy feasibility checks").
        """
        key = (state.poses.tobytes(), box, thorough)
        found = self._prereloc.get(key)
        if found is not None:
            return found
        pose_key = (state.poses[box].tobytes(), box, thorough)
        earlier = self._prereloc_by_pose.get(pose_key, ())
        if earlier and self.prerelocations.config.reuse:
            pushes = batch_of([p for pre in earlier for p in (pre.first, pre.final)])
            ignore = np.zeros((len(pushes), self.problem.n), dtype=bool)
            ignore[:, box] = True
            free = np.asarray(self.checker.check(pushes, state.poses, ignore).free().reshape(-1, 2).all(axis=1))
            kept = (
                self.prerelocations.refresh(state, box, pre)
                for pre, ok in zip(earlier, free.tolist(), strict=True)
                if ok
            )
            found = tuple(pre for pre in kept if pre is not None)
        if not found:
            found = self.prerelocations.find(state, box, thorough)
            self._prereloc_by_pose[pose_key] = found
        self._prereloc[key] = found
        return found

    def found_prerelocations(self) -> dict[tuple[bytes, int, bool], tuple[Prerelocation, ...]]:
        """A copy of the prerelocations searched so far, per box pose: what later states may reuse."""
        return dict(self._prereloc_by_pose)

    def adopt_prerelocations(self, found: Mapping[tuple[bytes, int, bool], tuple[Prerelocation, ...]]) -> None:
        """Take the prerelocations another builder of this problem and these settings searched in the same states.

        Its later states then reuse what they would have reused had this builder searched those states itself.
        """
        self._prereloc_by_pose.update(found)

    # ----------------------------------------------------------------------------------------------- build

    def node(self, state: WorldState, deadline: Callable[[], None] | None = None, edges: bool = True) -> NodeGraph:
        """The PT-graph of ``state``, its boxes to build (each box's prerelocations still to find).

        Args:
            state: The world state.
            deadline: Called before each box's prerelocation search; raises to stop (the search's time budget).
            edges: Check every box's direct and via pushes now, in one batch (otherwise box by box, when a box is
                first needed).
        """
        return NodeGraph(self, state, deadline, edges)

    def build(self, state: WorldState, deadline: Callable[[], None] | None = None) -> PTGraph:
        """The whole PT-graph of ``state`` and its candidates: every box built (see :class:`NodeGraph`).

        Args:
            state: The world state.
            deadline: Called between boxes; raises to stop (the search's time budget).
        """
        node = self.node(state, deadline)
        node.build_all()
        if not any(node.candidates(i) for i in node.boxes):
            node.thorough()
        return node.graph()

    def _edges(
        self, state: WorldState, boxes: tuple[int, ...]
    ) -> tuple[dict[int, nx.DiGraph], dict[int, tuple[float, bool]]]:
        """Per box of ``boxes``, its graph with the direct and via edges, and its best free direct push.

        The pushes of all the boxes are checked in one batch; a box's graph does not depend on which others are
        in the batch (the checks and clearing costs are cached per push and state).

        Returns:
            The graphs, and per box (weight, whether long-path) of its cheapest free direct push with no blocker
            (which decides whether to look for prerelocations).
        """
        p = self.problem
        und = boxes
        rows = self._rows(state, boxes)
        P = len(rows.pushes)
        ignore = np.zeros((P, p.n), dtype=bool)
        ignore[np.arange(P), rows.pushes.box] = True
        has_via = np.array(rows.via) >= 0
        ignore[np.flatnonzero(has_via), np.array(rows.via)[has_via]] = True
        res = self.checker.check(rows.pushes, state.poses, ignore, rows.keys)
        long = rows.long
        delivered = np.array(state.delivered)
        n_hits = res.hits.sum(axis=1)
        usable = ~res.wall & (n_hits <= self.graph_config.max_blockers) & ~(res.hits & delivered[None, :]).any(axis=1)
        # A box's own first push needs an approachable side; pushes continuing through another box's place do not.
        approach = np.zeros((p.n, 4), dtype=bool)
        for i in und:
            approach[i] = self.approachable(state, i)
        usable &= ~rows.own_start | approach[rows.pushes.box, rows.side]

        graphs: dict[int, nx.DiGraph] = {}
        for i in und:
            g = nx.DiGraph()
            g.add_nodes_from([("s", i, k) for k in range(4)])
            graphs[i] = g
        best_direct: dict[int, tuple[float, bool]] = {}
        for r in np.flatnonzero(usable):
            i = int(rows.pushes.box[r])
            blockers = tuple(int(b) for b in np.flatnonzero(res.hits[r]))
            extra = [rows.via[r]] if rows.target[r][0] == "s" else []
            clear = [self.clearing_cost(state, b) for b in (*blockers, *extra)]
            if any(math.isinf(c) for c in clear):
                continue
            weight = float(rows.pushes.lengths[r]) + sum(clear)
            if rows.via[r] < 0 and not blockers and (i not in best_direct or weight < best_direct[i][0]):
                best_direct[i] = (weight, bool(long[r]))
            u, v = rows.source[r], rows.target[r]
            old = graphs[i].get_edge_data(u, v)
            if old is None or weight < old["weight"]:
                graphs[i].add_edge(u, v, weight=weight, push=rows.pushes.push(int(r)), blockers=blockers)
        return graphs, best_direct

    def _add_prerelocations(
        self, state: WorldState, g: nx.DiGraph, box: int, found: tuple[Prerelocation, ...], offset: int = 0
    ) -> None:
        """Prerelocation vertices ``("z", box, offset + r)`` and their two edges."""
        goal_yaw = float(self.problem.goals[box, 2])
        for idx, pre in enumerate(found):
            clear = sum(self.clearing_cost(state, b) for b in pre.blockers)
            if math.isinf(clear):
                continue
            z: Vertex = ("z", box, offset + idx)
            g.add_edge(("s", box, pre.first.side), z, weight=pre.first.length, push=pre.first, blockers=())
            q = int(self._quarter(np.array(pre.final.robot_end[2]), goal_yaw))
            g.add_edge(z, ("g", box, q), weight=pre.final.length + clear, push=pre.final, blockers=pre.blockers,
                       regrasp=pre.regrasp, transit=pre.reapproach)  # fmt: skip

    def _plain(self, g: nx.DiGraph, box: int) -> Candidate | None:
        """A box's shortest path over its direct and via edges, as a candidate (``None``: no such path)."""
        plain = g.subgraph([v for v in g.nodes if v[0] != "z"])
        targets = [v for v in plain.nodes if v[0] == "g"]
        if not targets:
            return None
        dist, paths = nx.multi_source_dijkstra(plain, [("s", box, k) for k in range(4)], weight="weight")
        reached = [(dist[t], t) for t in targets if t in dist]
        if not reached:
            return None
        cost, t = min(reached)
        return self._chain(g, box, float(cost), paths[t])

    def _candidates(self, g: nx.DiGraph, box: int, plain: Candidate | None) -> list[Candidate]:
        """A box's cheapest candidates: its shortest plain path (given) and one per prerelocation.

        Up to ``candidates_per_box`` of them, cheapest first, so that the search has an alternative when the
        cheapest cannot be realised (a transit or a re-approach fails).
        """
        out: list[Candidate] = [] if plain is None else [plain]
        for z in sorted(v for v in g.nodes if v[0] == "z"):
            (u,) = g.predecessors(z)
            (t,) = g.successors(z)
            cost = g.edges[u, z]["weight"] + g.edges[z, t]["weight"]
            out.append(self._chain(g, box, float(cost), [u, z, t]))
        out.sort(key=lambda c: c.cost)
        return out[: self.graph_config.candidates_per_box]

    def _chain(self, g: nx.DiGraph, box: int, cost: float, path: list[Vertex]) -> Candidate:
        edges = [g.edges[u, v] for u, v in itertools.pairwise(path)]
        blockers: list[int] = []
        for v, e in zip(path[1:], edges, strict=True):
            for b in e["blockers"]:
                if b not in blockers:
                    blockers.append(b)
            if v[0] == "s" and v[1] not in blockers:
                blockers.append(v[1])
        legs: tuple[Leg, ...]
        if any(v[0] == "z" for v in path):
            first, final = edges[0]["push"], edges[1]["push"]
            legs = (
                Leg((first,), "prerelocation", True),
                Leg((final,), "delivery", bool(edges[1].get("regrasp", True)), edges[1].get("transit")),
            )
            kind: CandidateKind = "prerelocation"
        else:
            legs = (Leg(tuple(e["push"] for e in edges), "delivery", True),)
            kind = "via" if len(edges) > 1 else "direct"
        return Candidate(box, cost, legs, tuple(blockers), kind)


class NodeGraph:
    """The PT-graph of one world state, built box by box (DESIGN 5.4; lazy candidate construction, DESIGN 5.7).

    Construction checks every direct and via push of every undelivered box in one batch (cheap next to a
    prerelocation search) and knows at once the boxes whose candidates need no prerelocation. A box's
    prerelocations are searched when its candidates are first asked for (:meth:`candidates`);
    :meth:`lower_bound` bounds its cheapest candidate's cost without that search. Building every box in box order
    and then :meth:`thorough` if none has a candidate gives the whole graph, as :meth:`PTGraphBuilder.build` does.
    """

    def __init__(
        self, builder: PTGraphBuilder, state: WorldState, deadline: Callable[[], None] | None, edges: bool = True
    ) -> None:
        self.builder = builder
        self.state = state
        self.boxes: tuple[int, ...] = state.undelivered
        self._deadline = deadline
        self._graphs: dict[int, nx.DiGraph] = {}
        self._best_direct: dict[int, tuple[float, bool]] = {}
        self._plain: dict[int, Candidate | None] = {}
        self._built: dict[int, tuple[Candidate, ...]] = {}
        self.thorough_done = False
        if edges:
            self._add_edges(self.boxes)

    def _add_edges(self, boxes: tuple[int, ...]) -> None:
        todo = tuple(i for i in boxes if i not in self._graphs)
        if todo:
            graphs, best = self.builder._edges(self.state, todo)
            self._graphs.update(graphs)
            self._best_direct.update(best)
            self._plain.update({i: self.builder._plain(graphs[i], i) for i in todo})

    def needs_prerelocation(self, box: int) -> bool:
        """Whether building ``box`` searches prerelocations: no free direct push, or only a loop (DESIGN 5.5)."""
        if self.builder.prerelocations.config.mode == "none":
            return False
        self._add_edges((box,))
        direct = self._best_direct.get(box)
        return direct is None or (not direct[1] and self.builder.graph_config.prerelocate_loops)

    def plain_cost(self, box: int) -> float:
        """The cost of the box's shortest direct or via path (its plain candidate), ``inf`` when it has none."""
        self._add_edges((box,))
        plain = self._plain[box]
        return math.inf if plain is None else plain.cost

    def is_complete(self) -> bool:
        """Whether every box is built."""
        return len(self._built) == len(self.boxes)

    def candidates(self, box: int) -> tuple[Candidate, ...]:
        """The candidates of ``box``, cheapest first (built on first use: its prerelocation search, if needed)."""
        found = self._built.get(box)
        if found is None:
            if self._deadline is not None:
                self._deadline()
            self._add_edges((box,))
            g = self._graphs[box]
            if self.needs_prerelocation(box):
                self.builder._add_prerelocations(self.state, g, box, self.builder.prerelocations_of(self.state, box))
            found = tuple(self.builder._candidates(g, box, self._plain[box]))
            self._built[box] = found
        return found

    def build_all(self) -> None:
        """Build every box, in box order."""
        self._add_edges(self.boxes)
        for box in self.boxes:
            self.candidates(box)

    def lower_bound(self, box: int) -> float:
        """A cost no candidate of ``box`` can beat, metres (exact when its candidates are built or need none).

        A prerelocation moves the box centre from its pose to its goal; the centre rides ``offset`` ahead of the
        rear axle, so it moves at most ``sqrt(1 + (offset / r_push)^2)`` times as far as the robot drives
        (curvature at most ``1 / r_push``), and both pushes together are at least the straight-line distance
        over that factor.
        """
        if box in self._built:
            return min((c.cost for c in self._built[box]), default=math.inf)
        self._add_edges((box,))
        plain = self._plain[box]
        best = math.inf if plain is None else plain.cost
        if not self.needs_prerelocation(box):
            return best
        p = self.builder.problem
        offset = float(p.contact_offset(np.array([box, box]), np.array([0, 1])).max())
        stretch = math.sqrt(1.0 + (offset / p.spec.r_push) ** 2)
        distance = float(np.hypot(*(p.goals[box, :2] - self.state.poses[box, :2])))
        return min(best, distance / stretch)

    def thorough(self) -> dict[int, tuple[Candidate, ...]]:
        """A thorough look for prerelocations of every box (a node without any candidate; DESIGN 5.5).

        A dead end sends the search back, which costs far more than a thorough look. Every box is built first.

        Returns:
            Per box, its candidates after the look (those found before included).
        """
        self.build_all()
        if self.builder.prerelocations.config.mode == "none" or self.thorough_done:
            return dict(self._built)
        self.thorough_done = True
        for i in self.boxes:
            if self._deadline is not None:
                self._deadline()
            g = self._graphs[i]
            found = self.builder.prerelocations_of(self.state, i, thorough=True)
            self.builder._add_prerelocations(self.state, g, i, found, 100)
            self._built[i] = tuple(self.builder._candidates(g, i, self._plain[i]))
        return dict(self._built)

    def graph(self) -> PTGraph:
        """The graph as built so far: the built boxes' graphs and candidates, sorted by (cost, box)."""
        candidates = [c for i in self.boxes if i in self._built for c in self._built[i]]
        unreachable = [i for i in self.boxes if i in self._built and not self._built[i]]
        # Stable: equal costs keep box order, and a box's alternatives keep their order.
        candidates.sort(key=lambda c: (c.cost, c.box))
        return PTGraph(self.state, dict(self._graphs), tuple(candidates), tuple(unreachable))
