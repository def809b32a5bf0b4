"""The robot: odometry equations, kinematic moves, dynamic actions, drift and contacts."""

import math
from dataclasses import replace

import numpy as np
import pytest
from test_scene import cluttered_world, free_positions

from pcnav.config import RobotConfig, footprint_of
from pcnav.errors import ConfigError
from pcnav.geometry import HEADINGS, free_distances, wall_edges
from pcnav.sim.robot import Odometry, braking_speed, urdf_dimensions, urdf_path
from pcnav.sim.simulator import Simulator

DYNAMIC = RobotConfig(motion="dynamic", shape="body")
OPEN = cluttered_world(0)


def angle_error(a, b):
    return math.remainder(a - b, 2 * math.pi)


def test_urdf_dimensions():
    assert urdf_dimensions(urdf_path()) == pytest.approx((0.02, 0.05, 0.045))


def test_odometry_dead_reckoning_by_hand():
    odo = Odometry(wheel_radius=0.02, axle_length=0.06)
    odo.reset(1.0, 2.0, 0.0, 0.0, 0.0)
    odo.update(4.0, 4.0)  # both wheels 4 rad: straight 0.08 m
    assert (odo.x, odo.y, odo.heading) == pytest.approx((1.08, 2.0, 0.0))
    turn = math.pi / 2 * 0.06 / 0.02 / 2  # wheel angle for a quarter turn in place
    odo.update(4.0 - turn, 4.0 + turn)
    assert (odo.x, odo.y, odo.heading) == pytest.approx((1.08, 2.0, math.pi / 2))
    odo.update(4.0 - turn + 1.0, 4.0 + turn + 1.0)  # 0.02 m straight, now along +y
    assert (odo.x, odo.y) == pytest.approx((1.08, 2.02))
    # An arc: d = 0.02 (0.5 + 1.5) / 2 = 0.02, dtheta = 0.02 (1.5 - 0.5) / 0.06 = 1/3,
    # advanced along the mid-step heading pi/2 + 1/6.
    odo.update(4.0 - turn + 1.5, 4.0 + turn + 2.5)
    mid = math.pi / 2 + 1 / 6
    expected = (1.08 + 0.02 * math.cos(mid), 2.02 + 0.02 * math.sin(mid))
    assert (odo.x, odo.y) == pytest.approx(expected)
    assert odo.heading == pytest.approx(math.pi / 2 + 1 / 3)


@pytest.mark.parametrize("shape", ["point", "body"])
def test_kinematic_moves_exactly_one_step(shape):
    with Simulator(OPEN, RobotConfig(shape=shape)) as sim:
        sim.reset((0.1, -0.2), heading=1.0)
        np.testing.assert_array_equal(sim.pose(), [0.1, -0.2, 1.0])
        for a in [3, 3, 6, 0, 5]:
            before = sim.pose()
            assert sim.step(a) == 0
            after = sim.pose()
            np.testing.assert_allclose(after[:2] - before[:2],
                                       0.08 * np.array([np.cos(HEADINGS[a]), np.sin(HEADINGS[a])]),
                                       atol=1e-15)
            assert angle_error(after[2], HEADINGS[a]) == pytest.approx(0.0, abs=1e-15)
            np.testing.assert_array_equal(sim.true_pose(), after)


def test_dynamic_needs_the_body():
    """The simulator checks a bare robot config against the config's rules, messages and
    all (pcnav.config.check_robot)."""
    with pytest.raises(ConfigError, match="^robot config: robot.motion, robot.shape: dynamic "
                       "motion drives the wheeled robot, which needs robot.shape = \"body\""):
        Simulator(OPEN, RobotConfig(motion="dynamic", shape="point"))
    with pytest.raises(ConfigError, match="^robot config: robot.motion, robot.body_radius: "
                       "dynamic motion drives the URDF body of radius 0.045 m"):
        Simulator(OPEN, RobotConfig(motion="dynamic", shape="body", body_radius=0.03))


@pytest.mark.parametrize("start_heading", [0, 3, 6])
def test_one_dynamic_action_is_a_step_along_its_heading(start_heading):
    with Simulator(OPEN, DYNAMIC) as sim:
        for a in range(8):
            sim.reset((0.0, 0.0), heading=HEADINGS[start_heading])
            assert sim.step(a) == 0
            x, y, heading = sim.true_pose()
            assert math.hypot(x, y) == pytest.approx(0.08, abs=0.005)
            assert math.degrees(abs(angle_error(heading, HEADINGS[a]))) < 2.0
            assert math.degrees(abs(angle_error(math.atan2(y, x), HEADINGS[a]))) < 4.0


def random_free_actions(sim, n, rng):
    """Run n actions drawn among the free ones; (n,) contacts and (n + 1, 6) true | odometry."""
    contacts = np.zeros(n, dtype=int)
    poses = [np.concatenate([sim.true_pose(), sim.pose()])]
    for k in range(n):
        mask = sim.action_mask()
        contacts[k] = sim.step(int(rng.choice(np.flatnonzero(mask))))
        poses.append(np.concatenate([sim.true_pose(), sim.pose()]))
    return contacts, np.array(poses)


CLUTTERED_SEEDS = (3, 5, 11)
"""Worlds of 20 walls, 300 random free actions each (the 2,000-action run: see
docs/explanation/robot.md)."""


@pytest.fixture(scope="module", params=[0.02, 0.0], ids=["side_margin=0.02", "side_margin=0"])
def cluttered_runs(request):
    """Per seed: contacts and poses of 300 random free dynamic actions among 20 walls, with
    the default corridor and with one exactly as wide as the body."""
    runs = []
    for seed in CLUTTERED_SEEDS:
        world = cluttered_world(20, seed=seed)
        with Simulator(world, replace(DYNAMIC, side_margin=request.param)) as sim:
            sim.reset(free_positions(world, 1, 0.1, seed=seed)[0])
            runs.append(random_free_actions(sim, 300, np.random.default_rng(seed)))
    return runs


def test_no_wall_contacts_over_random_free_actions(cluttered_runs):
    for contacts, poses in cluttered_runs:
        assert contacts.sum() == 0
        assert np.ptp(poses[:, 0]) > 0.3 or np.ptp(poses[:, 1]) > 0.3  # it did go places
        steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
        np.testing.assert_allclose(steps, 0.08, atol=0.005)  # every action a full step


def test_odometry_drift_stays_small(cluttered_runs):
    for _, poses in cluttered_runs:
        drift = np.hypot(*(poses[:, :2] - poses[:, 3:5]).T)
        heading = np.abs([angle_error(a, b) for a, b in zip(poses[:, 2], poses[:, 5],
                                                             strict=True)])
        assert drift[0] == 0.0 and heading[0] == 0.0
        assert 0.0 < drift[-1] < 0.08  # dead reckoning drifts, slowly (1.5-6 cm here)
        assert np.degrees(heading.max()) < 5.0


def believe_heading_zero(sim, xy, true_heading):
    """Put the robot at xy pointing along true_heading while its odometry says heading 0."""
    sim.reset(xy, heading=true_heading)
    sim.robot.odometry.reset(xy[0], xy[1], 0.0, 0.0, 0.0)


def test_the_mask_looks_where_the_robot_will_drive():
    # Odometry believes heading 0 while the body points 0.5 rad to the right: action 0
    # then drives along -0.5 rad in the world, and the mask's rays for it look that way.
    error = -0.5
    footprint = footprint_of(DYNAMIC)
    edges = wall_edges(OPEN.segments(), OPEN.wall_thickness)
    xy = np.array([0.0, -1.5 + 0.005 + 0.10])  # 0.10 m north of the south wall's face
    with Simulator(OPEN, DYNAMIC) as sim:
        sim.reset(xy)
        assert sim.action_mask()[0]  # heading east along the wall is free...
        believe_heading_zero(sim, xy, error)
        expected = free_distances(xy, edges, footprint, DYNAMIC.ray_range, offset=error)
        np.testing.assert_allclose(sim.free_distances(), expected, atol=1e-3)
        assert expected[0] < 0.08 + footprint.clearance - 0.003
        assert not sim.action_mask()[0]  # ...but action 0 would now drive toward it
        believe_heading_zero(sim, (0.3, 0.2), error)
        assert sim.step(0) == 0
        x, y, _ = sim.true_pose()
        assert math.atan2(y - 0.2, x - 0.3) == pytest.approx(error, abs=math.radians(2))


def test_driving_into_a_wall_is_counted():
    world = cluttered_world(0)
    with Simulator(world, DYNAMIC) as sim:
        sim.reset((1.1 - 0.005 - 0.07, 0.0))  # 0.07 m from the east wall's face
        assert not sim.action_mask()[0]
        assert sim.step(0) == 0  # a blocked action drives only the room it has: none here
        assert sim.robot.execute(0) > 0  # the full step would push into the wall: counted


def test_braking_speed_stops_within_the_distance_in_steps():
    cases = [(0.08, 3.0, 1 / 60), (math.pi, 120.0, 1 / 240), (1e-4, 3.0, 0.1)]
    for distance, deceleration, dt in cases:
        u, covered = braking_speed(distance, deceleration, dt), 0.0
        while u > 1e-12:  # brake by deceleration * dt per step
            covered += u * dt
            u = max(u - deceleration * dt, 0.0)
        assert covered == pytest.approx(distance, rel=0.05, abs=deceleration * dt * dt)
    assert braking_speed(0.08, 3.0, 1e-9) == pytest.approx(math.sqrt(2 * 3.0 * 0.08))


def test_the_physics_settings_reach_bullet():
    # Each setting changes the simulated motion, and each still gives a full, straight step.
    ends = []
    for overrides in [{}, {"constraint_solver": "sequential-impulse"},
                      {"contact_breaking_threshold": 0.02}, {"time_step": 1 / 240}]:
        with Simulator(OPEN, replace(DYNAMIC, **overrides)) as sim:
            sim.reset((0.0, 0.0))
            assert sim.step(2) == 0
            x, y, heading = sim.true_pose()
            assert math.hypot(x, y) == pytest.approx(0.08, abs=0.005)
            assert math.degrees(abs(angle_error(heading, HEADINGS[2]))) < 2.0
            ends.append((x, y, heading))
    assert len(set(ends)) == len(ends)
