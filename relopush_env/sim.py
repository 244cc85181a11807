"""The push world: a Pymunk 7 space with walls, sliding boxes and a car-like pusher (DESIGN section 6).

The only module of the project that touches Pymunk. Units are SI throughout (metres, kilograms, seconds); the
world is seen from above, so gravity enters only through floor friction.

**Bodies.** The workspace boundary is four thick static walls (``SimConfig.wall_thickness``) whose inner faces are
the boundary, so nothing tunnels. Each box is a dynamic rectangle of mass ``box_mass``. The car is a kinematic
body whose origin is the rear-axle centre, with one rectangular shape, the ``RobotSpec.footprint``; its front face,
``front_overhang`` ahead of the rear axle and as wide as the car, is the flat bumper.

**Driving.** :meth:`PushWorld.drive` takes a simple-car command (speed m/s, steering rad), clips it to the robot's
limits (speed in ``[-speed_reverse, speed_forward]``, steering within ``steer_limit_free``) and advances the
physics in fixed substeps of ``1 / physics_hz``. In every substep the next rear-axle pose is the exact arc of
:func:`relopush_env.robot.simple_car_step`, and the kinematic body gets the chord velocity that lands it there, so
the car follows the commanded simple-car motion exactly (to rounding) whatever it pushes: a kinematic body has
infinite mass. Two events stop the car for the rest of the command, and are reported:

* ``robot_wall``: the footprint at the next pose would leave the workspace; the car stays where it is, touching
  the boundary at most (a robot-wall contact reported by Pymunk counts too).
* ``jam``: the car squeezes a box. A kinematic car pressing a box against a wall (or against boxes that cannot
  give way) makes Pymunk resolve the overlap by pushing the box into the wall; the deepening contact is the
  symptom. The test, after every substep the car moved in: a box the car touches penetrates a wall deeper than
  ``jam_depth`` (1 mm), or any box contact is deeper than ``max_penetration`` (3 mm; chains of boxes). The car is
  then backed off along its recent path by that depth plus ``collision_slop`` and stops; the contact bias
  (``collision_bias``) pushes the box back out within a fraction of a second. Measured in the tests: a box driven
  into a wall at full speed overlaps it by at most about 3 mm for a moment, and by no more than the slop once
  the car has stopped for 0.5 s.

**Floor friction.** Each box is tied to the static body by a pivot joint at its centre and a gear joint, both with
``max_bias = 0`` (they only remove velocity, never correct position), whose impulse limits per substep are the
friction force and torque limits. For Coulomb friction with uniform pressure over the footprint (the box rests on
its whole face), the force limit of pure translation is ``f_max = mu m g`` and the torque limit of pure rotation
about the centre is ``tau_max = mu m g * rho``, with ``rho`` the mean distance of the footprint from its centre
(:func:`mean_distance_from_centre`; about 0.383 s for a square of side s), times ``floor_torque_scale``.

Force and torque are not independent, though: a box that slides while it turns about a far-away point (a box on
the bumper of a car driving an arc of radius R) feels almost the full force and almost no torque. Limiting force
and torque separately (``floor_model: decoupled``) resists every rotation with the full ``tau_max`` and makes the
box spin off the bumper on arcs the planner counts on (with ``tau_max = mu m g s / 3`` a 0.15 m box slid off within
0.5 s at r_push = 1.43 m). The default ``floor_model: limit_surface`` uses the ellipsoidal approximation of the
limit surface of quasi-static sliding (Lee and Cutkosky 1991; Howe and Cutkosky 1996): for the box twist
``(v, omega)`` of the last substep, with ``c = tau_max / f_max``, ::

    f = f_max * |v| / sqrt(|v|^2 + (c omega)^2),    tau = tau_max * c |omega| / sqrt(|v|^2 + (c omega)^2),

opposing the motion. A translating box gets ``f_max``, a spinning one ``tau_max``, and both are on the ellipse
``(f / f_max)^2 + (tau / tau_max)^2 = 1`` in between. A box at rest (``|v| + c |omega| < rest_speed``) gets both
full limits: static friction then holds any wrench inside the ellipse. A lone box therefore stops after
``v^2 / (2 mu g)`` when sliding and after ``omega^2 I / (2 tau_max)`` of rotation when spinning.

**Stable pushing.** With the box rigidly on the bumper of a car on an arc of radius R, its centre moves on a circle
about the turning centre, at an angle ``atan(d / R)`` to the car heading (``d`` = front overhang + half extent =
0.45 m). Floor friction opposes that velocity, so the bumper must supply a tangential force ``tan(atan(d / R)) = d /
R`` times the normal force: the box stays when ``bumper_friction > d / R`` (0.315 at r_push = 1.43 m, 0.445 at
r_free = 1.01 m), the torque the floor asks for being small and balanced by the shift of the normal force along the
face. Tests check the criterion both ways (0.27 loses the box at r_push, 0.37 keeps it). The default
``bumper_friction`` = 0.6 holds a 0.15 m box down to R = 0.7 m (measured), a margin for path trackers whose steering
overshoots; with 0.4 the sim would also reproduce why r_push exceeds r_free (the box holds at r_push and slides off
at r_free). Boxes long along the push need more: a 0.30 x 0.15 m box also needs the normal force to stay within its
0.15 m face, and slides off below R of about 1.25 m. The simple car changes curvature instantly, so every curvature
jump makes the box slip sideways a little before the bumper friction catches it: about 2.5 mm when entering an arc
at r_push and 6 mm when switching from left to right at 0.28 m/s (10 mm at 0.35 m/s). The test suite checks that a
quarter circle at r_push (left and right) and a straight push keep the box within 1 cm and 0.02 rad of the rigid-
attachment prediction (measured: 2 mm and 0.001 rad).

**State.** :meth:`PushWorld.snapshot` returns a :class:`SimState` (time, robot pose and twist, box poses and
velocities) that converts to a :class:`~relopush_env.scenario.Scenario` (:meth:`PushWorld.to_scenario`) and is
restored by rebuilding a world (:meth:`PushWorld.from_state`), never by pickling the space. A rebuilt world starts
with cold solver caches (Pymunk warm-starts contacts and joints from the previous substep), so its continuation
matches the original closely but not bit for bit; pickling or deep-copying a world does the same. Within one
world, and across worlds built from the same inputs, the simulation is deterministic.

**Speed.** A substep's cost is Chipmunk's solver, which runs ``iterations`` rounds over every contact and every
floor-friction joint, and the Python around it. Two measures cut both without changing a bit of the results (the
regression test ``tests/relopush_env/test_trajectory_hashes.py`` holds hashes of long runs recorded before them):

* *Dormant boxes.* A box no contact has touched yet is exactly at rest: velocity +0, joint impulses +0, no contact
  bias. Its two joints then compute zero impulses in every iteration and change nothing (the static body they
  pull on has no mass, so it stays at +0 velocity too), and joints of different boxes touch disjoint bodies, so
  their order in the solver does not matter either. Such a box's joints are taken out of the space while nothing
  can reach it: at the start of every :meth:`PushWorld.drive`, every untouched box whose bounding disc is within
  ``_NEAR`` of the disc the footprint can sweep in that command (rear-axle travel plus the footprint's reach), or
  of a touched box, keeps or gets its joints (the plan is kept while the car stays clear of the dormant boxes,
  and redone every ``_REPLAN`` of driving); during the command each moving touched box is watched against its
  distance to the dormant ones (its velocity times the substep plus ``_BIAS_STEP`` for the contact bias), and
  the boxes it could reach in the next substep are woken first. Collision detection is unchanged, since the
  shapes stay; a contact with a dormant box would be an internal error and raises. Removing a gear before its
  pivot and adding a pivot before its gear keeps Chipmunk's constraint array a sequence of (pivot, gear) pairs.
  A box that has been touched keeps its joints: its joint impulses need not be exactly zero once it has come to
  rest, and Pymunk does not expose them exactly.
* *Direct Chipmunk calls.* The per-substep loop, the contact callbacks and the state reads call Pymunk's Chipmunk
  bindings (``pymunk._chipmunk.lib``, one batched read of all bodies through ``pymunk.batch``) instead of the
  property layer, with the same arguments in the same order; the corner test against the walls runs only when a
  lower bound on the footprint's clearance (it moves at most ``|ds| + reach |dyaw|`` per substep) does not
  decide it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pymunk
import pymunk.batch
from numpy.typing import ArrayLike
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _cp

from relopush_env.config import check_fields, check_range, load_config
from relopush_env.errors import ConfigError
from relopush_env.geometry import FloatArray, wrap_angle
from relopush_env.robot import RobotSpec
from relopush_env.scenario.model import Scenario

# Pymunk collision types of the three kinds of shapes.
ROBOT = 1
BOX = 2
WALL = 3

FloorModel = Literal["limit_surface", "decoupled"]
StopReason = Literal["robot_wall", "jam"]
#: Substeps of pose history kept for backing off after a jam.
_HISTORY = 64
#: Body data read by PushWorld.box_states.
_BODY_FIELDS = (
    pymunk.batch.BodyFields.ANGLE
    | pymunk.batch.BodyFields.POSITION
    | pymunk.batch.BodyFields.VELOCITY
    | pymunk.batch.BodyFields.ANGULAR_VELOCITY
)
#: A bumper contact's normal is within 30 degrees of the heading.
_COS_30 = math.cos(math.radians(30.0))
#: Least gap between the bounding discs of a dormant box and of anything that may move, metres (module docstring,
#: Speed).
_NEAR = 0.05
#: Bound on how far a box moves in one substep beyond its velocity times the substep (the contact bias that
#: separates overlapping shapes moves a body by a small fraction of the overlap per substep), metres.
_BIAS_STEP = 0.02
#: Distance the car drives before the dormant boxes are planned again (when the last plan still holds), metres.
_REPLAN = 0.1


@dataclass(frozen=True)
class SimConfig:
    """Physical parameters of the push world (``configs/env/sim.yaml``). SI units.

    Attributes:
        physics_hz: Physics substeps per second (>= 100).
        box_mass: Mass of every box, kg.
        floor_friction: Box-floor Coulomb coefficient ``mu``.
        floor_model: ``limit_surface`` (force and torque coupled on an ellipse; default) or ``decoupled``
            (constant independent force and torque limits); see the module docstring.
        floor_torque_scale: Factor on the uniform-pressure torque limit ``mu m g rho``.
        bumper_friction: Robot-box Coulomb coefficient (bumper and body).
        box_friction: Box-box Coulomb coefficient.
        wall_friction: Box-wall Coulomb coefficient.
        gravity: Acceleration of gravity, m/s^2.
        iterations: Pymunk solver iterations per substep.
        collision_slop: Penetration Pymunk allows without correcting it, metres.
        collision_bias: Fraction of an overlap Pymunk leaves uncorrected after one second (Pymunk's default,
            0.0018, is tuned for 60 Hz; a smaller value pushes a squeezed box back out faster).
        wall_thickness: Thickness of the static walls outside the workspace, metres.
        jam_depth: Penetration into a wall of a box the car touches beyond which the car squeezes it, metres.
        max_penetration: Penetration of any box contact beyond which the car squeezes a box (through other
            boxes), metres; must exceed the first-impact depth ``speed * dt`` of a box hit at full speed.
        rest_speed: Twist magnitude ``|v| + c |omega|`` below which a box counts as at rest (static friction), m/s.
    """

    physics_hz: float = 200.0
    box_mass: float = 0.5
    floor_friction: float = 0.4
    floor_model: FloorModel = "limit_surface"
    floor_torque_scale: float = 1.0
    bumper_friction: float = 0.6
    box_friction: float = 0.4
    wall_friction: float = 0.3
    gravity: float = 9.81
    iterations: int = 20
    collision_slop: float = 0.0005
    collision_bias: float = 1e-6
    wall_thickness: float = 1.0
    jam_depth: float = 0.001
    max_penetration: float = 0.003
    rest_speed: float = 1e-4

    def __post_init__(self) -> None:
        check_range("sim", "physics_hz", self.physics_hz, 100.0)
        check_fields(self, "sim", ("box_mass", "gravity", "wall_thickness", "jam_depth", "max_penetration",
                                   "rest_speed"), 0.0, open_low=True)  # fmt: skip
        check_fields(self, "sim", ("floor_friction", "floor_torque_scale", "bumper_friction", "box_friction",
                                   "wall_friction", "collision_slop"), 0.0)  # fmt: skip
        check_range("sim", "collision_bias", self.collision_bias, 0.0, 1.0, open_low=True, open_high=True)
        check_range("sim", "iterations", self.iterations, 1, integer=True)
        for key in ("jam_depth", "max_penetration"):
            if self.collision_slop >= getattr(self, key):
                raise ConfigError(
                    f"sim: collision_slop ({self.collision_slop!r}) must be below {key} ({getattr(self, key)!r})"
                )

    @property
    def dt(self) -> float:
        """Duration of one physics substep, seconds."""
        return 1.0 / self.physics_hz


def load_sim_config(name_or_path: str = "sim", **overrides: Any) -> SimConfig:
    """Load a :class:`SimConfig` from ``configs/env/<name>.yaml`` or a YAML file, with key overrides.

    Raises:
        ConfigError: Missing file, unknown key, or a bad value (named).
    """
    return load_config(SimConfig, "env", name_or_path, **overrides)


def mean_distance_from_centre(length: float, width: float) -> float:
    """Mean distance of the points of a ``length x width`` rectangle from its centre, metres.

    The torque arm of sliding friction under uniform pressure for a rotation about the centre. Closed form of
    ``(1 / (p q)) * integral over [0, p] x [0, q] of sqrt(x^2 + y^2)`` with ``p, q`` the half sides:
    ``(2 p q d + p^3 ln((q + d) / p) + q^3 ln((p + d) / q)) / (6 p q)``, ``d = sqrt(p^2 + q^2)``; 0.3826 s for a
    square of side s.
    """
    p, q = 0.5 * length, 0.5 * width
    d = math.hypot(p, q)
    return (2.0 * p * q * d + p**3 * math.log((q + d) / p) + q**3 * math.log((p + d) / q)) / (6.0 * p * q)


@dataclass(frozen=True, eq=False)
class SimState:
    """A snapshot of the world (read-only arrays).

    Attributes:
        time: Simulated time since the world was built (plus the time of the state it was restored from), s.
        robot_pose: Rear-axle pose ``(3,)``: x, y (m), yaw (rad).
        robot_twist: Signed speed (m/s) and yaw rate (rad/s) of the last substep ``(2,)``.
        box_poses: Box centre poses ``(n, 3)`` in scenario order.
        box_velocities: Box velocities ``(n, 3)``: vx, vy (m/s), angular velocity (rad/s).
    """

    time: float
    robot_pose: FloatArray
    robot_twist: FloatArray
    box_poses: FloatArray
    box_velocities: FloatArray


@dataclass(frozen=True)
class Contacts:
    """Contacts seen during one :meth:`PushWorld.drive` call (any substep); box indices in scenario order.

    Attributes:
        bumper_box: Boxes touching the bumper (robot contact on its front face, normal along the heading).
        body_box: Boxes touching any other part of the car.
        robot_wall: Whether the car touched (or was stopped at) the workspace boundary.
        box_wall: Boxes touching a wall.
        box_box: Touching box pairs ``(i, j)`` with ``i < j``.
        max_depth: Deepest box contact penetration seen, metres (0 when there was none).
    """

    bumper_box: tuple[int, ...] = ()
    body_box: tuple[int, ...] = ()
    robot_wall: bool = False
    box_wall: tuple[int, ...] = ()
    box_box: tuple[tuple[int, int], ...] = ()
    max_depth: float = 0.0


@dataclass(frozen=True)
class DriveReport:
    """What one :meth:`PushWorld.drive` call did.

    Attributes:
        contacts: The contacts seen.
        stop: Why the car stopped before the end of the command (``robot_wall`` or ``jam``), else ``None``.
        speed: The applied speed after clipping, m/s.
        steer: The applied steering angle after clipping, rad.
        distance: Signed distance driven by the rear axle, metres.
        substeps: Physics substeps run.
    """

    contacts: Contacts
    stop: StopReason | None
    speed: float
    steer: float
    distance: float
    substeps: int


@dataclass
class _Recorder:
    """Contact bookkeeping filled by the Pymunk callbacks during one drive call."""

    bumper_box: set[int] = field(default_factory=set)
    body_box: set[int] = field(default_factory=set)
    robot_wall: bool = False
    box_wall: set[int] = field(default_factory=set)
    box_box: set[tuple[int, int]] = field(default_factory=set)
    max_depth: float = 0.0
    substep_depth: float = 0.0
    substep_touched: set[int] = field(default_factory=set)
    substep_wall: dict[int, float] = field(default_factory=dict)
    active: set[int] = field(default_factory=set)
    #: A box whose joints were out of the solver was touched (a broken invariant; -1 when none).
    dormant_touched: int = -1

    def squeezed(self, jam_depth: float) -> bool:
        """Whether a box the car touched in this substep is pressed into a wall deeper than ``jam_depth``."""
        wall = self.substep_wall
        return any(wall.get(i, 0.0) > jam_depth for i in self.substep_touched)

    def clear(self) -> None:
        self.bumper_box.clear()
        self.body_box.clear()
        self.robot_wall = False
        self.box_wall.clear()
        self.box_box.clear()
        self.max_depth = 0.0

    def freeze(self) -> Contacts:
        return Contacts(
            tuple(sorted(self.bumper_box)),
            tuple(sorted(self.body_box)),
            self.robot_wall,
            tuple(sorted(self.box_wall)),
            tuple(sorted(self.box_box)),
            self.max_depth,
        )


class PushWorld:
    """A Pymunk push world built from a scenario.

    Args:
        scenario: Workspace, robot start (pose and specification) and boxes (poses and sizes).
        config: Physical parameters (default: ``configs/env/sim.yaml``).

    Example:
        >>> world = PushWorld(load_scenario("boss-8#0"))
        >>> report = world.drive(0.28, 0.0, 0.1)  # 0.1 s straight ahead at 0.28 m/s
        >>> world.snapshot().robot_pose
    """

    def __init__(self, scenario: Scenario, config: SimConfig | None = None) -> None:
        self.scenario = scenario
        self.config = config if config is not None else load_sim_config()
        self.spec: RobotSpec = scenario.robot_spec
        cfg = self.config
        impact = max(self.spec.speed_forward, self.spec.speed_reverse) * cfg.dt + cfg.collision_slop
        if cfg.max_penetration <= impact:
            raise ConfigError(
                f"sim: max_penetration {cfg.max_penetration!r} m must exceed the first-impact depth {impact:.4f} m"
                f" of a box hit at full speed (top speed / physics_hz {cfg.physics_hz!r} + collision_slop)"
            )
        self._dt = cfg.dt
        self._substeps = 0
        self._time0 = 0.0
        self._pose = np.asarray(scenario.robot.pose, dtype=float).copy()
        self._twist = (0.0, 0.0)
        self._rec = _Recorder()
        # Recent rear-axle poses, to back the car off after a jam.
        self._history: deque[tuple[float, float, float]] = deque(maxlen=_HISTORY)
        ws = scenario.workspace
        self._bounds = (ws.x_min, ws.y_min, ws.x_max, ws.y_max)
        self._robot_corners = tuple((float(x), float(y)) for x, y in self.spec.footprint.local_corners())
        # Farthest footprint point from the rear axle (plus rounding slack): the footprint lies in this disc.
        self._reach = max(math.hypot(x, y) for x, y in self._robot_corners) + 1e-9
        self._bumper_face = self.spec.front_overhang - 0.01
        self._limit_surface = cfg.floor_model == "limit_surface"

        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        space.iterations = cfg.iterations
        space.collision_slop = cfg.collision_slop
        space.collision_bias = cfg.collision_bias
        # Pin the contact solver (Pymunk 7.4 warns that its default may change): reproducible numbers.
        space.solver_mode = pymunk.SolverMode.BASELINE
        self.space = space
        self._add_walls()
        self._add_robot()
        self._boxes: list[pymunk.Body] = []
        self._pivots: list[pymunk.PivotJoint] = []
        self._gears: list[pymunk.GearJoint] = []
        self._f_max: list[float] = []
        self._tau_max: list[float] = []
        self._arm: list[float] = []
        self._radius: list[float] = []
        self._shape_index: dict[Any, int] = {}
        for i, box in enumerate(scenario.objects):
            self._add_box(i, box.pose, box.size)
        # Boxes no contact has touched yet, at rest where the scenario put them (module docstring, Speed).
        self._untouched = set(range(len(self._boxes)))
        self._centre = [(float(b.pose.x), float(b.pose.y)) for b in scenario.objects]
        self._dormant: set[int] = set()
        self._budget: dict[int, tuple[float, float, float]] = {}
        self._plan = (0.0, 0.0, -math.inf)  # no plan yet
        self._bind_chipmunk()
        self._install_callbacks()

    # ------------------------------------------------------------------ construction

    def _add_walls(self) -> None:
        x0, y0, x1, y1 = self._bounds
        t = self.config.wall_thickness
        static = self.space.static_body
        # Each wall overlaps its neighbours at the corners, so a box pressed into a corner meets solid walls.
        rects = (
            (x0 - t, y0 - t, x1 + t, y0),
            (x0 - t, y1, x1 + t, y1 + t),
            (x0 - t, y0 - t, x0, y1 + t),
            (x1, y0 - t, x1 + t, y1 + t),
        )
        for ax, ay, bx, by in rects:
            wall = pymunk.Poly(static, [(ax, ay), (bx, ay), (bx, by), (ax, by)])
            wall.collision_type = WALL
            wall.friction = self.config.wall_friction
            wall.elasticity = 0.0
            self.space.add(wall)

    def _add_robot(self) -> None:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (float(self._pose[0]), float(self._pose[1]))
        body.angle = float(self._pose[2])
        shape = pymunk.Poly(body, list(self._robot_corners))
        shape.collision_type = ROBOT
        shape.elasticity = 0.0
        shape.friction = self.config.bumper_friction
        self.space.add(body, shape)
        self._robot = body

    def _add_box(self, index: int, pose: ArrayLike, size: tuple[float, float]) -> None:
        cfg = self.config
        p = np.asarray(pose, dtype=float)
        body = pymunk.Body(cfg.box_mass, pymunk.moment_for_box(cfg.box_mass, size))
        body.position = (float(p[0]), float(p[1]))
        body.angle = float(p[2])
        shape = pymunk.Poly.create_box(body, size)
        shape.collision_type = BOX
        shape.elasticity = 0.0
        shape.friction = math.sqrt(cfg.box_friction)  # Pymunk multiplies the two shapes' coefficients.
        static = self.space.static_body
        pivot = pymunk.PivotJoint(static, body, (float(p[0]), float(p[1])), (0.0, 0.0))
        gear = pymunk.GearJoint(static, body, 0.0, 1.0)
        f_max = cfg.floor_friction * cfg.box_mass * cfg.gravity
        tau_max = f_max * cfg.floor_torque_scale * mean_distance_from_centre(*size)
        for joint, limit in ((pivot, f_max), (gear, tau_max)):
            joint.max_bias = 0.0
            joint.max_force = limit
        self.space.add(body, shape, pivot, gear)
        self._boxes.append(body)
        self._shape_index[shape._shape] = index
        self._pivots.append(pivot)
        self._gears.append(gear)
        self._f_max.append(f_max)
        self._tau_max.append(tau_max)
        self._arm.append(tau_max / f_max if f_max > 0.0 else 0.0)
        # The box lies in the disc of its half diagonal about its centre, whatever its heading.
        self._radius.append(0.5 * math.hypot(*size) + 1e-9)
        self._rec.active.add(index)

    def _bind_chipmunk(self) -> None:
        """Keep the Chipmunk handles the per-substep loop calls directly (module docstring, Speed)."""
        self._cp_space = self.space._space
        self._cp_robot = self._robot._body
        self._cp_boxes = [b._body for b in self._boxes]
        self._cp_pivots = [j._constraint for j in self._pivots]
        self._cp_gears = [j._constraint for j in self._gears]
        self._batch = pymunk.batch.Buffer()
        self._shape_a = _ffi.new("cpShape *[1]")
        self._shape_b = _ffi.new("cpShape *[1]")

    def _install_callbacks(self) -> None:
        self.space.on_collision(ROBOT, BOX, pre_solve=self._robot_box)
        self.space.on_collision(ROBOT, WALL, pre_solve=self._robot_wall)
        self.space.on_collision(BOX, WALL, pre_solve=self._box_wall)
        self.space.on_collision(BOX, BOX, pre_solve=self._box_box)

    # ------------------------------------------------------------------ contact callbacks

    def _touch(self, i: int) -> None:
        """Record that box ``i`` is in contact in this substep."""
        rec = self._rec
        rec.active.add(i)
        if i in self._untouched:
            self._untouched.discard(i)
            if i in self._dormant:
                rec.dormant_touched = i

    def _robot_box(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        arb = arbiter._arbiter
        _cp.cpArbiterSetFriction(arb, self.config.bumper_friction)
        _cp.cpArbiterGetShapes(arb, self._shape_a, self._shape_b)
        i = self._shape_index[self._shape_b[0]]
        points = _cp.cpArbiterGetContactPointSet(arb)
        rec = self._rec
        rec.substep_depth = max(rec.substep_depth, _depth(points))
        rec.substep_touched.add(i)
        self._touch(i)
        # Bumper contact: the contact normal (robot -> box) points forward and every contact point lies on
        # the front face; anything else touches the sides, the rear or a front corner from the side.
        robot = self._cp_robot
        yaw = _cp.cpBodyGetAngle(robot)
        c, s = math.cos(yaw), math.sin(yaw)
        origin = _cp.cpBodyGetPosition(robot)
        px, py = origin.x, origin.y
        n = points.normal
        face = self._bumper_face
        on_face = all(
            (pt.pointA.x - px) * c + (pt.pointA.y - py) * s > face
            for pt in (points.points[0], points.points[1])[: 1 if points.count == 1 else 2]
        )
        if on_face and n.x * c + n.y * s > _COS_30:
            rec.bumper_box.add(i)
        else:
            rec.body_box.add(i)

    def _robot_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self._rec.robot_wall = True
        _cp.cpArbiterSetProcessCollision(arbiter._arbiter, False)

    def _box_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        arb = arbiter._arbiter
        _cp.cpArbiterSetFriction(arb, self.config.wall_friction)
        _cp.cpArbiterGetShapes(arb, self._shape_a, self._shape_b)
        i = self._shape_index[self._shape_a[0]]
        depth = _depth(_cp.cpArbiterGetContactPointSet(arb))
        rec = self._rec
        rec.substep_depth = max(rec.substep_depth, depth)
        rec.substep_wall[i] = max(rec.substep_wall.get(i, 0.0), depth)
        rec.box_wall.add(i)
        self._touch(i)

    def _box_box(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        arb = arbiter._arbiter
        _cp.cpArbiterSetFriction(arb, self.config.box_friction)
        _cp.cpArbiterGetShapes(arb, self._shape_a, self._shape_b)
        i, j = self._shape_index[self._shape_a[0]], self._shape_index[self._shape_b[0]]
        rec = self._rec
        rec.substep_depth = max(rec.substep_depth, _depth(_cp.cpArbiterGetContactPointSet(arb)))
        rec.box_box.add((min(i, j), max(i, j)))
        self._touch(i)
        self._touch(j)

    # ------------------------------------------------------------------ copies

    def __reduce__(self) -> tuple[Any, ...]:
        # Pickling (and deep copies) rebuild the world from a snapshot, like from_state: the Chipmunk space and
        # its solver caches are not copied (module docstring, State).
        return (_restore_world, (self.scenario, self.snapshot(), self.config))

    @classmethod
    def from_state(cls, scenario: Scenario, state: SimState, config: SimConfig | None = None) -> PushWorld:
        """Rebuild a world from a snapshot of a world of the same scenario (poses, velocities and time).

        Raises:
            ConfigError: The snapshot's box count does not match the scenario.
        """
        n = len(scenario.objects)
        if state.box_poses.shape != (n, 3) or state.box_velocities.shape != (n, 3):
            raise ConfigError(f"sim: snapshot has {len(state.box_poses)} boxes, scenario {scenario.name!r} has {n}")
        world = cls(scenario.with_state(state.box_poses, state.robot_pose), config)
        world._pose = np.asarray(state.robot_pose, dtype=float).copy()
        world._robot.position = (float(world._pose[0]), float(world._pose[1]))
        world._robot.angle = float(world._pose[2])
        world._twist = (float(state.robot_twist[0]), float(state.robot_twist[1]))
        for i, (body, vel) in enumerate(zip(world._boxes, np.asarray(state.box_velocities, dtype=float), strict=True)):
            body.velocity = (float(vel[0]), float(vel[1]))
            body.angular_velocity = float(vel[2])
            if vel.any():
                world._untouched.discard(i)
        world._time0 = float(state.time)
        return world

    # ------------------------------------------------------------------ state

    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return self._time0 + self._substeps * self._dt

    @property
    def n_boxes(self) -> int:
        """Number of boxes."""
        return len(self._boxes)

    @property
    def robot_pose(self) -> FloatArray:
        """Rear-axle pose ``(3,)`` (a copy)."""
        return self._pose.copy()

    @property
    def robot_twist(self) -> tuple[float, float]:
        """Signed speed (m/s) and yaw rate (rad/s) of the last substep."""
        return self._twist

    def box_poses(self) -> FloatArray:
        """Box centre poses ``(n, 3)``, yaw wrapped to (-pi, pi]."""
        return self.box_states()[0]

    def box_velocities(self) -> FloatArray:
        """Box velocities ``(n, 3)``: vx, vy (m/s), angular velocity (rad/s)."""
        return self.box_states()[1]

    def box_states(self) -> tuple[FloatArray, FloatArray]:
        """:meth:`box_poses` and :meth:`box_velocities` (read in one call to Chipmunk)."""
        buffer = self._batch
        buffer.clear()
        pymunk.batch.get_space_bodies(self.space, _BODY_FIELDS, buffer)
        # Records [angle, x, y, vx, vy, omega] in Chipmunk's order of the bodies: the robot, then the boxes.
        rows = np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(-1, 6)[1 : 1 + len(self._boxes)]
        poses = rows.take((1, 2, 0), axis=1)
        if not all(-math.pi < yaw <= math.pi for yaw in rows[:, 0].tolist()):
            poses[:, 2] = wrap_angle(poses[:, 2])  # which leaves wrapped angles as they are
        return poses, rows[:, 3:].copy()

    def snapshot(self) -> SimState:
        """The current state as a :class:`SimState` (read-only arrays)."""
        arrays = [self._pose.copy(), np.array(self._twist), self.box_poses(), self.box_velocities()]
        for a in arrays:
            a.setflags(write=False)
        return SimState(self.time, *arrays)

    def to_scenario(self, name: str | None = None) -> Scenario:
        """The scenario with the current box and robot poses (goals unchanged)."""
        return self.scenario.with_state(self.box_poses(), self._pose, name=name)

    # ------------------------------------------------------------------ stepping

    def clip_command(self, speed: float, steer: float) -> tuple[float, float]:
        """The command actually applied: speed in ``[-speed_reverse, speed_forward]``, steering in the free limit."""
        s = self.spec
        v = min(max(float(speed), -s.speed_reverse), s.speed_forward)
        d = min(max(float(steer), -s.steer_limit_free), s.steer_limit_free)
        return v, d

    def drive(self, speed: float, steer: float, duration: float) -> DriveReport:
        """Drive the car with a constant simple-car command for ``duration`` seconds.

        Args:
            speed: Signed speed, m/s (clipped to the robot's limits; negative reverses).
            steer: Steering angle, rad (clipped to ``steer_limit_free``; positive turns left).
            duration: A whole number of physics substeps, seconds.

        Returns:
            The contacts, the stop reason if the car was stopped (``robot_wall``, ``jam``), the applied command.

        Raises:
            ConfigError: A value is not a finite number, or ``duration`` is negative or not a whole number of
                substeps; the world is left unchanged.
        """
        speed, steer, duration = (_finite(name, value) for name, value in
                                  (("speed", speed), ("steer", steer), ("duration", duration)))  # fmt: skip
        n_float = duration * self.config.physics_hz
        n = round(n_float)
        if n < 0 or abs(n - n_float) > 1e-6:
            raise ConfigError(
                f"sim: duration {duration!r} s is not a whole number of physics substeps (physics_hz="
                f"{self.config.physics_hz!r})"
            )
        v, delta = self.clip_command(speed, steer)
        cfg = self.config
        dt = self._dt
        kappa = math.tan(delta) / self.spec.wheelbase
        ds = v * dt
        dyaw = kappa * ds
        rec = self._rec
        rec.clear()
        history = self._history
        robot = self._cp_robot
        space = self._cp_space
        set_velocity, set_spin = _cp.cpBodySetVelocity, _cp.cpBodySetAngularVelocity
        set_position, set_angle = _cp.cpBodySetPosition, _cp.cpBodySetAngle
        step = _cp.cpSpaceStep
        max_penetration, jam_depth = cfg.max_penetration, cfg.jam_depth
        pose = (float(self._pose[0]), float(self._pose[1]), float(self._pose[2]))
        if self._untouched and not self._plan_holds(pose, abs(ds) * n):
            self._plan_dormancy(pose, abs(ds) * n)
        stop: StopReason | None = None
        travelled = 0.0
        moving = ds != 0.0
        turning = abs(dyaw) >= 1e-9
        spin = dyaw / dt
        # sin and cos of the current heading: the arc of a substep needs those of its start and end heading, and
        # the end heading (yaw + dyaw) is the next substep's start heading, bit for bit.
        sin0 = math.sin(pose[2]) if moving and turning else 0.0
        cos0 = math.cos(pose[2]) if moving and turning else 0.0
        # A lower bound on the footprint's distance to the walls (the corners move at most |ds| + reach |dyaw|
        # per substep); the exact corner test runs only when the bound does not decide (-1: unknown).
        clearance = -1.0
        per_substep = abs(ds) + self._reach * abs(dyaw) + 1e-12
        robot_still = False
        substeps = 0
        for _ in range(n):
            if moving:
                x, y, yaw = pose
                if turning:
                    # The exact simple-car arc (scalar relopush_env.robot.simple_car_step), with the sine and
                    # cosine of the start heading carried over.
                    yaw1 = yaw + dyaw
                    sin1, cos1 = math.sin(yaw1), math.cos(yaw1)
                    nxt = (x + ds * (sin1 - sin0) / dyaw, y + ds * (cos0 - cos1) / dyaw, yaw1)
                else:
                    nxt = (x + ds * math.cos(yaw + 0.5 * dyaw), y + ds * math.sin(yaw + 0.5 * dyaw), yaw + dyaw)
                if clearance > per_substep:
                    clearance -= per_substep
                else:
                    clearance = self._wall_clearance(nxt)
                    if clearance < 0.0:
                        stop = "robot_wall"
                        rec.robot_wall = True
                        moving = False
            if moving:
                set_velocity(robot, ((nxt[0] - pose[0]) / dt, (nxt[1] - pose[1]) / dt))
                set_spin(robot, spin)
            elif not robot_still:
                # A kinematic body keeps its velocity: zero it once.
                set_velocity(robot, (0.0, 0.0))
                set_spin(robot, 0.0)
                robot_still = True
            if rec.active and (self._limit_surface or self._dormant):
                self._update_floor_friction()
            rec.substep_depth = 0.0
            if rec.substep_touched:
                rec.substep_touched.clear()
            if rec.substep_wall:
                rec.substep_wall.clear()
            step(space, dt)
            substeps += 1
            if rec.dormant_touched >= 0:
                raise RuntimeError(f"sim: internal error: box {rec.dormant_touched} was touched out of the solver")
            depth = rec.substep_depth
            if depth > rec.max_depth:
                rec.max_depth = depth
            if moving and (depth > max_penetration or (rec.substep_touched and rec.squeezed(jam_depth))):
                # The car is squeezing a box (module docstring): back it off along its recent path far enough for
                # the contact bias to push the box out, and stop.
                stop = "jam"
                moving = False
                back = depth + cfg.collision_slop
                earlier, gone = pose, 0.0
                while history and gone < back:
                    before = history.pop()
                    gone += math.hypot(earlier[0] - before[0], earlier[1] - before[1])
                    earlier = before
                travelled -= math.copysign(gone, ds)
                pose = earlier
                if self._dormant:
                    self._plan_dormancy(pose, 0.0)
            elif moving:
                history.append(pose)
                pose = nxt
                travelled += ds
                if turning:
                    sin0, cos0 = sin1, cos1
            # Keep the body exactly on the simple-car pose (no drift from the chord-velocity integration).
            set_position(robot, (pose[0], pose[1]))
            set_angle(robot, pose[2])
        self._substeps += substeps
        self._twist = (v, v * kappa) if stop is None and n > 0 else (0.0, 0.0)
        yaw = pose[2]
        if not -math.pi < yaw <= math.pi:
            yaw = float(wrap_angle(yaw))
            set_angle(robot, yaw)
        self._pose[:] = (pose[0], pose[1], yaw)
        return DriveReport(rec.freeze(), stop, v, delta, travelled, n)

    def _wall_clearance(self, pose: tuple[float, float, float]) -> float:
        """Least distance of the footprint corners at ``pose`` to the workspace boundary, metres (negative outside).

        Computed from the same corner coordinates as the inside test it replaces, so ``>= 0`` exactly when no
        corner is beyond a wall.
        """
        x0, y0, x1, y1 = self._bounds
        x, y = pose[0], pose[1]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        least = math.inf
        for lx, ly in self._robot_corners:
            cx = x + c * lx - s * ly
            cy = y + s * lx + c * ly
            least = min(least, cx - x0, x1 - cx, cy - y0, y1 - cy)
        return least

    def _update_floor_friction(self) -> None:
        """Set the floor-friction limits of every box in motion from its twist (module docstring).

        Also watches the moving boxes that could reach a dormant box.
        """
        cfg = self.config
        rec = self._rec
        watch = bool(self._dormant)
        limit_surface = self._limit_surface
        rest_speed = cfg.rest_speed
        set_limit = _cp.cpConstraintSetMaxForce
        still: list[int] = []
        for i in rec.active:
            body = self._cp_boxes[i]
            vel = _cp.cpBodyGetVelocity(body)
            vx, vy = vel.x, vel.y
            v = math.hypot(vx, vy)
            if watch and i not in self._untouched:
                self._watch(i, body, v)
            if not limit_surface:
                continue
            w = _cp.cpBodyGetAngularVelocity(body)
            cw = self._arm[i] * abs(w)
            norm = math.hypot(v, cw)
            if v + cw < rest_speed:
                set_limit(self._cp_pivots[i], self._f_max[i])
                set_limit(self._cp_gears[i], self._tau_max[i])
                still.append(i)
            else:
                set_limit(self._cp_pivots[i], self._f_max[i] * v / norm)
                set_limit(self._cp_gears[i], self._tau_max[i] * cw / norm)
        # A box at rest with full static limits stays so until a contact touches it (the callbacks re-activate it).
        for i in still:
            rec.active.discard(i)

    # ------------------------------------------------------------------ dormant boxes (module docstring, Speed)

    def _plan_dormancy(self, pose: tuple[float, float, float], travel: float) -> None:
        """Take out of the solver the joints of every untouched box nothing can reach in this command.

        The joints of the other untouched boxes are put back.

        Args:
            pose: Rear-axle pose the car starts from.
            travel: Distance the rear axle drives at most, metres (the footprint stays in the disc of radius
                ``reach + travel`` about the start).
        """
        x, y = pose[0], pose[1]
        reach = self._reach + travel + _NEAR
        touched = [(i, p.x, p.y) for i in range(len(self._boxes)) if i not in self._untouched
                   for p in (_cp.cpBodyGetPosition(self._cp_boxes[i]),)]  # fmt: skip
        for d in sorted(self._untouched):
            cx, cy = self._centre[d]
            rd = self._radius[d]
            near = math.hypot(cx - x, cy - y) <= reach + rd
            if not near:
                for i, bx, by in touched:
                    if math.hypot(cx - bx, cy - by) - self._radius[i] - rd < _NEAR:
                        near = True
                        break
            if near and d in self._dormant:
                self._wake(d)
            elif not near and d not in self._dormant:
                self._dormant.add(d)
                # Gear first, then pivot: Chipmunk moves the last constraint into a removed one's slot, so the
                # array stays a sequence of (pivot, gear) pairs.
                self.space.remove(self._gears[d], self._pivots[d])
        self._budget.clear()
        # How far the car may drive from here before a dormant box could come within reach of it.
        gap = min((math.hypot(self._centre[d][0] - x, self._centre[d][1] - y) - self._radius[d]
                   for d in self._dormant), default=math.inf)  # fmt: skip
        self._plan = (x, y, gap - self._reach - _NEAR)

    def _plan_holds(self, pose: tuple[float, float, float], travel: float) -> bool:
        """Whether the last dormancy plan still keeps every dormant box out of the car's reach in this command.

        The plan is also redone after ``_REPLAN`` metres, to let boxes left behind fall dormant.
        """
        x0, y0, margin = self._plan
        moved = math.hypot(pose[0] - x0, pose[1] - y0)
        return moved < _REPLAN and moved + travel < margin

    def _wake(self, d: int) -> None:
        self._dormant.discard(d)
        self.space.add(self._pivots[d], self._gears[d])

    def _watch(self, i: int, body: Any, speed: float) -> None:
        """Wake the dormant boxes a moving touched box could reach in the next substep."""
        p = _cp.cpBodyGetPosition(body)
        x, y = p.x, p.y
        step = speed * self._dt + _BIAS_STEP
        ref = self._budget.get(i)
        if ref is not None and math.hypot(x - ref[0], y - ref[1]) + step < ref[2]:
            return
        # Its budget: the least gap to a dormant box, after waking those within the next substep's reach.
        gap = math.inf
        ri = self._radius[i]
        for d in sorted(self._dormant):
            cx, cy = self._centre[d]
            g = math.hypot(cx - x, cy - y) - ri - self._radius[d]
            if g < _NEAR + step:
                self._wake(d)
            else:
                gap = min(gap, g)
        self._budget[i] = (x, y, gap)


def _restore_world(scenario: Scenario, state: SimState, config: SimConfig) -> PushWorld:
    return PushWorld.from_state(scenario, state, config)


def _finite(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise ConfigError(f"sim: drive {name} must be a finite number, got {value!r}")
    return number


def _depth(points: Any) -> float:
    """Deepest penetration of a Chipmunk contact point set (one or two points), metres."""
    if points.count == 1:
        return float(-points.points[0].distance)
    return float(max(-points.points[0].distance, -points.points[1].distance))
