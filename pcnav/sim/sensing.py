"""The action mask by ray casting (docs/model.md section 8): one ``rayTestBatch`` per call.

The rays are those of :meth:`pcnav.geometry.Footprint.rays_at`, parallel rays across
the robot's footprint for each of the 8 headings (one ray per heading for the point
robot), cast horizontally at ``robot.sensor_height``. They see only the walls'
collision group, so rays that start inside the robot's own body never report it.
The free distance along heading j is the shortest of its rays; action j is free iff
it exceeds step + clearance (:func:`pcnav.geometry.action_mask`), the rule the
planner applies.

The rays can be turned by a heading offset: the dynamic robot turns to theta_j on its
odometry, so in the world it drives along theta_j + (true heading - odometric
heading), and its rays, fixed to its body like a real range sensor's, point that way
too. Without this the odometric heading's slow drift makes the robot drive beside the
corridor its mask checked, onto walls.
"""

from __future__ import annotations

import numpy as np

from pcnav.config import RobotConfig, footprint_of
from pcnav.geometry import action_mask
from pcnav.sim.scene import WALL_GROUP, BulletClient


class RaySensor:
    """Free distances and the action mask at a position, from one batch of ray casts.

    The ray origins and ends relative to the robot's centre are computed once, so a
    call costs one numpy add, one ``rayTestBatch`` and one reduction.
    """

    def __init__(self, client: BulletClient, robot: RobotConfig):
        self.footprint = footprint_of(robot)
        self.step = robot.step
        self.range = robot.ray_range
        origins, directions = self.footprint.rays_at(np.zeros(2))
        z = np.full((len(origins), 1), robot.sensor_height)
        self._from = np.hstack([origins, z])                                  # (8R, 3)
        self._to = np.hstack([origins + self.range * directions, z])          # (8R, 3)
        self._rays = len(origins)
        self._setbacks = self.footprint.setbacks()  # (R,), as in geometry.free_distances
        self._cast = client.rayTestBatch  # bound once: BulletClient builds a partial per lookup

    def free_distances(self, xy, offset: float = 0.0) -> np.ndarray:
        """(8,) free distance along each heading from position ``xy`` (m): the rule of
        :func:`pcnav.geometry.free_distances`, from one ray cast of ``range``.

        offset: the rays are turned by this angle (rad) about ``xy``; heading j is then
        theta_j + offset.
        """
        ray_from, ray_to = self._from, self._to
        if offset != 0.0:
            cos, sin = np.cos(offset), np.sin(offset)
            turn = np.array([[cos, sin, 0.0], [-sin, cos, 0.0], [0.0, 0.0, 1.0]])
            ray_from, ray_to = ray_from @ turn, ray_to @ turn
        shift = np.array([xy[0], xy[1], 0.0])
        hits = self._cast((ray_from + shift).tolist(), (ray_to + shift).tolist(),
                          collisionFilterMask=WALL_GROUP)
        fraction = np.fromiter((h[2] for h in hits), dtype=float, count=self._rays)
        return (fraction.reshape(8, -1) * self.range + self._setbacks).min(axis=1)

    def mask(self, xy, offset: float = 0.0) -> np.ndarray:
        """(8,) bool: action j is free at position ``xy``, rays turned by ``offset`` (rad)."""
        return action_mask(self.free_distances(xy, offset), self.step, self.footprint.clearance)
