"""``relopush/PushOne-v0``: push one box to a goal position, the small goal-conditioned task to start RL with.

Same world, spaces and reward as ``relopush/Push-v0`` (:class:`~relopush_env.envs.push.PushEnv`) with one box
slot; every episode draws a fresh placement from ``self.np_random`` (:class:`PushOneConfig`,
``configs/env/push_one.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from relopush_env.config import check_fields, check_range
from relopush_env.envs.push import EnvConfig, PushEnv
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import Pose, outside_depth, rect_corners, rects_overlap, wrap_angle
from relopush_env.robot import load_robot_spec
from relopush_env.scenario.model import Box, Goal, RobotStart, Scenario, Workspace


@dataclass(frozen=True)
class PushOneConfig(EnvConfig):
    """Settings of ``relopush/PushOne-v0``; see :class:`~relopush_env.envs.push.EnvConfig` for the shared ones.

    The box starts anywhere (``wall_margin`` from the walls, any heading). The robot starts behind a random face
    of it, heading towards it: the bumper ``robot_gap`` from the face, up to ``robot_offset`` across the push
    line, its heading within ``robot_heading_noise`` of the push direction. The goal lies ``goal_distance`` from
    the box, within ``goal_spread`` of that push direction, at any heading. Lengths in metres, angles in radians.

    Attributes:
        workspace: ``[x_min, y_min, x_max, y_max]``.
        box_size: Size of the box.
        wall_margin: Least gap of the box, the goal and the robot footprint to the walls.
        robot_gap: Range of the bumper-to-face gap at the start.
        robot_offset: Largest offset of the robot across the push line.
        robot_heading_noise: Largest heading deviation from the push direction.
        goal_distance: Range of the goal's distance from the box start.
        goal_spread: Largest angle between the goal direction and the push direction.
        robot_spec: Robot configuration name.
        max_attempts: Placement draws before giving up.
    """

    max_boxes: int = 1
    goal_tol_xy: float = 0.05
    goal_tol_yaw: float | None = None
    terminate_on_failure: bool = False
    workspace: tuple[float, float, float, float] = (0.0, 0.0, 3.0, 3.0)
    box_size: tuple[float, float] = (0.15, 0.15)
    wall_margin: float = 0.2
    robot_gap: tuple[float, float] = (0.02, 0.4)
    robot_offset: float = 0.05
    robot_heading_noise: float = 0.3
    goal_distance: tuple[float, float] = (0.3, 0.8)
    goal_spread: float = 0.25
    robot_spec: str = "mushr"
    max_attempts: int = 1000

    def __post_init__(self) -> None:
        super().__post_init__()
        ws = Workspace(*self.workspace)
        for i, side in enumerate(self.box_size):
            check_range("push_one", f"box_size[{i}]", side, 0.0, open_low=True)
        for key in ("robot_gap", "goal_distance"):
            lo, hi = getattr(self, key)
            if not 0.0 <= lo <= hi:
                raise ConfigError(f"push_one: {key} must be a range 0 <= low <= high, got {[lo, hi]}")
        check_fields(self, "push_one", ("wall_margin", "robot_offset", "robot_heading_noise", "goal_spread"), 0.0)
        check_range("push_one", "max_attempts", self.max_attempts, 1, integer=True)
        # The box centre is drawn at least wall_margin plus its half diagonal from every wall.
        least = 2.0 * (self.wall_margin + 0.5 * math.hypot(*self.box_size))
        if min(ws.x_max - ws.x_min, ws.y_max - ws.y_min) <= least:
            raise ConfigError(
                f"push_one: workspace {list(self.workspace)} is too small for box_size {list(self.box_size)} with"
                f" wall_margin {self.wall_margin!r}: both sides must exceed 2 (wall_margin + half diagonal) ="
                f" {least:.3f} m"
            )
        load_robot_spec(self.robot_spec)


class PushOneEnv(PushEnv):
    """Push one box to a goal position (``relopush/PushOne-v0``).

    ## Description

    The one-box version of ``relopush/Push-v0`` (see :class:`~relopush_env.envs.push.PushEnv` for the world, the
    spaces and the reward), in a 3 x 3 m workspace, sized so that SAC with hindsight experience replay learns it
    on a CPU (``agents.learning.rl``). Only the box centre must reach the goal (within 0.05 m); its orientation is free.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: speed and steering, as in ``relopush/Push-v0``.

    ## Observation Space

    As ``relopush/Push-v0`` with ``max_boxes = 1``: ``observation`` ``(20,)``, ``achieved_goal`` and
    ``desired_goal`` ``(5,)``; with ``obs_type="pixels"`` (or ``"pixels_agent_pos"``) a ``(96, 96, 3)`` uint8
    top-down image in place of ``observation`` (and the robot state ``agent_pos`` ``(6,)``), the goal a disc.

    ## Rewards

    Sparse: -1 per step until the box is within ``goal_tol_xy`` of the goal, 0 when it is; from
    :meth:`compute_reward` only.

    ## Starting State

    Drawn from ``self.np_random`` at every reset (:class:`PushOneConfig`): the box anywhere, the robot behind a
    random face heading towards it, the goal 0.3 - 0.8 m ahead of that face within 0.25 rad.

    ## Episode End

    Termination when the box is at the goal (``info["is_success"]``). A wall stops the car (``info["stop"]``)
    without ending the episode. Truncation by the time limit (``max_episode_steps`` = 50, 5 s).

    ## Arguments

    ``gymnasium.make("relopush/PushOne-v0", render_mode=None, config="push_one", **overrides)``, keys of
    :class:`PushOneConfig` (e.g. ``goal_distance=[0.3, 1.5]``, ``goal_tol_yaw=0.1``, ``reward_type="dense"``).

    ## Version History

    * v0: Initial version.
    """

    config_class: ClassVar[type[EnvConfig]] = PushOneConfig
    config_name: ClassVar[str] = "push_one"

    def _load_pool(self) -> tuple[Scenario, ...]:
        return ()

    def _draw_scenario(self) -> Scenario:
        cfg = self.config
        assert isinstance(cfg, PushOneConfig)
        rng = self.np_random
        ws = Workspace(*cfg.workspace)
        bounds = ws.bounds
        spec = load_robot_spec(cfg.robot_spec)
        sx, sy = cfg.box_size
        lo = cfg.wall_margin + 0.5 * math.hypot(sx, sy)
        for _ in range(cfg.max_attempts):
            box = np.array([rng.uniform(ws.x_min + lo, ws.x_max - lo), rng.uniform(ws.y_min + lo, ws.y_max - lo),
                            rng.uniform(-math.pi, math.pi)])  # fmt: skip
            side = int(rng.integers(4))
            psi = box[2] + side * 0.5 * math.pi
            u = np.array([math.cos(psi), math.sin(psi)])
            n = np.array([-u[1], u[0]])
            back = spec.contact_offset(0.5 * cfg.box_size[side % 2]) + rng.uniform(*cfg.robot_gap)
            xy = box[:2] - back * u + rng.uniform(-cfg.robot_offset, cfg.robot_offset) * n
            yaw = wrap_angle(psi + rng.uniform(-cfg.robot_heading_noise, cfg.robot_heading_noise))
            robot = np.array([xy[0], xy[1], float(yaw)])
            direction = psi + rng.uniform(-cfg.goal_spread, cfg.goal_spread)
            dist = rng.uniform(*cfg.goal_distance)
            goal = np.array([box[0] + dist * math.cos(direction), box[1] + dist * math.sin(direction),
                             rng.uniform(-math.pi, math.pi)])  # fmt: skip
            robot_c = spec.footprint.corners(robot)
            box_c = rect_corners(box, sx, sy)
            if (
                float(outside_depth(robot_c, bounds)) <= -cfg.wall_margin
                and float(outside_depth(rect_corners(goal, sx, sy), bounds)) <= -cfg.wall_margin
                and not bool(rects_overlap(robot_c, box_c))
            ):
                return Scenario(
                    "push-one",
                    ws,
                    RobotStart(Pose(*map(float, robot)), cfg.robot_spec),
                    (Box("b1", Pose(*map(float, box)), (sx, sy)),),
                    (Goal("b1", Pose(*map(float, goal))),),
                )
        raise ScenarioError(
            f"push_one: no placement of the box, the robot behind it and the goal found in {cfg.max_attempts} draws"
            f" in workspace {list(cfg.workspace)}; enlarge the workspace or reduce wall_margin or goal_distance"
        )
