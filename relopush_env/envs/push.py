"""``relopush/Push-v0``: goal-conditioned multi-box pushing with a car-like robot in the Pymunk push world.

The environment class is :class:`PushEnv`; its settings are a :class:`PushEnvConfig` loaded from
``configs/env/push.yaml`` and overridden by the keyword arguments of ``gymnasium.make``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, ClassVar, Literal, SupportsFloat, TypeVar, get_args

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from relopush_env.config import (
    check_choice,
    check_fields,
    check_range,
    config_origin,
    from_mapping,
    read_yaml_mapping,
    resolve_config,
)
from relopush_env.envs.goals import SLOT, at_goal_flags, encode_goals, failure_flags, goal_errors, symmetry_order
from relopush_env.errors import ConfigError, EnvArgumentError, ScenarioError
from relopush_env.geometry import wrap_angle
from relopush_env.render.raster import TopDownRaster
from relopush_env.scenario.generator import GeneratorConfig, generate_scenario
from relopush_env.scenario.loading import load_scenarios
from relopush_env.scenario.model import GOAL_TOL_XY, GOAL_TOL_YAW, Scenario
from relopush_env.sim import DriveReport, PushWorld, SimConfig

RewardType = Literal["sparse", "dense"]
#: What an observation holds (the names of gym-pusht): the state vectors, an image, or an image and the robot state.
ObsType = Literal["state", "pixels", "pixels_agent_pos"]
C = TypeVar("C", bound="EnvConfig")

#: Observation values before the box slots: robot x, y, cos, sin, speed, yaw rate; workspace bounds.
ROBOT_OBS = 10
#: Observation values per box slot.
BOX_OBS = 10
#: Robot state values of ``agent_pos`` (``pixels_agent_pos``): the first of ``observation``.
AGENT_OBS = 6
#: Least and largest side of an observation image, pixels.
IMAGE_SIZES = (16, 1024)
#: Bounds of the observation: coordinates (m; a workspace must lie within), speeds (m/s), angular rates (rad/s).
POSITION_LIMIT = 100.0
SPEED_LIMIT = 5.0
RATE_LIMIT = 20.0


#: The most box slots of an environment (``max_boxes``): every slot is observation, goal and info arrays, so the
#: limit bounds their memory (10 ** 8 slots asked for 7.45 GiB at once); the largest room of any family has 20.
MAX_BOXES = 1024


@dataclass(frozen=True)
class EnvConfig:
    """Settings shared by the push environments.

    Attributes:
        control_hz: Actions per simulated second; must divide ``sim.physics_hz``.
        max_boxes: Box slots of the observation and goals (scenarios with fewer boxes are zero-padded).
        reward_type: ``sparse`` (minus the fraction of boxes not at their goal) or ``dense`` (minus the mean
            distance to the goals, plus ``dense_yaw_weight`` times the mean orientation error).
        goal_tol_xy: Centre tolerance of a box at its goal, m.
        goal_tol_yaw: Orientation tolerance modulo the box symmetry, rad; ``None`` ignores orientation.
        dense_yaw_weight: Metres of dense reward per radian of orientation error.
        terminate_on_failure: Whether a failure (the car stopped by a wall or by a jammed box) ends the episode.
            Off by default: with a reward that is negative until success, ending the episode by a failure would
            forgo the remaining negative rewards, so that driving into a wall would return the most.
        failure_penalty: Subtracted from the reward of every step with a failure.
        detailed_info: Whether ``info`` also holds the per-box goal errors (``goal_dist``, ``goal_yaw_error``) and
            the reward terms (``reward_goal``, ``reward_failure``).
        render_scale: Pixels per metre of rendered frames.
        obs_type: ``state`` (the vectors), ``pixels`` (a top-down image instead of the ``observation`` vector) or
            ``pixels_agent_pos`` (the image and the robot state); the goals are vectors in every case.
        observation_width: Image columns (pixel observations).
        observation_height: Image rows (pixel observations).
        sim: Physical parameters of the world.
    """

    control_hz: float = 10.0
    max_boxes: int = 16
    reward_type: RewardType = "sparse"
    goal_tol_xy: float = GOAL_TOL_XY
    goal_tol_yaw: float | None = GOAL_TOL_YAW
    dense_yaw_weight: float = 0.1
    terminate_on_failure: bool = False
    failure_penalty: float = 0.0
    detailed_info: bool = False
    render_scale: float = 100.0
    obs_type: ObsType = "state"
    observation_width: int = 96
    observation_height: int = 96
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        check_range("env", "control_hz", self.control_hz, 0.0, open_low=True)
        ratio = self.sim.physics_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f"env: control_hz {self.control_hz!r} must divide sim.physics_hz {self.sim.physics_hz!r}")
        check_range("env", "max_boxes", self.max_boxes, 1, MAX_BOXES, integer=True)
        check_fields(self, "env", ("goal_tol_xy", "render_scale"), 0.0, open_low=True)
        if self.goal_tol_yaw is not None:
            check_range("env", "goal_tol_yaw", self.goal_tol_yaw, 0.0, open_low=True)
        check_fields(self, "env", ("dense_yaw_weight", "failure_penalty"), 0.0)
        check_choice("env", "obs_type", self.obs_type, get_args(ObsType))
        check_fields(self, "env", ("observation_width", "observation_height"), *IMAGE_SIZES, integer=True)


@dataclass(frozen=True)
class PushEnvConfig(EnvConfig):
    """Settings of ``relopush/Push-v0`` (``configs/env/push.yaml``); see :class:`EnvConfig` for the shared ones.

    Attributes:
        scenario: Where episodes come from: a family (``boss-8``: every reset draws one of its instances), a slice
            (``boss-8#0:20``), one instance (``boss-8#3``), a scenario or legacy file; ``None`` draws a fresh
            instance from ``generator`` at every reset.
        generator: Random instance settings used when ``scenario`` is ``None``.
    """

    scenario: str | None = "boss-8"
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)


def load_env_config(cls: type[C], name_or_path: str, overrides: Mapping[str, Any]) -> C:
    """Load an environment configuration from ``configs/env/<name>.yaml`` (or a file) with keyword overrides.

    A mapping given for a key that is a mapping in the file (``sim``, ``generator``) updates it key by key.

    Raises:
        ConfigError: Unknown key or bad value, naming the key and the value.
    """
    path = resolve_config("env", name_or_path)
    data = read_yaml_mapping(path)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(data.get(key), Mapping):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return from_mapping(cls, data, where=config_origin(path, overrides))


_P, _V, _W = POSITION_LIMIT, SPEED_LIMIT, RATE_LIMIT
_ROBOT_HIGH = np.array([_P, _P, 1.0, 1.0, _V, _W, _P, _P, _P, _P])
_BOX_HIGH = np.array([_P, _P, 1.0, 1.0, 2 * _P, 2 * _P, _V, _V, _W, 1.0])
_GOAL_HIGH = np.array([_P, _P, 1.0, 1.0, 4.0])


@lru_cache(maxsize=32)
def _load_targets(target: str) -> tuple[Scenario, ...]:
    # Scenarios are immutable: environments of one process (vector copies, repeated makes) share the parsed and
    # checked instances.
    return tuple(sc.require_valid() for sc in load_scenarios(target))


class PushEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """Push boxes to their goals with a car-like robot (``relopush/Push-v0``).

    ## Description

    A MuSHR-like car (rear-axle simple-car kinematics, flat front bumper; DESIGN section 2) drives in a walled
    rectangular workspace of the Pymunk push world (:mod:`relopush_env.sim`) among rectangular boxes that slide on
    the floor with friction. Every box has a goal pose; the task is to push every box to its goal. Instances come
    from the published ReloPush-BOSS benchmark families, from files, or from the random generator.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: ``(a_speed, a_steer)``, clipped to ``[-1, 1]``. The speed is
    ``a_speed * speed_forward`` for ``a_speed >= 0`` and ``a_speed * speed_reverse`` below (0.35 and 0.30 m/s for
    the MuSHR specification); the steering angle is ``a_steer * steer_limit_free`` (0.28 rad, turning radius
    1.01 m), positive to the left. Each action is held for ``1 / control_hz`` seconds (0.1 s). The map and its
    inverse are :meth:`action_to_command` and :meth:`command_to_action`. An action that is not two finite
    numbers raises :class:`~relopush_env.errors.EnvArgumentError` and changes nothing.

    ## Observation Space

    A ``Dict`` of ``float32`` vectors (metres, radians, seconds; world frame unless said):

    * ``observation`` ``(10 + 10 * max_boxes,)``: robot ``x, y, cos(yaw), sin(yaw)``, speed (m/s) and yaw rate
      (rad/s) of the last action; workspace ``x_min, y_min, x_max, y_max``; then per box slot ``x, y,
      cos(k theta), sin(k theta)``, the box centre in the robot frame (``x`` forward, ``y`` left),
      ``vx, vy, omega``, and a mask (1 for a real box, 0 for padding). ``k`` is the box symmetry order (4 for a
      square, 2 for a rectangle), so the encoding is the same for poses the box cannot tell apart.
    * ``achieved_goal`` ``(5 * max_boxes,)``: per slot ``x, y, cos(k theta), sin(k theta), k`` of the box.
    * ``desired_goal`` ``(5 * max_boxes,)``: the same of its goal.

    Slots beyond the scenario's boxes are zeros (``max_boxes`` = 16 by default).

    With ``obs_type="pixels"`` an image replaces the ``observation`` vector; with ``"pixels_agent_pos"`` the robot
    state comes with it (the names and layout of gym-pusht, but always in a Dict with the goals, which
    :meth:`compute_reward` and hindsight relabelling need):

    * ``pixels`` ``(observation_height, observation_width, 3)`` ``uint8`` (96 x 96 by default), RGB, channel
      last, north up: the workspace seen from above, fit into the image with its aspect kept and a margin of wall
      (:class:`~relopush_env.render.raster.TopDownRaster`): walls dark, floor white, each goal a translucent fill
      in its box's colour (the goal rectangle, its front face darker, for pose goals; a disc for position goals),
      each box filled in its colour with its front face (local +x side) darker, the robot footprint grey with a
      black bumper band. The view is fixed for an episode.
    * ``agent_pos`` ``(6,)`` float32 (``pixels_agent_pos`` only): robot ``x, y, cos(yaw), sin(yaw)``, speed and
      yaw rate, the first six values of ``observation``.
    * ``achieved_goal``, ``desired_goal``: as above.

    ## Rewards

    :meth:`compute_reward` is the only source of reward (``step`` calls it); it is vectorised and works from
    ``achieved_goal`` and ``desired_goal`` alone (``info={}``), as hindsight relabelling needs. ``sparse``
    (default): minus the fraction of boxes not at their goal (0 when all are). ``dense``: minus the mean centre
    distance, minus ``dense_yaw_weight`` times the mean orientation error. A step with a failure (below) has
    ``failure_penalty`` subtracted (default 0), read from ``info["failure"]``: with a penalty, ``compute_reward``
    needs the steps' infos (one, a mapping of arrays, or a batch; an info without ``failure`` raises
    :class:`~relopush_env.errors.EnvArgumentError` rather than silently dropping the penalty of a failed step).

    ## Starting State

    The scenario's robot pose and box poses, at rest. With a family or a slice, ``reset`` draws the instance from
    ``self.np_random``; with ``scenario=None`` it generates one from ``self.np_random``;
    ``reset(options={"scenario": ...})`` (a target string, a :class:`~relopush_env.scenario.Scenario` or its
    DESIGN section 3 mapping) sets the instance of that episode.

    ## Episode End

    Termination when every box is at its goal (centre within ``goal_tol_xy`` = 0.03 m, orientation within
    ``goal_tol_yaw`` = 0.10 rad modulo the box symmetry; ``info["is_success"]``). A failure, the car stopped
    because its footprint would leave the workspace (``robot_wall``) or because it squeezed a box against a wall
    or other boxes (``jam``; the kind is ``info["stop"]``), leaves the car where it was and the episode goes on;
    with ``terminate_on_failure=True`` it ends the episode. That is off by default because every reward before
    success is negative: an episode ended by a failure would forgo the remaining negative rewards, so driving
    into the nearest wall would be the best policy (with the sparse reward it returned -90 on boss-8, standing
    still -12000). Without it, no policy returns less than -12000 and only success ends an episode early. With
    it, a ``failure_penalty`` is the price of ending early. Truncation only by the time limit
    (``max_episode_steps`` = 12000, 1200 s: about twice the driving time of the longest published boss-13 plan,
    167 m).

    ## Arguments

    ``gymnasium.make("relopush/Push-v0", render_mode=None, config="push", **overrides)``: ``render_mode`` is
    ``None``, ``"rgb_array"`` (``render()`` returns an ``(H, W, 3)`` uint8 frame) or ``"human"`` (a window);
    ``config`` names a file of ``configs/env`` or a YAML path; every other keyword overrides a key of
    :class:`PushEnvConfig` (JSON-able values, e.g. ``scenario="boss-13#7"``, ``scenario=None,
    generator={"n_boxes": 3}``, ``sim={"floor_friction": 0.5}``, ``obs_type="pixels", observation_width=128,
    observation_height=128``). A bad key or value raises :class:`~relopush_env.errors.ConfigError` naming it.

    ``info`` holds ``is_success``, ``failure``, ``stop`` (``""``, ``"robot_wall"`` or ``"jam"``), ``n_at_goal``,
    ``n_boxes``, contact counts ``bumper_box``, ``body_box``, ``box_wall``, ``box_box`` and the flag
    ``robot_wall`` of the last action, ``scenario`` (its name) and ``time`` (s). With ``detailed_info=True``
    also, per box slot (``(max_boxes,)`` float64 arrays, zeros for padding), ``goal_dist`` (centre to goal, m)
    and ``goal_yaw_error`` (orientation error modulo the box symmetry, rad), and the reward terms
    ``reward_goal`` (the sparse or dense term) and ``reward_failure`` (minus the penalty, or 0), whose sum is the
    reward (both 0 at reset). The world itself is ``env.unwrapped.world``; the last drive report, with the
    contacts by box, ``env.unwrapped.last_report``.

    ## Version History

    * v0: Initial version; ``terminate_on_failure`` default changed to false (see Episode End), ``detailed_info``
      added, ``obs_type`` added (``state`` by default, the observation of before).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012
    config_class: ClassVar[type[EnvConfig]] = PushEnvConfig
    config_name: ClassVar[str] = "push"
    #: Keys ``reset(options=...)`` accepts.
    reset_options: ClassVar[tuple[str, ...]] = ("scenario",)

    def __init__(self, render_mode: str | None = None, config: str | EnvConfig | None = None, **overrides: Any):
        if isinstance(config, EnvConfig):
            if overrides:
                raise ConfigError(
                    f"env: keyword overrides {sorted(overrides)} need a configuration name, not an object"
                )
            cfg = config
        else:
            cfg = load_env_config(self.config_class, config or self.config_name, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"env: render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.config = cfg
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": cfg.control_hz}
        n = cfg.max_boxes
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        obs_high = np.concatenate([_ROBOT_HIGH, np.tile(_BOX_HIGH, n)]).astype(np.float32)
        goal_high = np.tile(_GOAL_HIGH, n).astype(np.float32)
        goal_low = -goal_high
        goal_low[SLOT - 1 :: SLOT] = 0.0
        goals = {
            "achieved_goal": spaces.Box(goal_low, goal_high, dtype=np.float32),
            "desired_goal": spaces.Box(goal_low, goal_high, dtype=np.float32),
        }
        seen: dict[str, spaces.Space[Any]]
        if cfg.obs_type == "state":
            seen = {"observation": spaces.Box(-obs_high, obs_high, dtype=np.float32)}
        else:
            # Channel last, as gym-pusht's pixels (SB3 transposes images for its CNNs itself).
            seen = {"pixels": spaces.Box(0, 255, (cfg.observation_height, cfg.observation_width, 3), np.uint8)}
            if cfg.obs_type == "pixels_agent_pos":
                agent_high = obs_high[:AGENT_OBS]
                seen["agent_pos"] = spaces.Box(-agent_high, agent_high, dtype=np.float32)
        # The goals stay beside the image: compute_reward and hindsight relabelling work on them alone.
        self.observation_space = spaces.Dict({**seen, **goals})  # type: ignore[assignment]
        self._obs_high = obs_high
        self._obs_low = -obs_high
        self._dt = 1.0 / cfg.control_hz
        self._pool = self._load_pool()
        self._world: PushWorld | None = None
        self._goal_vector = np.zeros(SLOT * n, dtype=np.float32)
        self._symmetry = np.zeros(0)
        self._raster: TopDownRaster | None = None
        self.last_report: DriveReport | None = None
        self._window: Any = None

    # ------------------------------------------------------------------ scenarios

    def _load_pool(self) -> tuple[Scenario, ...]:
        """The scenarios the configuration names (empty when every reset generates one)."""
        target = getattr(self.config, "scenario", None)
        if target is None:
            return ()
        pool = _load_targets(target)
        for sc in pool:
            self._check_fit(sc)
        return pool

    def _check_fit(self, scenario: Scenario) -> Scenario:
        """The scenario, if its boxes fit in ``max_boxes`` and its workspace in the observation bounds."""
        if len(scenario.objects) > self.config.max_boxes:
            raise ScenarioError(
                f"{scenario.name}: {len(scenario.objects)} boxes do not fit in max_boxes={self.config.max_boxes}"
                f" (make the environment with gym.make(..., max_boxes={len(scenario.objects)}) or more)"
            )
        if max(abs(v) for v in scenario.workspace.bounds) > POSITION_LIMIT:
            raise ScenarioError(
                f"{scenario.name}: workspace {list(scenario.workspace.bounds)} reaches beyond the observation bound"
                f" of {POSITION_LIMIT} m"
            )
        return scenario

    def _draw_scenario(self) -> Scenario:
        """The instance of a new episode, drawn from ``self.np_random`` when there is a choice."""
        if not self._pool:
            cfg = self.config
            assert isinstance(cfg, PushEnvConfig)
            return generate_scenario(self.np_random, cfg.generator, name="generated")
        if len(self._pool) == 1:
            return self._pool[0]
        return self._pool[int(self.np_random.integers(len(self._pool)))]

    def _scenario_option(self, value: Any) -> Scenario:
        if isinstance(value, Scenario):
            return value
        if isinstance(value, Mapping):
            return Scenario.from_dict(value, where="reset option 'scenario'")
        if isinstance(value, str):
            found = load_scenarios(value)
            return found[0] if len(found) == 1 else found[int(self.np_random.integers(len(found)))]
        raise ConfigError(
            f"reset option 'scenario': expected a target string, a Scenario or a mapping, got {type(value).__name__}"
        )

    # ------------------------------------------------------------------ access

    @property
    def world(self) -> PushWorld:
        """The push world of the current episode.

        Raises:
            gymnasium.error.ResetNeeded: Before the first ``reset``.
        """
        if self._world is None:
            raise gym.error.ResetNeeded("call reset() before using the world")
        return self._world

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (its start state)."""
        return self.world.scenario

    @property
    def raster(self) -> TopDownRaster | None:
        """What draws the pixel observations of the current episode; ``raster.view`` maps the world to the image.

        ``None`` for ``obs_type="state"`` and before the first ``reset``.
        """
        return self._raster

    def action_to_command(self, action: np.ndarray) -> tuple[float, float]:
        """Speed (m/s) and steering angle (rad) of a normalised action (clipped to ``[-1, 1]``).

        Raises:
            EnvArgumentError: The action is not two finite numbers (shape ``(2,)``).
        """
        a_speed, a_steer = _check_action(action)
        spec = self.world.spec
        a_speed = min(max(a_speed, -1.0), 1.0)
        a_steer = min(max(a_steer, -1.0), 1.0)
        speed = a_speed * (spec.speed_forward if a_speed >= 0.0 else spec.speed_reverse)
        return speed, a_steer * spec.steer_limit_free

    def command_to_action(self, speed: float, steer: float) -> np.ndarray:
        """The normalised action of a speed (m/s) and steering angle (rad), clipped to the action space."""
        spec = self.world.spec
        a_speed = speed / (spec.speed_forward if speed >= 0.0 else spec.speed_reverse)
        a = np.array([a_speed, steer / spec.steer_limit_free], dtype=np.float32)
        return np.clip(a, -1.0, 1.0)

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see the class docstring: Starting State)."""
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = [k for k in opts if k not in self.reset_options]
        if unknown:
            raise ConfigError(f"reset: unknown option {unknown[0]!r} (known options: {', '.join(self.reset_options)})")
        if "scenario" in opts:
            scenario = self._check_fit(self._scenario_option(opts["scenario"]).require_valid())
        else:
            scenario = self._check_fit(self._draw_scenario())
        cfg = self.config
        self._world = PushWorld(scenario, cfg.sim)
        if cfg.obs_type != "state":
            # One view per episode: the episode's workspace fit into the image.
            self._raster = TopDownRaster.for_scenario(scenario, cfg.observation_height, cfg.observation_width,
                                                      position_goals=cfg.goal_tol_yaw is None)  # fmt: skip
        self._symmetry = np.array([b.symmetry for b in scenario.objects])
        self._order = symmetry_order(self._symmetry)
        self._goal_vector = encode_goals(scenario.goal_poses(), self._symmetry, self.config.max_boxes).astype(
            np.float32
        )
        self.last_report = None
        obs = self._observation()
        errors = goal_errors(obs["achieved_goal"], obs["desired_goal"])
        info = self._info(None, self._at_goal(errors))
        if self.config.detailed_info:
            info.update(_details(errors, 0.0, 0.0))
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold one action for ``1 / control_hz`` seconds (see the class docstring).

        Raises:
            EnvArgumentError: The action is not two finite numbers (shape ``(2,)``); the world is unchanged.
        """
        world = self.world
        speed, steer = self.action_to_command(action)
        report = world.drive(speed, steer, self._dt)
        self.last_report = report
        obs = self._observation()
        achieved, desired = obs["achieved_goal"], obs["desired_goal"]
        # The goal errors are computed once for the info and the reward; a subclass that overrides
        # compute_reward gets its own reward.
        errors = goal_errors(achieved, desired)
        at = self._at_goal(errors)
        info = self._info(report, at)
        goal_term, failure_term = self._reward_terms(errors, at, info)
        if type(self).compute_reward is PushEnv.compute_reward:
            reward = float(_total(goal_term, failure_term))
        else:
            reward = float(self.compute_reward(achieved, desired, info))
        if self.config.detailed_info:
            info.update(_details(errors, float(goal_term), None if failure_term is None else float(failure_term)))
        terminated = bool(info["is_success"]) or (bool(info["failure"]) and self.config.terminate_on_failure)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray | float:
        """Reward of goal pairs ``(..., 5 * max_boxes)``, vectorised (see the class docstring: Rewards).

        Args:
            achieved_goal: Achieved goal vectors.
            desired_goal: Desired goal vectors (same leading shape).
            info: The step's info, a batch of infos (only ``failure`` is read), or ``{}`` when
                ``failure_penalty`` is 0.

        Returns:
            Rewards of the leading shape, a ``float`` for one pair (as ``step`` returns it); a reward of zero is
            ``0.0``, never ``-0.0``.

        Raises:
            EnvArgumentError: Goal vectors that are not ``5 * max_boxes`` long, or of different shapes; with a
                ``failure_penalty``, an info without ``failure``.
        """
        size = SLOT * self.config.max_boxes
        for name, goal in (("achieved_goal", achieved_goal), ("desired_goal", desired_goal)):
            shape = np.shape(goal)
            if not shape or shape[-1] != size:
                raise EnvArgumentError(
                    f"compute_reward: {name} must end in a dimension of {size} (5 values for each of max_boxes="
                    f"{self.config.max_boxes} slots), got shape {shape}"
                )
        if np.shape(achieved_goal) != np.shape(desired_goal):
            raise EnvArgumentError(
                f"compute_reward: achieved_goal and desired_goal must have the same shape, got"
                f" {np.shape(achieved_goal)} and {np.shape(desired_goal)}"
            )
        errors = goal_errors(achieved_goal, desired_goal)
        reward = self._reward(errors, self._at_goal(errors), info)
        return float(reward) if reward.ndim == 0 else reward

    def _at_goal(self, errors: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """Per slot 1.0 where the box is at its goal (:func:`~relopush_env.envs.goals.slots_at_goal`)."""
        cfg = self.config
        return at_goal_flags(errors, cfg.goal_tol_xy, cfg.goal_tol_yaw)

    def _reward(self, errors: tuple[np.ndarray, np.ndarray, np.ndarray], at: np.ndarray, info: Any) -> np.ndarray:
        return _total(*self._reward_terms(errors, at, info))

    def _reward_terms(
        self, errors: tuple[np.ndarray, np.ndarray, np.ndarray], at: np.ndarray, info: Any
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The goal term of the reward and the failure term (``None`` without a ``failure_penalty``)."""
        cfg = self.config
        dxy, dyaw, real = errors
        n_real = np.maximum(real.sum(axis=-1), 1.0)
        # Every term is 0.0 minus a cost, not the cost negated: the same bits for a nonzero cost, and 0.0 rather
        # than -0.0 for none (a delivered state, a step without failure), which prints and hashes as zero.
        if cfg.reward_type == "sparse":
            goal = 0.0 - ((1.0 - at) * real).sum(axis=-1) / n_real
        else:
            cost = dxy if cfg.goal_tol_yaw is None else dxy + cfg.dense_yaw_weight * dyaw
            goal = 0.0 - (cost * real).sum(axis=-1) / n_real
        if not cfg.failure_penalty:
            return np.asarray(goal, dtype=float), None
        return np.asarray(goal, dtype=float), 0.0 - cfg.failure_penalty * failure_flags(info, goal.shape, required=True)

    def render(self) -> np.ndarray | None:
        """The current frame (``rgb_array``), or draw it in the window (``human``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from relopush_env.render.world import FrameWindow, render_frame

        world = self.world
        frame = render_frame(world.scenario, world.robot_pose, world.box_poses(), scale=self.config.render_scale)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = FrameWindow("relopush", fps=self.config.control_hz)
        self._window.show(frame)
        return None

    def close(self) -> None:
        """Close the window of ``human`` rendering, if open."""
        if self._window is not None:
            self._window.close()
            self._window = None

    # ------------------------------------------------------------------ observation

    def _observation(self) -> dict[str, np.ndarray]:
        world = self.world
        n = world.n_boxes
        m = self.config.max_boxes
        pose = world.robot_pose
        speed, yaw_rate = world.robot_twist
        boxes, vel = world.box_states()
        ws = world.scenario.workspace
        obs = np.zeros(ROBOT_OBS + BOX_OBS * m)
        obs[:ROBOT_OBS] = (pose[0], pose[1], math.cos(pose[2]), math.sin(pose[2]), speed, yaw_rate,
                           ws.x_min, ws.y_min, ws.x_max, ws.y_max)  # fmt: skip
        # The goal encoding of encode_goals and the box centres in the robot frame of geometry.relative, with
        # the same numpy operations (so the same bits) and less overhead.
        achieved = np.zeros((m, SLOT))
        k_yaw = self._order * boxes[:, 2]
        achieved[:n, 0] = boxes[:, 0]
        achieved[:n, 1] = boxes[:, 1]
        achieved[:n, 2] = np.cos(k_yaw)
        achieved[:n, 3] = np.sin(k_yaw)
        achieved[:n, 4] = self._order
        slots = obs[ROBOT_OBS:].reshape(m, BOX_OBS)
        slots[:n, 0:4] = achieved[:n, 0:4]
        slots[:n, 4:6] = _robot_frame(pose, boxes)
        slots[:n, 6:9] = vel
        slots[:n, 9] = 1.0
        # Clipping only guards the declared bounds (a box knocked faster than SPEED_LIMIT); positions always fit.
        observation = obs.astype(np.float32)
        np.maximum(observation, self._obs_low, out=observation)
        np.minimum(observation, self._obs_high, out=observation)
        goals = {"achieved_goal": achieved.reshape(-1).astype(np.float32), "desired_goal": self._goal_vector.copy()}
        if self._raster is None:
            return {"observation": observation, **goals}
        seen = {"pixels": self._raster.draw(pose, boxes)}
        if self.config.obs_type == "pixels_agent_pos":
            seen["agent_pos"] = observation[:AGENT_OBS].copy()
        return {**seen, **goals}

    def _info(self, report: DriveReport | None, at: np.ndarray) -> dict[str, Any]:
        world = self.world
        n = world.n_boxes
        contacts = report.contacts if report is not None else None
        stop = report.stop if report is not None and report.stop is not None else ""
        return {
            "is_success": bool(at.all()),
            "failure": bool(stop),
            "stop": stop,
            "n_at_goal": int(at[:n].sum()),
            "n_boxes": n,
            "bumper_box": len(contacts.bumper_box) if contacts else 0,
            "body_box": len(contacts.body_box) if contacts else 0,
            "box_wall": len(contacts.box_wall) if contacts else 0,
            "box_box": len(contacts.box_box) if contacts else 0,
            "robot_wall": bool(contacts.robot_wall) if contacts else False,
            "scenario": world.scenario.name,
            "time": world.time,
        }


def _total(goal: np.ndarray, failure: np.ndarray | None) -> np.ndarray:
    """The reward of its terms (the goal term alone without a failure penalty, so its bits are the goal term's)."""
    return goal if failure is None else np.asarray(goal + failure, dtype=float)


def _details(
    errors: tuple[np.ndarray, np.ndarray, np.ndarray], goal_term: float, failure_term: float | None
) -> dict[str, Any]:
    """The ``detailed_info`` entries: per-slot goal errors and the reward terms.

    Padding slots hold zeros, as :func:`~relopush_env.envs.goals.goal_errors` gives them.
    """
    dxy, dyaw, _ = errors
    return {
        "goal_dist": np.asarray(dxy, dtype=np.float64),
        "goal_yaw_error": np.asarray(dyaw, dtype=np.float64),
        "reward_goal": goal_term,
        "reward_failure": 0.0 if failure_term is None else failure_term,
    }


def _check_action(action: Any) -> tuple[float, float]:
    """The two components of an action as floats.

    Raises:
        EnvArgumentError: Not of shape ``(2,)``, or a component that is not a finite number.
    """
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise EnvArgumentError(f"action must be two numbers (shape (2,)), got {action!r}") from None
    if a.shape != (2,):
        raise EnvArgumentError(f"action must have shape (2,) (speed, steering), got shape {a.shape}: {action!r}")
    a_speed, a_steer = float(a[0]), float(a[1])
    if not (math.isfinite(a_speed) and math.isfinite(a_steer)):
        raise EnvArgumentError(f"action must be finite, got {action!r}")
    return a_speed, a_steer


def _robot_frame(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The points in the robot frame: ``relative(pose, points)[:, :2]`` of :mod:`relopush_env.geometry`.

    The same operations on scalars, without the headings: numpy's sine and cosine and IEEE arithmetic give the
    same bits.
    """
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = float(np.cos(yaw)), float(np.sin(yaw))
    ix = -(c * x + s * y)
    iy = s * x - c * y
    iyaw = -yaw
    if not -math.pi < iyaw <= math.pi:
        iyaw = float(wrap_angle(iyaw))
    c, s = float(np.cos(iyaw)), float(np.sin(iyaw))
    out = np.empty((len(points), 2))
    out[:, 0] = ix + c * points[:, 0] - s * points[:, 1]
    out[:, 1] = iy + s * points[:, 0] + c * points[:, 1]
    return out
