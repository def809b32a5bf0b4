"""The ray-cast action mask against the pure-geometry rule it implements."""

import numpy as np
import pytest
from test_scene import cluttered_world, free_positions

from pcnav.config import RobotConfig
from pcnav.errors import ConfigError
from pcnav.geometry import Footprint, action_mask, free_distances, wall_edges
from pcnav.sim.simulator import Simulator

BULLET_RAY_ERROR = 5e-3
"""Bullet pads boxes by its collision margin; rays grazing a thin wall read up to ~1-2 mm short."""


@pytest.mark.parametrize("shape", ["point", "body"])
def test_mask_equals_pure_geometry_at_random_free_poses(shape):
    robot = RobotConfig(shape=shape)
    footprint = Footprint.of(robot)
    world = cluttered_world(20, seed=7)
    edges = wall_edges(world.segments(), world.wall_thickness)
    poses = free_positions(world, 600, footprint.radius + 1e-3, seed=7)
    threshold = robot.step + footprint.clearance
    blocked = borderline = 0
    with Simulator(world, robot) as sim:
        for xy in poses:
            sim.reset(xy)
            expected_free = free_distances(xy, edges, footprint, robot.ray_range)
            np.testing.assert_allclose(sim.free_distances(), expected_free, atol=BULLET_RAY_ERROR)
            expected = action_mask(expected_free, robot.step, footprint.clearance)
            sure = np.abs(expected_free - threshold) > BULLET_RAY_ERROR
            np.testing.assert_array_equal(sim.action_mask()[sure], expected[sure])
            blocked += (~expected).sum()
            borderline += (~sure).sum()
    assert 0.05 < blocked / (8 * len(poses)) < 0.95  # a cluttered world: both outcomes occur
    assert borderline <= 0.02 * 8 * len(poses)  # only decisions within 5 mm of the limit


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
    with pytest.raises(ConfigError, match="ray_range"):
        Simulator(cluttered_world(0), RobotConfig(shape="body", ray_range=0.15))
