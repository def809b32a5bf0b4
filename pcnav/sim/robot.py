"""The robot in the scene: dynamic (URDF, wheels, odometry) or kinematic (exact moves).

Action j (docs/model.md section 8): turn in place to heading theta_j = j pi / 4, drive
``robot.step``, stop. Both robots answer ``reset``, ``execute``, ``pose`` (what the
learner sees) and ``true_pose`` (ground truth), poses being (x, y, heading) in
metres and radians, heading in [-pi, pi].

The dynamic robot is ``robots/pcnav_diffdrive.urdf``: two driven wheels and one
frictionless caster. Its wheels are velocity-controlled at every physics step
(``robot.time_step``, 60 Hz), closed loop on its own odometry, which integrates the
wheel joint angles (dead reckoning); its wheel radius, axle length and body radius
are read from the URDF. Odometry noise ([robot] wheel_slip, encoder_noise; off by
default) makes the odometry drift from the true pose: wheel slip scales each wheel's
ground speed by a factor drawn per action that the encoders cannot see, encoder noise
perturbs each measured wheel-angle increment at every physics step; every draw comes
from the generator given to ``reset(..., rng=...)``.

The kinematic robot is a vertical cylinder of the body radius ([robot] body_radius) (a
tiny sphere for the point robot) that jumps exactly ``robot.step`` along theta_j; it
refuses odometry noise.
"""

from __future__ import annotations

import math

import numpy as np

from pcnav.config import RobotConfig, urdf_dimensions, urdf_path
from pcnav.errors import PcnavError
from pcnav.geometry import HEADINGS
from pcnav.sim.scene import (
    FLOOR_GROUP,
    ROBOT_GROUP,
    WALL_GROUP,
    BulletClient,
    Scene,
    pybullet,
    silenced_stdout,
    yaw_quaternion,
)

TWO_PI = 2.0 * math.pi


def wrap(angle: float) -> float:
    """Angle in [-pi, pi] (radians)."""
    return math.remainder(angle, TWO_PI)


def _toward(speed: float, goal: float, max_increase: float) -> float:
    """``goal`` if it is slower than ``speed`` (or reverses it), else at most max_increase more."""
    if goal * speed <= 0.0 or abs(goal) <= abs(speed):
        return goal if goal * speed > 0.0 or abs(goal) <= max_increase else math.copysign(
            max_increase, goal)
    return math.copysign(min(abs(goal), abs(speed) + max_increase), goal)


def braking_speed(distance: float, deceleration: float, dt: float) -> float:
    """The fastest speed that braking by ``deceleration`` * dt per control step of dt (s)
    still stops within ``distance``: u with dt (u + (u - a dt) + ... + a dt) = distance,
    u = a dt (sqrt(1/4 + 2 d / (a dt^2)) - 1/2); sqrt(2 a d) as dt -> 0.

    The continuous sqrt(2 a d) overshoots between steps and ends the move at a speed a
    single step then has to kill, a jolt that makes the wheels slip.
    """
    step = deceleration * dt
    return step * (math.sqrt(0.25 + 2.0 * distance / (step * dt)) - 0.5)


class Odometry:
    """Dead reckoning from the wheel joint angles (radians), pose in metres and radians.

    Between two readings, d = R (dphi_L + dphi_R) / 2 along the mid-step heading and
    dtheta = R (dphi_R - dphi_L) / L, for wheel radius R and axle length L (m).
    """

    def __init__(self, wheel_radius: float, axle_length: float):
        self.wheel_radius = wheel_radius
        self.axle_length = axle_length
        self.reset(0.0, 0.0, 0.0, 0.0, 0.0)

    def reset(self, x: float, y: float, heading: float, phi_left: float,
              phi_right: float) -> None:
        """Start dead reckoning at pose (x, y, heading) with the wheels at these angles."""
        self.x, self.y, self.heading = x, y, wrap(heading)
        self._phi_left, self._phi_right = phi_left, phi_right

    def correct(self, x: float, y: float, heading: float) -> None:
        """Replace the pose by a localizer's fix; the wheels' readings carry on from here."""
        self.x, self.y, self.heading = x, y, wrap(heading)

    def update(self, phi_left: float, phi_right: float) -> None:
        """Advance the pose by the wheel rotations since the last reading."""
        dl, dr = phi_left - self._phi_left, phi_right - self._phi_right
        self._phi_left, self._phi_right = phi_left, phi_right
        d = 0.5 * self.wheel_radius * (dl + dr)
        dtheta = self.wheel_radius * (dr - dl) / self.axle_length
        mid = self.heading + 0.5 * dtheta
        self.x += d * math.cos(mid)
        self.y += d * math.sin(mid)
        self.heading = wrap(self.heading + dtheta)


class DynamicRobot:
    """The URDF robot driven by its wheels; the learner sees its odometry.

    client, scene: the simulator's; robot: the config (speeds, gains, tolerances).
    Attributes read from the URDF: ``wheel_radius``, ``axle_length``, ``body_radius`` (m).
    """

    def __init__(self, client: BulletClient, scene: Scene, robot: RobotConfig):
        self.client, self.scene, self.cfg = client, scene, robot
        with silenced_stdout():
            self.body = client.loadURDF(
                str(urdf_path()), [0, 0, 1],
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_IMPLICIT_CYLINDER)
        joints = {client.getJointInfo(self.body, j)[1].decode(): j
                  for j in range(client.getNumJoints(self.body))}
        self.wheels = [joints["left_wheel_joint"], joints["right_wheel_joint"]]
        self.wheel_radius, self.axle_length, self.body_radius = urdf_dimensions(urdf_path())
        # The base's pose in PyBullet is its centre of mass; the robot's pose is its axle.
        self._com = client.getDynamicsInfo(self.body, -1)[3]
        for link in range(-1, client.getNumJoints(self.body)):
            client.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0)
            client.setCollisionFilterGroupMask(self.body, link, ROBOT_GROUP,
                                               FLOOR_GROUP | WALL_GROUP)
        self.odometry = Odometry(self.wheel_radius, self.axle_length)
        self._forces = [robot.wheel_torque] * 2
        self.noisy = robot.wheel_slip > 0.0 or robot.encoder_noise > 0.0
        self._noise_rng: np.random.Generator | None = None
        self._max_steps = max(1, round(robot.action_timeout / robot.time_step))
        self._step = client.stepSimulation
        self._motors = client.setJointMotorControlArray
        self._joints = client.getJointStates
        self._contacts = client.getContactPoints
        self._base = client.getBasePositionAndOrientation
        self._near_walls: list[int] = []  # the walls this action can reach
        self.reset((0.0, 0.0), 0.0)

    def reset(self, xy, heading: float = 0.0, rng: np.random.Generator | None = None) -> None:
        """Put the robot at rest at (x, y, heading), its odometry zeroed at that pose.

        rng: the generator of the noise draws from now on (None: keep the current one);
        a noisy robot needs one before its first action.
        """
        if rng is not None:
            self._noise_rng = rng
        c, (ox, oy, oz) = self.client, self._com
        x, y = float(xy[0]), float(xy[1])
        cos, sin = math.cos(heading), math.sin(heading)
        com = [x + cos * ox - sin * oy, y + sin * ox + cos * oy, self.wheel_radius + oz]
        c.resetBasePositionAndOrientation(self.body, com, yaw_quaternion(heading))
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for j in self.wheels:
            c.resetJointState(self.body, j, 0.0, 0.0)
        self._targets = [0.0, 0.0]  # wheel speeds the motors were last given (rad/s)
        self._motors(self.body, self.wheels, pybullet.VELOCITY_CONTROL,
                     targetVelocities=self._targets, forces=self._forces)
        self.odometry.reset(x, y, heading, 0.0, 0.0)
        self._v = self._w = 0.0
        # Noise state: this action's slip factors, the last true and measured wheel angles.
        self._slip = (1.0, 1.0)
        self._true_angles = [0.0, 0.0]
        self._measured_angles = [0.0, 0.0]

    def _physics_step(self, v: float, w: float) -> int:
        """Command forward speed v (m/s) and turn rate w (rad/s) for one step; contact points
        with the walls within reach (touching or penetrating)."""
        half = 0.5 * w * self.axle_length
        r = self.wheel_radius
        targets = [(v - half) / r, (v + half) / r]
        if self.noisy:
            targets = [targets[0] * self._slip[0], targets[1] * self._slip[1]]
        if targets != self._targets:  # the motors keep their targets between steps
            self._motors(self.body, self.wheels, pybullet.VELOCITY_CONTROL,
                         targetVelocities=targets, forces=self._forces)
            self._targets = targets
        self._step()
        left, right = self._joints(self.body, self.wheels)
        if self.noisy:
            self.odometry.update(*self._measure(left[0], right[0]))
        else:
            self.odometry.update(left[0], right[0])
        self._wheel_speeds = (left[1], right[1])
        contacts = 0
        for wall in self._near_walls:
            contacts += sum(1 for p in self._contacts(self.body, wall) if p[8] <= 0.0)
        return contacts

    def _measure(self, phi_left: float, phi_right: float) -> list[float]:
        """The encoders' wheel angles (rad): each true increment, divided by its slip
        factor (the encoder sees the commanded rotation) and perturbed by encoder noise."""
        noise = self.cfg.encoder_noise
        errors = self._noise_rng.standard_normal(2) * noise if noise > 0.0 else (0.0, 0.0)
        for k, phi in enumerate((phi_left, phi_right)):
            increment = (phi - self._true_angles[k]) / self._slip[k]
            self._true_angles[k] = phi
            self._measured_angles[k] += increment * (1.0 + errors[k])
        return self._measured_angles

    def _draw_slip(self) -> None:
        """This action's slip factor of each wheel, 1 + e with e ~ N(0, wheel_slip)."""
        if self._noise_rng is None:
            raise PcnavError("robot: wheel_slip or encoder_noise > 0 needs a noise generator: "
                             "Simulator.reset(xy, heading, rng=...) before the first action")
        slip = self.cfg.wheel_slip
        if slip > 0.0:
            self._slip = tuple(np.clip(1.0 + slip * self._noise_rng.standard_normal(2),
                                       0.5, 1.5).tolist())

    def _command(self, v_goal: float, w_goal: float) -> tuple[float, float]:
        """Speeds that speed up toward the goal within one step's acceleration limit.

        Slowing down follows the goal at once: the goals are braking profiles that
        already respect the limits, and lagging behind them overshoots the target.
        """
        dt, cfg = self.cfg.time_step, self.cfg
        self._v = _toward(self._v, v_goal, cfg.max_acceleration * dt)
        self._w = _toward(self._w, w_goal, cfg.max_turn_acceleration * dt)
        return self._v, self._w

    def execute(self, action: int, distance: float | None = None) -> int:
        """Turn to heading theta_j, drive ``distance`` (default: ``step``) on odometry, stop.

        Returns the robot-wall contact points summed over the action's physics steps (a
        robot pinned against a wall for the whole ``action_timeout`` counts ~1,000s).
        """
        cfg, odo = self.cfg, self.odometry
        target = float(HEADINGS[action])
        distance = cfg.step if distance is None else distance
        # Bullet is asked for contacts only with the walls the body can reach in this action.
        self._near_walls = self.scene.walls_near(
            self.true_xy(), self.cfg.body_radius + distance + cfg.contact_margin)
        contacts, steps = 0, self._max_steps
        if self.noisy:
            self._draw_slip()
        # Turn in place: the fastest turn rate that can still brake before the target.
        while steps > 0:
            error = wrap(target - odo.heading)
            if abs(error) < cfg.turn_tolerance:
                break
            w_goal = math.copysign(min(cfg.max_turn_rate, braking_speed(
                abs(error), cfg.max_turn_acceleration, cfg.time_step)), error)
            contacts += self._physics_step(*self._command(0.0, w_goal))
            steps -= 1
        # Drive: the same braking profile along the heading, holding the heading.
        x0, y0 = odo.x, odo.y
        ux, uy = math.cos(target), math.sin(target)
        while steps > 0:
            remaining = distance - ((odo.x - x0) * ux + (odo.y - y0) * uy)
            if remaining < cfg.drive_tolerance:
                break
            v_goal = min(cfg.max_speed,
                         braking_speed(remaining, cfg.max_acceleration, cfg.time_step))
            w_goal = min(max(cfg.heading_gain * wrap(target - odo.heading),
                             -cfg.max_turn_rate), cfg.max_turn_rate)
            contacts += self._physics_step(*self._command(v_goal, w_goal))
            steps -= 1
        # Stop: wheels commanded to rest until they are.
        self._v = self._w = 0.0
        while steps > 0:
            contacts += self._physics_step(0.0, 0.0)
            steps -= 1
            if max(abs(self._wheel_speeds[0]), abs(self._wheel_speeds[1])) < cfg.stop_speed:
                break
        return contacts

    def correct_pose(self, pose) -> None:
        """Take a localizer's fix (x, y, heading) as the pose the controller drives on."""
        self.odometry.correct(float(pose[0]), float(pose[1]), float(pose[2]))

    def pose(self) -> np.ndarray:
        """(3,) odometry pose x, y, heading (corrected by the localizer, if any)."""
        odo = self.odometry
        return np.array([odo.x, odo.y, odo.heading])

    def true_xy(self) -> tuple[float, float]:
        """Ground-truth axle position (m)."""
        return tuple(self.true_pose()[:2])

    def true_pose(self) -> np.ndarray:
        """(3,) ground-truth pose x, y, heading of the axle centre."""
        (cx, cy, _), (qx, qy, qz, qw) = self._base(self.body)
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        ox, oy, _ = self._com
        cos, sin = math.cos(yaw), math.sin(yaw)
        return np.array([cx - cos * ox + sin * oy, cy - sin * ox - cos * oy, yaw])


class KinematicRobot:
    """A body of the robot's size that moves exactly ``step`` along theta_j.

    A vertical cylinder as tall as the walls, of radius ``robot.body_radius`` (the point
    robot: a sphere of ``robot.point_radius``). pose() == true_pose().
    """

    noisy = False

    def __init__(self, client: BulletClient, scene: Scene, robot: RobotConfig):
        self.client, self.scene, self.cfg = client, scene, robot
        radius = robot.body_radius if robot.shape == "body" else 0.0
        if radius > 0.0:
            shape = client.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius,
                                                height=robot.wall_height)
        else:
            shape = client.createCollisionShape(pybullet.GEOM_SPHERE, radius=robot.point_radius)
        # A mass makes Bullet test it against the static walls; it is never simulated.
        self.body = client.createMultiBody(1.0, shape)
        client.setCollisionFilterGroupMask(self.body, -1, ROBOT_GROUP, WALL_GROUP)
        self._z = robot.sensor_height if radius == 0.0 else 0.5 * robot.wall_height
        self._moves = robot.step * np.stack([np.cos(HEADINGS), np.sin(HEADINGS)], axis=1)
        self._moves = self._moves.tolist()
        self._headings = [wrap(h) for h in HEADINGS.tolist()]
        self._orientations = [yaw_quaternion(h) for h in self._headings]
        self._place = client.resetBasePositionAndOrientation
        self._detect = client.performCollisionDetection
        self._wall_contacts = scene.wall_contacts
        self.reset((0.0, 0.0), 0.0)

    def reset(self, xy, heading: float = 0.0, rng: np.random.Generator | None = None) -> None:
        """Put the robot at (x, y, heading); rng is unused (the kinematic robot is noiseless)."""
        self.x, self.y, self.heading = float(xy[0]), float(xy[1]), wrap(heading)
        self._place(self.body, [self.x, self.y, self._z], yaw_quaternion(self.heading))

    def execute(self, action: int, distance: float | None = None) -> int:
        """Jump ``distance`` (default: ``step``) along theta_j; wall contact points at the
        new position."""
        dx, dy = self._moves[action]
        if distance is not None:
            dx, dy = dx * distance / self.cfg.step, dy * distance / self.cfg.step
        self.x += dx
        self.y += dy
        self.heading = self._headings[action]
        self._place(self.body, [self.x, self.y, self._z], self._orientations[action])
        self._detect()
        return self._wall_contacts(self.body)

    def pose(self) -> np.ndarray:
        """(3,) exact pose x, y, heading."""
        return np.array([self.x, self.y, self.heading])

    def true_xy(self) -> tuple[float, float]:
        """Exact position (m)."""
        return self.x, self.y

    true_pose = pose
