"""``relopush/PushFew-v0`` and its variants: a few boxes in the BOSS room, the presets to do RL research with.

Same world, spaces and reward as ``relopush/Push-v0`` (:class:`~relopush_env.envs.push.PushEnv`) with
``max_boxes`` slots; every episode draws a fresh placement of 1 to 3 boxes from ``self.np_random``
(:class:`PushFewConfig`), the robot behind the first box as in ``relopush/PushOne-v0`` (a robot that starts
anywhere seldom meets a box by exploring, which leaves hindsight relabelling nothing to learn from). Three
registered presets share the class, each with its configuration file:

* ``relopush/PushFew-v0`` (``configs/env/push_few.yaml``): sparse reward, 1 - 3 boxes drawn uniformly;
* ``relopush/PushFewDense-v0`` (``push_few_dense.yaml``): the dense reward, minus the mean distance to the goals;
* ``relopush/PushFewCurriculum-v0`` (``push_few_curriculum.yaml``): sparse, with a curriculum by box count
  (:class:`BoxCurriculum`): one box until the success rate over a window of episodes reaches a threshold, then
  two, then three.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from relopush_env.config import check_fields, check_range
from relopush_env.envs.push import EnvConfig, PushEnv
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import FloatArray, Pose, outside_depth, rect_corners, rects_overlap, wrap_angle
from relopush_env.robot import load_robot_spec
from relopush_env.scenario.model import Box, Goal, RobotStart, Scenario, Workspace


@dataclass(frozen=True)
class CurriculumConfig:
    """Settings of the box-count curriculum (:class:`BoxCurriculum`).

    Attributes:
        window: Episodes at one box count whose success rate decides the promotion.
        promote_at: Success rate over the last ``window`` episodes that adds a box.
    """

    window: int = 20
    promote_at: float = 0.6

    def __post_init__(self) -> None:
        check_range("curriculum", "window", self.window, 1, integer=True)
        check_range("curriculum", "promote_at", self.promote_at, 0.0, 1.0, open_low=True)


@dataclass(frozen=True)
class PushFewConfig(EnvConfig):
    """Settings of ``relopush/PushFew-v0``; see :class:`~relopush_env.envs.push.EnvConfig` for the shared ones.

    Boxes start anywhere (``wall_margin`` from the walls, ``clearance`` apart, any heading). Each goal lies
    ``goal_distance`` from its box's start, at any heading, ``wall_margin`` from the walls, ``clearance`` from the
    other goals and from the other boxes' starts (so no box must be cleared away first). With ``robot_start:
    behind`` (default) the robot starts behind a random face of the first box, heading towards it, as in
    ``relopush/PushOne-v0``: the bumper ``robot_gap`` from the face, up to ``robot_offset`` across the push line,
    its heading within ``robot_heading_noise`` of the push direction; that box's goal lies within
    ``goal_spread`` of the push direction, the other goals in any direction. With ``free`` the robot starts
    anywhere and every goal direction is free. The robot footprint keeps ``wall_margin`` from the walls and
    ``robot_clearance`` from every other box. Lengths in metres, angles in radians.

    Attributes:
        n_boxes: Range of the box count, drawn uniformly per episode (the curriculum's levels, if one is set).
        curriculum: The box-count curriculum, or ``None`` to draw the count uniformly.
        workspace: ``[x_min, y_min, x_max, y_max]`` (the BOSS room by default).
        box_size: Size of every box.
        clearance: Least gap between two box starts, two goals, and a goal and another box's start.
        wall_margin: Least gap of a box, a goal and the robot footprint to the walls.
        goal_distance: Range of a goal's distance from its box's start.
        robot_clearance: Least gap between the robot footprint and any box it does not start behind.
        robot_start: ``behind`` the first box, or ``free``.
        robot_gap: Range of the bumper-to-face gap at the start (``behind``).
        robot_offset: Largest offset of the robot across the push line (``behind``).
        robot_heading_noise: Largest heading deviation from the push direction (``behind``).
        goal_spread: Largest angle between the first box's goal direction and the push direction (``behind``).
        robot_spec: Robot configuration name.
        max_attempts: Placement draws before giving up.
    """

    max_boxes: int = 3
    goal_tol_xy: float = 0.05
    goal_tol_yaw: float | None = None
    detailed_info: bool = True
    n_boxes: tuple[int, int] = (1, 3)
    curriculum: CurriculumConfig | None = None
    workspace: tuple[float, float, float, float] = (0.0, 0.0, 4.0, 5.2)
    box_size: tuple[float, float] = (0.15, 0.15)
    clearance: float = 0.3
    wall_margin: float = 0.2
    goal_distance: tuple[float, float] = (0.3, 1.0)
    robot_clearance: float = 0.3
    robot_start: Literal["behind", "free"] = "behind"
    robot_gap: tuple[float, float] = (0.02, 0.4)
    robot_offset: float = 0.05
    robot_heading_noise: float = 0.3
    goal_spread: float = 0.25
    robot_spec: str = "mushr"
    max_attempts: int = 1000

    def __post_init__(self) -> None:
        super().__post_init__()
        Workspace(*self.workspace)
        lo, hi = self.n_boxes
        if not 1 <= lo <= hi <= self.max_boxes:
            raise ConfigError(
                f"push_few: n_boxes must be a range 1 <= low <= high <= max_boxes={self.max_boxes}, got {[lo, hi]}"
            )
        for i, side in enumerate(self.box_size):
            check_range("push_few", f"box_size[{i}]", side, 0.0, open_low=True)
        d_lo, d_hi = self.goal_distance
        if not 0.0 < d_lo <= d_hi:
            raise ConfigError(f"push_few: goal_distance must be a range 0 < low <= high, got {[d_lo, d_hi]}")
        g_lo, g_hi = self.robot_gap
        if not 0.0 <= g_lo <= g_hi:
            raise ConfigError(f"push_few: robot_gap must be a range 0 <= low <= high, got {[g_lo, g_hi]}")
        check_fields(self, "push_few", ("clearance", "wall_margin", "robot_clearance", "robot_offset",
                                        "robot_heading_noise", "goal_spread"), 0.0)  # fmt: skip
        check_range("push_few", "max_attempts", self.max_attempts, 1, integer=True)
        load_robot_spec(self.robot_spec)


class BoxCurriculum:
    """The box count of the next episode, raised by one when the learner succeeds often enough at the current one.

    The level starts at ``low``. Each finished episode played at the current level adds its outcome to a window;
    when the window holds ``config.window`` outcomes and their success rate is at least ``config.promote_at``,
    the level rises by one (up to ``high``) and the window empties. The state lives in the environment object, so
    it persists across resets (a new seed does not restart it) and each copy of a vector environment has its own.

    Args:
        config: Window and threshold.
        low: First level (box count).
        high: Last level.
    """

    def __init__(self, config: CurriculumConfig, low: int, high: int) -> None:
        self.config = config
        self.high = high
        self.level = low
        self.outcomes: deque[bool] = deque(maxlen=config.window)
        self.promotions: list[int] = []
        self.episodes = 0

    @property
    def success_rate(self) -> float:
        """Success rate over the window (0 when empty)."""
        return sum(self.outcomes) / len(self.outcomes) if self.outcomes else 0.0

    def record(self, success: bool) -> bool:
        """Add the outcome of an episode played at the current level; whether the level rose."""
        self.episodes += 1
        self.outcomes.append(bool(success))
        full = len(self.outcomes) == self.config.window
        if self.level < self.high and full and self.success_rate >= self.config.promote_at:
            self.level += 1
            self.outcomes.clear()
            self.promotions.append(self.episodes)
            return True
        return False


class PushFewEnv(PushEnv):
    """Push a few boxes to goal positions in the BOSS room (``relopush/PushFew-v0`` and its variants).

    ## Description

    The few-box version of ``relopush/Push-v0`` (see :class:`~relopush_env.envs.push.PushEnv` for the world, the
    spaces and the reward): 1 - 3 boxes of 0.15 m in the 4 x 5.2 m room of the BOSS benchmarks, each goal
    0.3 - 1.0 m from its box. The robot starts behind the first box heading at it, that box's goal roughly ahead
    (within 0.25 rad), as in ``relopush/PushOne-v0``; the other boxes and goals lie anywhere, so they must be
    reached by driving (``robot_start="free"`` puts the robot anywhere and every goal in any direction). Only the
    centres must reach the goals (within 0.05 m); pass ``goal_tol_yaw=0.1`` for pose goals.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: speed and steering, as in ``relopush/Push-v0``.

    ## Observation Space

    As ``relopush/Push-v0`` with ``max_boxes = 3``: ``observation`` ``(40,)``, ``achieved_goal`` and
    ``desired_goal`` ``(15,)``; slots beyond the episode's boxes are zeros. With ``obs_type="pixels"`` (or
    ``"pixels_agent_pos"``) a ``(96, 96, 3)`` uint8 top-down image in place of ``observation`` (and the robot state
    ``agent_pos`` ``(6,)``), the goals discs.

    ## Rewards

    From :meth:`compute_reward` only. ``PushFew-v0`` and ``PushFewCurriculum-v0``: minus the fraction of boxes
    not at their goal per step (-1 to 0). ``PushFewDense-v0``: minus the mean distance of the boxes to their
    goals (m). Every reward before success is negative and a failure never ends the episode, so standing still
    and driving into a wall both return the worst, -300 (sparse) per episode, and only success ends one early.

    ## Starting State

    Drawn from ``self.np_random`` at every reset (:class:`PushFewConfig`). The box count is drawn uniformly from
    ``n_boxes`` (1 - 3), or is the curriculum's level (``PushFewCurriculum-v0``), or the reset option
    ``n_boxes`` (one episode, which the curriculum does not count). ``reset(options={"scenario": ...})`` sets an
    instance as in ``relopush/Push-v0``.

    ## Episode End

    Termination when every box is at its goal (``info["is_success"]``). A wall or a jam stops the car
    (``info["stop"]``) without ending the episode. Truncation by the time limit (``max_episode_steps`` = 300,
    30 s).

    ## Curriculum

    With ``curriculum`` set (``PushFewCurriculum-v0``: a window of 20 episodes, promotion at 0.6), episodes have
    ``n_boxes[0]`` boxes until the success rate of the last 20 finished episodes reaches 0.6, then one more, up
    to ``n_boxes[1]`` (:class:`BoxCurriculum`, ``env.unwrapped.curriculum``). An episode counts when the next
    reset starts, as a success if its last step reached the goals. Evaluate a curriculum-trained policy on
    ``PushFew-v0``, whose box count does not move.

    ## Arguments

    ``gymnasium.make("relopush/PushFew-v0", render_mode=None, config="push_few", **overrides)``, keys of
    :class:`PushFewConfig` (e.g. ``n_boxes=[2, 2]``, ``goal_tol_yaw=0.1``, ``reward_type="dense"``,
    ``curriculum={"window": 50, "promote_at": 0.8}``). ``info`` holds the per-box goal errors and the reward
    terms (``detailed_info``).

    ## Version History

    * v0: Initial version.
    """

    config_class: ClassVar[type[EnvConfig]] = PushFewConfig
    config_name: ClassVar[str] = "push_few"
    reset_options: ClassVar[tuple[str, ...]] = ("scenario", "n_boxes")

    def __init__(self, render_mode: str | None = None, config: str | EnvConfig | None = None, **overrides: Any):
        super().__init__(render_mode, config, **overrides)
        cfg = self.config
        assert isinstance(cfg, PushFewConfig)
        self.curriculum = BoxCurriculum(cfg.curriculum, *cfg.n_boxes) if cfg.curriculum is not None else None
        self._count_next: int | None = None
        self._counted = False
        self._steps = 0
        self._success = False

    def _load_pool(self) -> tuple[Scenario, ...]:
        return ()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see the class docstring: Starting State, Curriculum)."""
        opts = dict(options or {})
        forced = opts.pop("n_boxes", None)
        if forced is not None:
            cfg = self.config
            if isinstance(forced, bool) or not isinstance(forced, int | np.integer) or not 1 <= forced <= cfg.max_boxes:
                raise ConfigError(
                    f"reset option 'n_boxes': expected an integer in [1, max_boxes={cfg.max_boxes}], got {forced!r}"
                )
        if self.curriculum is not None and self._counted and self._steps:
            self.curriculum.record(self._success)
        self._count_next = int(forced) if forced is not None else None
        # Only episodes at the curriculum's own level count towards it.
        self._counted = forced is None and "scenario" not in opts
        self._steps = 0
        self._success = False
        return super().reset(seed=seed, options=opts)

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], Any, bool, bool, dict[str, Any]]:
        """One action, as in ``relopush/Push-v0``; also notes the outcome for the curriculum."""
        result = super().step(action)
        self._steps += 1
        self._success = bool(result[4]["is_success"])
        return result

    def _draw_scenario(self) -> Scenario:
        cfg = self.config
        assert isinstance(cfg, PushFewConfig)
        rng = self.np_random
        if self._count_next is not None:
            n = self._count_next
        elif self.curriculum is not None:
            n = self.curriculum.level
        else:
            n = int(rng.integers(cfg.n_boxes[0], cfg.n_boxes[1] + 1))
        return place_few(rng, cfg, n)


def place_few(rng: np.random.Generator, config: PushFewConfig, n: int) -> Scenario:
    """A random ``n``-box instance as :class:`PushFewConfig` describes, drawn from ``rng``.

    Whole placements are drawn until one satisfies every gap (``config.max_attempts`` at most).

    Raises:
        ScenarioError: No placement found (the room is too small for the boxes and their gaps).
    """
    ws = Workspace(*config.workspace)
    bounds = ws.bounds
    spec = load_robot_spec(config.robot_spec)
    sx, sy = config.box_size
    lo = config.wall_margin + 0.5 * math.hypot(sx, sy)

    def inside(corners: FloatArray) -> bool:
        return float(outside_depth(corners, bounds)) <= -config.wall_margin

    def apart(corners: FloatArray, others: list[FloatArray], gap: float) -> bool:
        return not others or not bool(rects_overlap(corners[None], np.stack(others), gap).any())

    for _ in range(config.max_attempts):
        starts: list[FloatArray] = []
        start_c: list[FloatArray] = []
        for _ in range(n):
            p = np.array([rng.uniform(ws.x_min + lo, ws.x_max - lo), rng.uniform(ws.y_min + lo, ws.y_max - lo),
                          rng.uniform(-math.pi, math.pi)])  # fmt: skip
            starts.append(p)
            start_c.append(rect_corners(p, sx, sy))
        behind = config.robot_start == "behind"
        if behind:
            # Behind a random face of the first box, heading at it (relopush_env.envs.push_one).
            first = starts[0]
            side = int(rng.integers(4))
            psi = first[2] + side * 0.5 * math.pi
            u = np.array([math.cos(psi), math.sin(psi)])
            normal = np.array([-u[1], u[0]])
            back = spec.contact_offset(0.5 * config.box_size[side % 2]) + rng.uniform(*config.robot_gap)
            xy = first[:2] - back * u + rng.uniform(-config.robot_offset, config.robot_offset) * normal
            yaw = wrap_angle(psi + rng.uniform(-config.robot_heading_noise, config.robot_heading_noise))
            robot = np.array([xy[0], xy[1], float(yaw)])
        else:
            robot = np.array([rng.uniform(ws.x_min, ws.x_max), rng.uniform(ws.y_min, ws.y_max),
                              rng.uniform(-math.pi, math.pi)])  # fmt: skip
        goals: list[FloatArray] = []
        goal_c: list[FloatArray] = []
        for i, p in enumerate(starts):
            dist = rng.uniform(*config.goal_distance)
            if behind and i == 0:
                direction = psi + rng.uniform(-config.goal_spread, config.goal_spread)
            else:
                direction = rng.uniform(-math.pi, math.pi)
            g = np.array([p[0] + dist * math.cos(direction), p[1] + dist * math.sin(direction),
                          rng.uniform(-math.pi, math.pi)])  # fmt: skip
            goals.append(g)
            goal_c.append(rect_corners(g, sx, sy))
        robot_c = spec.footprint.corners(robot)
        ok = all(inside(c) for c in goal_c) and inside(robot_c)
        ok = ok and all(apart(c, start_c[:i], config.clearance) for i, c in enumerate(start_c))
        ok = ok and all(apart(c, goal_c[:i], config.clearance) for i, c in enumerate(goal_c))
        ok = ok and all(apart(c, start_c[:i] + start_c[i + 1 :], config.clearance) for i, c in enumerate(goal_c))
        others = start_c[1:] if behind else start_c
        ok = ok and apart(robot_c, others, config.robot_clearance)
        ok = ok and not (behind and bool(rects_overlap(robot_c[None], start_c[0][None]).any()))
        if ok:
            return Scenario(
                "push-few",
                ws,
                RobotStart(Pose(*map(float, robot)), config.robot_spec),
                tuple(Box(f"b{i + 1}", Pose(*map(float, p)), (sx, sy)) for i, p in enumerate(starts)),
                tuple(Goal(f"b{i + 1}", Pose(*map(float, g))) for i, g in enumerate(goals)),
            )
    raise ScenarioError(
        f"push_few: no placement of {n} boxes, their goals and the robot found in {config.max_attempts} draws in"
        f" workspace {list(config.workspace)}; enlarge the workspace or reduce clearance, wall_margin or"
        f" goal_distance"
    )
