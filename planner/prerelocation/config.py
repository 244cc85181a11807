"""Settings of the prerelocation search (DESIGN 5.5): the mode and every number of the algorithm."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from planner.motion.regrasp import RegraspConfig
from relopush_env.config import check_choice, check_fields

PrerelocationMode = Literal["none", "straight", "optimized", "seeded"]
#: The prerelocation modes of DESIGN 5.5 and 5.8 (``none``: no prerelocations).
PRERELOCATION_MODES: tuple[PrerelocationMode, ...] = get_args(PrerelocationMode)
#: How the re-approach of a prerelocation is verified when it is found (``PrerelocationConfig.reapproach``).
ReapproachMode = Literal["library", "search", "both", "none"]
#: When a leg counts as an easy push (``PrerelocationConfig.leg_test``).
LegTest = Literal["long_path", "csc"]


@dataclass(frozen=True)
class PrerelocationConfig:
    """Prerelocation mode and search settings (metres, radians).

    Attributes:
        mode: ``none``, ``straight`` (ReloPush), ``optimized`` (ReloPush-BO) or ``seeded`` (ReloPush-BOSS); see
            :mod:`planner.prerelocation` (DESIGN 5.5, 5.8).
        grid_step: Spacing of the coarse (x, y) grid of the seeded mode.
        grid_headings: Headings ``phi`` per grid point.
        margin: Least distance of grid box centres from the walls.
        goal_line_step: Spacing of goal-line seeds along each goal push line.
        goal_line_max: Farthest goal-line seed from the goal.
        straight_step: Step of the straight mode's slides.
        straight_max: Longest slide of the straight mode.
        n_check: Best candidates (by cost) checked exactly per round.
        n_refine: Best verified candidates of the ``seeded`` mode refined by local optimisation.
        max_iter: Optimiser iterations per refinement.
        n_keep: Prerelocations returned per box (cheapest first).
        penalty: Weight of the smooth penalties (per metre of overlap or overshoot).
        loop_penalty: Added cost of a leg that is not easy (by ``leg_test``) during optimisation, metres.
        reuse: Reuse a box's prerelocations in later states while their pushes stay free (see
            ``PTGraphBuilder.prerelocations_of``).
        reapproach: How the re-approach (regrasp) of a prerelocation is verified when it is found: ``library``
            (a precomputed manoeuvre in the box frame that is free here, :mod:`planner.motion.regrasp`; milliseconds),
            ``search`` (a transit search), or ``both`` (the library, then the search); ``none`` defers it to the
            moment the search realises the candidate.
        regrasp: The manoeuvre library's settings.
        reapproach_searches: Transit searches a ``search`` or ``both`` re-approach may spend per box (a failing
            search costs its whole expansion budget).
        reapproach_expansions: Expansion budget of each of those searches.
        thorough_searches: Re-approach searches (at the full transit budget) of a thorough look, when a box would
            otherwise have no candidate.
        approach_room: A final push that starts on another face (a regrasp) needs the robot to fit this far
            behind its contact pose, metres (0: no such filter).
        first_approach_room: The same for the first push, from the box's current pose (``WorldState.approachable``).
        max_blockers: Undelivered boxes the final push may hit (they are cleared first, DESIGN 5.6).
        uninformed_simplex: Size of the ``optimized`` mode's initial simplex, in multiples of a seed's (0.2 m,
            0.3 rad): from the box where it is, a small simplex never leaves the start's flat basin.
        uninformed_max_iter: Optimiser iterations per run of the ``optimized`` mode (``max_iter`` is the seeded
            refinement's).
        uninformed_restarts: Restarts of the ``optimized`` mode's Nelder-Mead from its own result with a fresh
            simplex (the first run's simplex collapses onto the nearest basin).
        uninformed_loop_penalty: ``loop_penalty`` of the ``optimized`` mode's objective (its legs start as loops;
            a constant penalty makes the start a local minimum it cannot leave).
        uninformed_loop_slope: The ``optimized`` mode's graded penalty for a leg that is not easy: metres per
            radian that an arc of the leg's best CSC word turns beyond a half turn. Unlike a constant it has a
            slope the optimiser can follow out of the loops of the start (DESIGN 5.5).
        uninformed_circle_penalty: The ``optimized`` mode's penalty, per metre, for ending the first push inside
            the minimum turning circles at its start (the robot pose at the end of the first push against the
            two circles of radius ``r_push`` tangent to the start contact pose, DESIGN 5.5). The start itself
            lies on both circles, so with ``uninformed_circle_margin`` it is penalised: the uninformed
            optimisation does not stay at the no-prerelocation point.
        uninformed_circle_margin: The turning circles of that penalty grown by this much, metres.
        leg_test: When a leg counts as an easy push: ``long_path`` (the long-path test of DESIGN 5.1: the optimum
            is CSC and no loop is optimal) or ``csc`` (the shortest word is CSC with both arcs under a half turn,
            a weaker condition that also admits shorter legs).
        regrasp_penalty: Added to the cost of a prerelocation whose final push starts on another face (the
            robot lets go and re-approaches) when ranking them, metres; favours continuing the push.
        straight_candidates: In the ``seeded`` mode, also return up to this many of the cheapest ``straight``
            prerelocations (slides along a side, unrefined). The seeded ones are cheaper but often leave the box
            nearer the others; the straight ones are what ReloPush finds, so BOSS's candidates include them.
    """

    mode: PrerelocationMode = "seeded"
    grid_step: float = 0.25
    grid_headings: int = 12
    margin: float = 0.2
    goal_line_step: float = 0.05
    goal_line_max: float = 3.0
    straight_step: float = 0.1
    straight_max: float = 2.5
    n_check: int = 64
    n_refine: int = 3
    max_iter: int = 150
    n_keep: int = 2
    penalty: float = 50.0
    loop_penalty: float = 5.0
    reuse: bool = False
    reapproach: ReapproachMode = "both"
    regrasp: RegraspConfig = field(default_factory=RegraspConfig)
    reapproach_searches: int = 0
    reapproach_expansions: int = 600
    thorough_searches: int = 8
    approach_room: float = 0.4
    first_approach_room: float = 0.4
    max_blockers: int = 1
    uninformed_simplex: float = 5.0
    uninformed_max_iter: int = 60
    uninformed_restarts: int = 1
    uninformed_loop_penalty: float = 0.0
    uninformed_loop_slope: float = 5.0
    uninformed_circle_penalty: float = 20.0
    uninformed_circle_margin: float = 0.05
    leg_test: LegTest = "csc"
    regrasp_penalty: float = 0.0
    straight_candidates: int = 1

    def __post_init__(self) -> None:
        owner = "prerelocation"
        check_choice(owner, "mode", self.mode, PRERELOCATION_MODES)
        check_fields(self, owner, ("grid_step", "goal_line_step", "goal_line_max", "straight_step", "straight_max",
                                   "penalty", "uninformed_simplex"), 0.0, open_low=True)  # fmt: skip
        check_fields(self, owner, ("margin", "loop_penalty", "approach_room", "first_approach_room",
                                   "uninformed_loop_penalty", "uninformed_loop_slope", "uninformed_circle_penalty",
                                   "uninformed_circle_margin", "regrasp_penalty"), 0.0)  # fmt: skip
        check_fields(self, owner, ("grid_headings", "n_check", "n_keep", "max_iter", "uninformed_max_iter",
                                   "reapproach_expansions"), 1, integer=True)  # fmt: skip
        check_fields(self, owner, ("n_refine", "uninformed_restarts", "straight_candidates", "reapproach_searches",
                                   "thorough_searches", "max_blockers"), 0, integer=True)  # fmt: skip
        check_choice(owner, "reapproach", self.reapproach, get_args(ReapproachMode))
        check_choice(owner, "leg_test", self.leg_test, get_args(LegTest))
