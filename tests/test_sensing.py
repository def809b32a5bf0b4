"""The ray-cast action mask against the pure-geometry rule it implements."""

import numpy as np
import pytest
from test_scene import cluttered_world, free_positions

from pcnav.config import RobotConfig, footprint_of
from pcnav.errors import ConfigError
from pcnav.geometry import action_mask, free_distances, ray_distances, wall_edges
from pcnav.sim.simulator import Simulator

BAND = 1e-3
"""Bullet casts a ray at a box by an iterative convex cast: on the 10 mm walls a hit reads
up to ~0.9 mm off the face, and a ray that passes less than 1 mm from a wall's corner
may hit it or miss it (measured: Bullet 0.069 m where the geometry's ray misses, 0.25 m).
So Bullet is compared with the geometry of the same ray moved up to BAND sideways and
read up to BAND long or short, and mask decisions that this band could flip are not
compared (under 1 % of them)."""


def banded_free_distances(xy, edges, footprint, max_range, offset=0.0):
    """(2, 8) least and greatest free distance per heading over rays moved +-BAND sideways."""
    origins, directions = footprint.rays_at(xy, offset)
    normals = np.stack([-directions[:, 1], directions[:, 0]], axis=1)
    dist = np.stack([ray_distances(origins + s * normals, directions, edges, max_range)
                     for s in (-BAND, 0.0, BAND)])
    per_heading = (dist.reshape(3, 8, -1) + footprint.setbacks()).min(axis=2)
    return per_heading.min(axis=0) - BAND, per_heading.max(axis=0) + BAND


@pytest.mark.parametrize("shape, side_margin", [("point", 0.02), ("body", 0.02), ("body", 0.0)])
def test_mask_equals_pure_geometry_at_random_free_poses(shape, side_margin):
    robot = RobotConfig(shape=shape, side_margin=side_margin)
    footprint = footprint_of(robot)
    world = cluttered_world(20, seed=7)
    edges = wall_edges(world.segments(), world.wall_thickness)
    poses = free_positions(world, 600, footprint.radius + 1e-3, seed=7)
    blocked = borderline = 0
    with Simulator(world, robot) as sim:
        for xy in poses:
            sim.reset(xy)
            low, high = banded_free_distances(xy, edges, footprint, robot.ray_range)
            free = sim.free_distances()
            assert np.all((low <= free) & (free <= high)), (xy, free, low, high)
            expected = action_mask(free_distances(xy, edges, footprint, robot.ray_range),
                                   robot.step, footprint.clearance)
            sure = (action_mask(low, robot.step, footprint.clearance)
                    == action_mask(high, robot.step, footprint.clearance))
            np.testing.assert_array_equal(sim.action_mask()[sure], expected[sure])
            blocked += (~expected).sum()
            borderline += (~sure).sum()
    assert 0.05 < blocked / (8 * len(poses)) < 0.95  # a cluttered world: both outcomes occur
    assert borderline <= 0.02 * 8 * len(poses)  # only decisions within the band are left out


def test_turned_rays_equal_turned_geometry():
    robot = RobotConfig(shape="body")
    footprint = footprint_of(robot)
    world = cluttered_world(20, seed=8)
    edges = wall_edges(world.segments(), world.wall_thickness)
    rng = np.random.default_rng(8)
    with Simulator(world, robot) as sim:
        for xy in free_positions(world, 100, footprint.radius + 1e-3, seed=8):
            offset = rng.uniform(-0.3, 0.3)
            low, high = banded_free_distances(xy, edges, footprint, robot.ray_range, offset)
            free = sim.sensor.free_distances(xy, offset)
            assert np.all((low <= free) & (free <= high))


def test_rays_ignore_the_robot_and_the_floor():
    world = cluttered_world(0)
    with Simulator(world, RobotConfig(motion="dynamic", shape="body")) as sim:
        sim.reset((0.0, 0.0))
        np.testing.assert_array_equal(sim.free_distances(), np.full(8, 0.25))
        assert sim.action_mask().all()


def test_free_distance_to_a_wall_face_by_hand():
    # Start 1 sits 0.10 m from the east wall's segment, 0.095 m from its box face.
    world = cluttered_world(0)
    with Simulator(world, RobotConfig(shape="point")) as sim:
        sim.reset((1.0, -1.4))
        free = sim.free_distances()
        assert free[0] == pytest.approx(0.095, abs=1e-12)
        assert free[6] == pytest.approx(0.095, abs=1e-12)
        assert free[2] == pytest.approx(0.25)
        np.testing.assert_array_equal(sim.action_mask(), [0, 1, 1, 1, 1, 1, 0, 1])  # 45 deg: 0.134


def test_short_rays_are_refused():
    with pytest.raises(ConfigError, match="^robot config: robot.ray_range, robot.step, "
                       "robot.body_radius, robot.margin: the mask's rays must reach past one "
                       "step and the clearance: robot.ray_range must be > 0.15 m"):
        Simulator(cluttered_world(0), RobotConfig(shape="body", ray_range=0.15))
    with pytest.raises(ConfigError, match="^robot config: robot.sensor_height, "
                       "robot.wall_height: the mask's rays run at robot.sensor_height"):
        Simulator(cluttered_world(0), RobotConfig(shape="body", sensor_height=0.2))
