"""robot.point_sweep: the point robot's mask checks its contact sphere's width, so no
move ends against the end of a wall its centre line passes."""

import numpy as np
import pytest

from pcnav.config import RobotConfig, footprint_of
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import World

# A wall along x = 0 from y = 0 up, 1 cm thick: its box spans |x| <= 0.005 m.
WALL_WORLD = World("tip", (-0.5, 0.5, -0.5, 0.5), np.array([[0.0, 0.0, 0.0, 0.4]]),
                   np.array([[0.3, -0.3]]), np.array([0.3, 0.3]), 0.1, 0.01)
UP = 2  # +y
START = (0.0055, -0.08)  # 0.5 mm beside the box's side line: the move ends at its end


@pytest.mark.parametrize("sweep", [False, True])
def test_a_move_past_a_wall_end(sweep):
    cfg = RobotConfig(point_sweep=sweep)
    with Simulator(WALL_WORLD, cfg) as sim:
        sim.reset(START)
        free = sim.action_mask()[UP]
        if sweep:
            assert not free  # a side ray meets the end face 0.08 m ahead
        else:
            assert free and sim.step(UP) > 0  # the centre line misses; the sphere touches


def test_the_sweep_is_the_spheres_width():
    footprint = footprint_of(RobotConfig(point_sweep=True))
    assert list(footprint.offsets()) == [-0.001, 0.0, 0.001]
    assert footprint.clearance == RobotConfig().margin
    assert list(footprint_of(RobotConfig()).offsets()) == [0.0]


def test_far_from_walls_the_sweep_changes_nothing():
    masks = []
    for sweep in (False, True):
        with Simulator(WALL_WORLD, RobotConfig(point_sweep=sweep)) as sim:
            sim.reset((0.3, -0.3))
            masks.append(sim.action_mask())
    assert masks[0].all() and np.array_equal(masks[0], masks[1])
