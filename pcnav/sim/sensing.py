"""The action mask by ray casting (MODEL.md section 8): one ``rayTestBatch`` per call.

The rays are those of :meth:`pcnav.geometry.Footprint.rays_at`, parallel rays across
the robot's footprint for each of the 8 headings (one ray per heading for the point
robot), cast horizontally at ``robot.sensor_height``. They see only the walls'
collision group, so rays that start inside the robot's own body never report it.
The free distance along heading j is the shortest of its rays; action j is free iff
it exceeds step + clearance (:func:`pcnav.geometry.action_mask`), the rule the
planner applies.
"""

from __future__ import annotations

import numpy as np

from pcnav.config import RobotConfig
from pcnav.errors import ConfigError
from pcnav.geometry import Footprint, action_mask
from pcnav.sim.scene import WALL_GROUP, BulletClient


class RaySensor:
    """Free distances and the action mask at a position, from one batch of ray casts.

    The ray origins and ends relative to the robot's centre are computed once, so a
    call costs one numpy add, one ``rayTestBatch`` and one reduction.
    """

    def __init__(self, client: BulletClient, robot: RobotConfig):
        self.footprint = Footprint.of(robot)
        self.step = robot.step
        self.range = robot.ray_range
        if self.range <= robot.step + self.footprint.clearance:
            raise ConfigError(f"robot.ray_range: must exceed step + clearance "
                              f"({robot.step + self.footprint.clearance:g} m), not {self.range!r}")
        if not 0.0 < robot.sensor_height < robot.wall_height:
            raise ConfigError(f"robot.sensor_height: must lie between the floor and "
                              f"wall_height ({robot.wall_height:g} m), not {robot.sensor_height!r}")
        origins, directions = self.footprint.rays_at(np.zeros(2))
        z = np.full((len(origins), 1), robot.sensor_height)
        self._from = np.hstack([origins, z])                                  # (8R, 3)
        self._to = np.hstack([origins + self.range * directions, z])          # (8R, 3)
        self._rays = len(origins)
        self._cast = client.rayTestBatch  # bound once: BulletClient builds a partial per lookup

    def free_distances(self, xy) -> np.ndarray:
        """(8,) free distance along each heading from position ``xy`` (m), at most ``range``."""
        shift = np.array([xy[0], xy[1], 0.0])
        hits = self._cast((self._from + shift).tolist(), (self._to + shift).tolist(),
                          collisionFilterMask=WALL_GROUP)
        fraction = np.fromiter((h[2] for h in hits), dtype=float, count=self._rays)
        return fraction.reshape(8, -1).min(axis=1) * self.range

    def mask(self, xy) -> np.ndarray:
        """(8,) bool: action j is free at position ``xy``."""
        return action_mask(self.free_distances(xy), self.step, self.footprint.clearance)
