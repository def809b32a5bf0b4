"""The PyBullet scene: one headless client, a floor, and a world's walls as thin boxes.

Every wall (the four boundary walls too) is a box ``world.wall_thickness`` wide and
``robot.wall_height`` tall, centred on its segment, the rectangle that
:func:`pcnav.geometry.wall_edges` describes, so that the ray-cast mask and the
planner apply one rule. Walls of equal length share one collision shape. The floor
and every wall are static bodies in maximal coordinates (plain Bullet rigid bodies):
as links of one static multibody the walls went through the articulated-body
dynamics at every physics step, a third of a dynamic step's time with 24 walls.

Collision filter groups keep the mask's rays on the walls: rays see only
``WALL_GROUP``, so they never report the robot (even when they start inside it) nor
the floor.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys

import numpy as np

from pcnav.config import RobotConfig
from pcnav.sim.world import World

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def silenced_stdout(fds: tuple[int, ...] = (1,)):
    """Send C-level writes to these file descriptors (PyBullet's chatter) to /dev/null."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    try:
        with open(os.devnull, "wb") as null:
            for fd in fds:
                os.dup2(null.fileno(), fd)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers what it printed; drop it before the fds come back
        for fd, copy in zip(fds, saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)


with silenced_stdout((1, 2)):  # the wheel prints its build time to stderr on import
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

ROBOT_GROUP = 0b001
"""Collision filter group of the robot's links."""
FLOOR_GROUP = 0b010
"""Collision filter group of the floor (only the dynamic robot touches it)."""
WALL_GROUP = 0b100
"""Collision filter group of the walls; the mask's rays see this group only."""

SOLVERS = {"dantzig": pybullet.CONSTRAINT_SOLVER_LCP_DANTZIG,
           "sequential-impulse": pybullet.CONSTRAINT_SOLVER_LCP_SI}
"""PyBullet's constraintSolverType of each [robot] constraint_solver."""

FLOOR_FRICTION = 1.0
"""Bullet multiplies two bodies' frictions: 1 keeps the URDF's coefficients as they are."""


def connect(gui: bool = False) -> BulletClient:
    """A new PyBullet client, headless (DIRECT) unless ``gui``, with its chatter silenced."""
    with silenced_stdout():
        return BulletClient(pybullet.GUI if gui else pybullet.DIRECT)


def wall_boxes(world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (K, 2), yaws (K,) and lengths (K,) of the wall boxes, boundary first (m, rad)."""
    seg = world.segments()
    d = seg[:, 2:] - seg[:, :2]
    return 0.5 * (seg[:, :2] + seg[:, 2:]), np.arctan2(d[:, 1], d[:, 0]), np.hypot(*d.T)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` about the vertical axis."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


class Scene:
    """Floor and walls in one client; ``load_world`` swaps the walls for another world's.

    client: the simulator's BulletClient; robot: gives the wall height and the physics
    parameters. ``walls`` holds the body ids of the current walls (wall i = segment i
    of ``world.segments()``).
    """

    def __init__(self, client: BulletClient, robot: RobotConfig):
        self.client = client
        self.wall_height = robot.wall_height
        client.setGravity(0.0, 0.0, -9.81)
        with silenced_stdout():  # Bullet announces a change of solver
            client.setPhysicsEngineParameter(
                fixedTimeStep=robot.time_step, numSolverIterations=robot.solver_iterations,
                constraintSolverType=SOLVERS[robot.constraint_solver],
                contactBreakingThreshold=robot.contact_breaking_threshold,
                deterministicOverlappingPairs=1,
                enableConeFriction=0)  # cone friction lets the wheels slip
        self.floor = client.createMultiBody(0, client.createCollisionShape(pybullet.GEOM_PLANE),
                                            useMaximalCoordinates=True)
        client.changeDynamics(self.floor, -1, lateralFriction=FLOOR_FRICTION)
        client.setCollisionFilterGroupMask(self.floor, -1, FLOOR_GROUP, ROBOT_GROUP)
        self._gui = client.getConnectionInfo()["connectionMethod"] == pybullet.GUI
        self._shapes: dict[tuple[float, float], tuple[int, int]] = {}
        self._contacts = client.getContactPoints
        self.walls: list[int] = []
        self.world: World | None = None

    def walls_near(self, xy, reach: float) -> list[int]:
        """Bodies of the walls within ``reach`` of point ``xy`` (m), by a bound that never
        misses one: the distance to the wall's segment less half its thickness."""
        if not self.walls:
            return []
        offset = np.array([xy[0], xy[1]]) - self._starts
        along = np.clip((offset * self._spans).sum(axis=1) / self._lengths2, 0.0, 1.0)
        centre_line = np.hypot(*(offset - along[:, None] * self._spans).T)
        return [self.walls[k] for k in np.flatnonzero(centre_line - self._half_thickness <= reach)]

    def wall_contacts(self, body: int) -> int:
        """Contact points between ``body`` and the walls that touch or penetrate (Bullet
        also lists near misses, distance > 0); the floor's are not counted."""
        floor = self.floor
        return sum(1 for p in self._contacts(body) if p[2] != floor and p[8] <= 0.0)

    def _shape(self, length: float, thickness: float) -> tuple[int, int]:
        """Collision (and, with a GUI, visual) box shape of one wall size, made once."""
        key = (round(length, 9), round(thickness, 9))
        if key not in self._shapes:
            half = [0.5 * length, 0.5 * thickness, 0.5 * self.wall_height]
            collision = self.client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            visual = (self.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                                    rgbaColor=[0.5, 0.5, 0.5, 1])
                      if self._gui else -1)
            self._shapes[key] = (collision, visual)
        return self._shapes[key]

    def load_world(self, world: World) -> None:
        """Replace the walls by ``world``'s. Shapes are kept for the next world: Bullet
        refuses to remove one that a removed body of maximal coordinates used ("Don't
        remove collision shape: it is used", on the terminal), so freeing them freed nothing."""
        c = self.client
        for body in self.walls:
            c.removeBody(body)
        centres, yaws, lengths = wall_boxes(world)
        shapes = [self._shape(length, world.wall_thickness) for length in lengths]
        z = 0.5 * self.wall_height
        self.walls = []
        for (collision, visual), (x, y), yaw in zip(shapes, centres.tolist(), yaws.tolist(),
                                                    strict=True):
            body = c.createMultiBody(0, collision, visual, basePosition=[x, y, z],
                                     baseOrientation=yaw_quaternion(yaw),
                                     useMaximalCoordinates=True)
            c.setCollisionFilterGroupMask(body, -1, WALL_GROUP, ROBOT_GROUP)
            self.walls.append(body)
        segments = world.segments()
        self._starts, self._spans = segments[:, :2], segments[:, 2:] - segments[:, :2]
        self._lengths2 = np.maximum((self._spans ** 2).sum(axis=1), 1e-300)
        self._half_thickness = 0.5 * world.wall_thickness
        self.world = world
