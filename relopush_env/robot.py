"""The car-like robot: its specification (``configs/robot/*.yaml``) and simple-car kinematics.

The robot pose is the rear-axle centre (DESIGN section 2). Simple car: ``x' = v cos(yaw)``, ``y' = v sin(yaw)``,
``yaw' = v tan(delta) / L``; the minimum turning radius is ``L / tan(delta_max)``. The body is a rectangle from
``rear_overhang`` behind the rear axle to the flat front bumper ``front_overhang`` ahead of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.config import check_fields, check_range, load_config
from relopush_env.errors import ConfigError
from relopush_env.geometry import HALF_PI, FloatArray, Rect, wrap_angle


@dataclass(frozen=True)
class RobotSpec:
    """Geometry, steering limits and speeds of the car-like pusher. Lengths in metres, angles in radians.

    Attributes:
        name: Configuration name.
        wheelbase: Rear axle to front axle, ``L``.
        width: Body (and bumper) width.
        rear_overhang: Rear axle to the back of the body.
        front_overhang: Rear axle to the flat front bumper.
        steer_limit_free: Largest steering angle when driving without a box.
        steer_limit_push: Largest steering angle while pushing (keeps the pushed box stable).
        prepush_distance: Box centre to rear axle at the pre-push pose, for a box whose half extent along the
            push is ``nominal_box_half``; for other boxes the gap to the box face is kept.
        nominal_box_half: Half extent along the push of the box ``prepush_distance`` refers to (0.15 m box).
        speed_push: Driving speed while pushing, m/s.
        speed_forward: Forward driving speed without a box, m/s.
        speed_reverse: Reverse driving speed, m/s (positive).
    """

    name: str
    wheelbase: float
    width: float
    rear_overhang: float
    front_overhang: float
    steer_limit_free: float
    steer_limit_push: float
    prepush_distance: float
    nominal_box_half: float = 0.075
    speed_push: float = 0.28
    speed_forward: float = 0.35
    speed_reverse: float = 0.30

    def __post_init__(self) -> None:
        owner = f"robot {self.name!r}"
        check_fields(self, owner, ("wheelbase", "width", "rear_overhang", "front_overhang", "nominal_box_half",
                                   "speed_push", "speed_forward", "speed_reverse"), 0.0, open_low=True)  # fmt: skip
        # Steering limits in radians, below a quarter turn (the turning radius L / tan(delta) stays positive).
        check_fields(self, owner, ("steer_limit_free", "steer_limit_push"), 0.0, HALF_PI, open_low=True,
                     open_high=True)  # fmt: skip
        check_range(owner, "prepush_distance", self.prepush_distance, 0.0)
        if self.prepush_distance < self.front_overhang + self.nominal_box_half:
            raise ConfigError(
                f"{owner}: prepush_distance must be >= front_overhang + nominal_box_half ="
                f" {self.front_overhang + self.nominal_box_half:.4f} (else the pre-push pose is inside the box),"
                f" got {self.prepush_distance!r}"
            )

    @property
    def r_free(self) -> float:
        """Minimum turning radius without a box, ``L / tan(steer_limit_free)``, metres."""
        return self.wheelbase / math.tan(self.steer_limit_free)

    @property
    def r_push(self) -> float:
        """Minimum turning radius while pushing, ``L / tan(steer_limit_push)``, metres."""
        return self.wheelbase / math.tan(self.steer_limit_push)

    @property
    def length(self) -> float:
        """Body length, rear to bumper, metres."""
        return self.rear_overhang + self.front_overhang

    @property
    def footprint(self) -> Rect:
        """The body rectangle relative to the rear-axle pose."""
        return Rect(self.length, self.width, 0.5 * (self.front_overhang - self.rear_overhang))

    @property
    def prepush_gap(self) -> float:
        """Gap between the bumper and the box face at the pre-push pose, metres."""
        return self.prepush_distance - self.front_overhang - self.nominal_box_half

    def contact_offset(self, half_extent: float) -> float:
        """Box centre to rear axle when the bumper touches a box face ``half_extent`` from its centre, metres."""
        return self.front_overhang + half_extent

    def prepush_offset(self, half_extent: float) -> float:
        """Box centre to rear axle at the pre-push pose for a box of that half extent along the push, metres."""
        return self.contact_offset(half_extent) + self.prepush_gap


@cache
def _load_robot_spec(path: Path) -> RobotSpec:
    return load_config(RobotSpec, "robot", path)


def load_robot_spec(name_or_path: str | Path = "mushr") -> RobotSpec:
    """Load a robot specification by shipped name (``mushr``, ``mushr-icra``) or from a YAML file.

    Raises:
        ConfigError: Unknown name, malformed file, unknown key or wrong type.
    """
    from relopush_env.config import resolve_config

    return _load_robot_spec(resolve_config("robot", name_or_path).resolve())


def simple_car_step(pose: ArrayLike, speed: ArrayLike, steer: ArrayLike, wheelbase: float, dt: float) -> FloatArray:
    """Integrate the simple car exactly over ``dt`` at constant speed and steering.

    The rear axle moves on a circular arc of curvature ``tan(steer) / wheelbase`` (a straight line for zero
    steering), so the step is exact, not an Euler approximation.

    Args:
        pose: Rear-axle poses ``(..., 3)``.
        speed: Signed speeds, m/s (negative reverses).
        steer: Steering angles, radians.
        wheelbase: ``L``, metres.
        dt: Duration, seconds.

    Returns:
        Poses ``(..., 3)`` after ``dt``.
    """
    p = np.asarray(pose, dtype=float)
    ds = np.asarray(speed, dtype=float) * dt
    kappa = np.tan(np.asarray(steer, dtype=float)) / wheelbase
    dyaw = kappa * ds
    yaw = p[..., 2]
    small = np.abs(dyaw) < 1e-9
    safe = np.where(small, 1.0, dyaw)
    # Chord of the arc: ds * sinc-like factors, exact for any curvature.
    fx = np.where(small, np.cos(yaw + 0.5 * dyaw), (np.sin(yaw + dyaw) - np.sin(yaw)) / safe)
    fy = np.where(small, np.sin(yaw + 0.5 * dyaw), (np.cos(yaw) - np.cos(yaw + dyaw)) / safe)
    return np.stack([p[..., 0] + ds * fx, p[..., 1] + ds * fy, wrap_angle(yaw + dyaw)], axis=-1)
