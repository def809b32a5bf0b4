"""Shared geometry: proper crossings, ray casts on wall boxes, the disc-sweep mask rule."""

import numpy as np
import pytest

from pcnav.config import RobotConfig, footprint_of
from pcnav.geometry import (
    HEADINGS,
    Footprint,
    action_mask,
    crosses_any_wall,
    free_distances,
    wall_edges,
)
from pcnav.sim.worldgen import generate_world


def test_only_proper_crossings_count():
    wall = np.array([[0.0, -1.0, 0.0, 1.0]])
    a = np.array([[-1.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [-1.0, 1.0], [-1.0, 2.0]])
    b = np.array([[1.0, 0.0], [-0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0]])
    # crosses; stops short; starts on the wall; touches its end; passes beyond it
    assert crosses_any_wall(a, b, wall).tolist() == [True, False, False, False, False]


def test_free_distance_to_a_box_by_hand():
    edges = wall_edges(np.array([[1.1, -1.5, 1.1, 1.5]]), 0.01)  # east wall, face at 1.095
    point = footprint_of(RobotConfig(shape="point"))
    free = free_distances(np.array([1.0, -1.4]), edges, point, 5.0)
    assert free[0] == pytest.approx(0.095)
    assert free[1] == pytest.approx(0.095 * np.sqrt(2))
    assert not action_mask(free, 0.08, point.clearance)[0]  # start 1 cannot go east


def test_disc_setbacks_by_hand():
    body = Footprint(radius=0.07, clearance=0.07, rays=3)
    np.testing.assert_allclose(body.offsets(), [-0.07, 0.0, 0.07])
    np.testing.assert_allclose(body.setbacks(), [0.07, 0.0, 0.07])
    # a wall across the path 0.2 m ahead: the centre ray limits; the edge rays need only
    # the step, because the disc's front edge there is level with its centre
    edges = wall_edges(np.array([[0.2, -1.0, 0.2, 1.0]]), 0.0)
    assert free_distances(np.zeros(2), edges, body, 5.0)[0] == pytest.approx(0.2)
    # a wall end poking 0.1 m ahead into the disc's edge: 0.1 + 0.07 = 0.17 > 0.15
    edges = wall_edges(np.array([[0.1, 0.065, 0.1, 1.0]]), 0.0)
    assert free_distances(np.zeros(2), edges, body, 5.0)[0] == pytest.approx(0.17)


def test_side_margin_sets_the_corridor_by_hand():
    wide = footprint_of(RobotConfig(shape="body"))
    narrow = footprint_of(RobotConfig(shape="body", side_margin=0.0))
    assert (wide.radius, wide.clearance) == pytest.approx((0.07, 0.07))
    assert (narrow.radius, narrow.clearance) == pytest.approx((0.05, 0.07))
    # a wall end 0.1 m ahead reaching to 0.055 m left of the centre line: the corridor
    # of +-0.07 m meets it (the ray at 0.06 m: 0.1 + 0.07 - sqrt(0.07^2 - 0.06^2) < 0.15),
    # the body's own width of +-0.05 m passes beside it
    edges = wall_edges(np.array([[0.1, 0.055, 0.1, 1.0]]), 0.0)
    free_wide = free_distances(np.zeros(2), edges, wide, 5.0)[0]
    assert free_wide == pytest.approx(0.1 + 0.07 - np.sqrt(0.07**2 - 0.06**2))
    assert not action_mask([free_wide], 0.08, wide.clearance)[0]
    assert free_distances(np.zeros(2), edges, narrow, 5.0)[0] == pytest.approx(5.0)
    # straight ahead the narrow corridor still keeps the full clearance: 0.08 + 0.07
    edges = wall_edges(np.array([[0.149, -1.0, 0.149, 1.0]]), 0.0)
    assert not action_mask(free_distances(np.zeros(2), edges, narrow, 5.0), 0.08,
                           narrow.clearance)[0]


def test_a_free_move_of_the_body_can_always_be_undone():
    """The disc-sweep rule: no pocket the body can walk into and not leave. (The paper's
    point robot has no such guarantee: it needs 0.02 m beyond the step, also behind.)"""
    robot = RobotConfig(shape="body")
    footprint = footprint_of(robot)
    world = generate_world(20, seed=3)
    edges = wall_edges(world.segments(), world.wall_thickness)
    rng = np.random.default_rng(0)
    xy, moves = np.array(world.starts[0], dtype=float), 0
    for _ in range(1500):
        mask = action_mask(free_distances(xy, edges, footprint, 1.0), robot.step,
                           footprint.clearance)
        assert mask.any()
        j = rng.choice(np.flatnonzero(mask))
        nxt = xy + robot.step * np.array([np.cos(HEADINGS[j]), np.sin(HEADINGS[j])])
        back = action_mask(free_distances(nxt, edges, footprint, 1.0), robot.step,
                           footprint.clearance)
        assert back[(j + 4) % 8], (xy, j)
        xy, moves = nxt, moves + 1
    assert moves == 1500
