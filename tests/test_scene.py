"""The PyBullet scene: wall boxes, one client per simulator, determinism, memory, silence."""

import math

import numpy as np
import pytest

from pcnav.config import RobotConfig, bundled
from pcnav.errors import PcnavError
from pcnav.sim import robot as robot_module
from pcnav.sim.scene import wall_boxes
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import World

ARENA = (-1.1, 1.1, -1.5, 1.5)


def segment_distance(p, walls):
    """(P, K) distance from points (P, 2) to segments (K, 4), m."""
    p = np.asarray(p, float).reshape(-1, 2)[:, None, :]
    a, d = walls[None, :, :2], walls[None, :, 2:] - walls[None, :, :2]
    t = np.clip(((p - a) * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    return np.linalg.norm(p - a - t[..., None] * d, axis=-1)


def cluttered_world(n_walls=20, seed=0, length=0.25, gap=0.10, thickness=0.01):
    """A world of ``n_walls`` random walls, each ``gap`` from every other wall (test fixture)."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = ARENA
    probe = np.linspace(0.0, 1.0, 26)[:, None]
    walls = np.zeros((0, 4))
    boundary = World("b", ARENA, walls, np.zeros((0, 2)), np.zeros(2), 0.1, thickness).boundary()
    while len(walls) < n_walls:
        c = rng.uniform([x0, y0], [x1, y1])
        a = rng.uniform(0.0, np.pi)
        h = 0.5 * length * np.array([np.cos(a), np.sin(a)])
        w = np.concatenate([c - h, c + h])
        points = w[:2] + probe * (w[2:] - w[:2])
        others = np.vstack([boundary, walls])
        if segment_distance(points, others).min() >= gap:
            walls = np.vstack([walls, w])
    return World(f"random{seed}", ARENA, walls, np.zeros((0, 2)), np.array([0.5, 1.0]), 0.1,
                 thickness)


def free_positions(world, n, clearance, seed):
    """(n, 2) random positions at least ``clearance`` from every wall box (m)."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = world.arena
    found = []
    while len(found) < n:
        p = rng.uniform([x0, y0], [x1, y1], size=(4 * n, 2))
        d = segment_distance(p, world.segments()).min(axis=1) - 0.5 * world.wall_thickness
        found.extend(p[d > clearance])
    return np.array(found[:n])


def rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024


def test_wall_boxes_are_centred_on_segments():
    world = World("w", ARENA, np.array([[0.0, 0.0, 0.0, 0.25]]), np.zeros((0, 2)),
                  np.zeros(2), 0.1, 0.01)
    centres, yaws, lengths = wall_boxes(world)
    assert len(centres) == 5  # four boundary walls first
    np.testing.assert_allclose(centres[0], [0.0, -1.5])
    np.testing.assert_allclose(lengths[:4], [2.2, 3.0, 2.2, 3.0])
    np.testing.assert_allclose(centres[4], [0.0, 0.125])
    assert yaws[4] == pytest.approx(math.pi / 2) and lengths[4] == pytest.approx(0.25)


def test_walls_share_collision_shapes_and_block_the_robot():
    world = cluttered_world(20, seed=1)
    with Simulator(world, RobotConfig(shape="body")) as sim:
        assert len(sim.scene._shapes) == 3  # 2.2 m, 3.0 m and 0.25 m boxes
        assert len(sim.scene.walls) == 24
        # The kinematic body pushed into the middle of a wall touches it (the robot's own
        # move: Simulator.step would drive only the room the mask sees, here none).
        x, y = 0.5 * (world.walls[0, :2] + world.walls[0, 2:])
        sim.reset((x - 0.08, y))
        assert sim.robot.execute(0) > 0
        sim.reset((x - 0.08, y))
        assert sim.step(0) == 0 and sim.true_pose()[0] < x


def test_connect_prints_nothing(capfd):
    with Simulator(cluttered_world(2), RobotConfig(motion="dynamic", shape="body")):
        pass
    out, _ = capfd.readouterr()
    assert out == ""


def test_simulators_side_by_side_share_nothing():
    world = cluttered_world(5, seed=2)
    cfg = RobotConfig(motion="dynamic", shape="body")
    with Simulator(world, cfg) as a, Simulator(world, cfg) as b:
        assert a.client._client != b.client._client
        a.reset((0.0, 0.0))
        b.reset((0.0, 0.0))
        before = b.true_pose()
        a.step(2)
        np.testing.assert_array_equal(b.true_pose(), before)
        assert a.true_pose()[1] == pytest.approx(0.08, abs=0.005)


def run(sim, actions, start=(0.0, -1.0)):
    sim.reset(start)
    for a in actions:
        sim.step(a)
    return np.concatenate([sim.true_pose(), sim.pose()])


def test_same_commands_give_the_same_state():
    world = cluttered_world(0)
    cfg = RobotConfig(motion="dynamic", shape="body")
    actions = [2, 3, 1, 0, 7, 2, 4, 5]
    with Simulator(world, cfg) as a, Simulator(world, cfg) as b:
        first = run(a, actions)
        np.testing.assert_array_equal(first, run(b, actions))
        run(a, [6, 6, 1])
        np.testing.assert_array_equal(first, run(a, actions))  # reset forgets the past


def test_memory_flat_over_1000_world_loads():
    worlds = [cluttered_world(20, seed=s) for s in range(4)]
    with Simulator(worlds[0], RobotConfig(motion="dynamic", shape="body")) as sim:
        for k in range(100):
            sim.load_world(worlds[k % 4])
        before = rss_mb()
        for k in range(1000):
            sim.load_world(worlds[k % 4])
        assert rss_mb() - before < 20.0
        assert sim.world is worlds[3]
        sim.reset(free_positions(worlds[3], 1, 0.2, seed=0)[0])
        mask = sim.action_mask()
        assert mask.any() and sim.step(int(np.argmax(mask))) == 0


def test_urdf_is_found_and_its_absence_is_reported(monkeypatch, tmp_path):
    assert robot_module.urdf_path().name == "pcnav_diffdrive.urdf"
    monkeypatch.setattr(bundled, "folder", lambda kind: tmp_path)
    with pytest.raises(PcnavError, match="robot URDF not found"):
        robot_module.urdf_path()


def test_walls_near_are_those_within_reach():
    world = World("w", ARENA, np.array([[0.0, 0.0, 0.0, 0.25]]), np.zeros((0, 2)),
                  np.zeros(2), 0.1, 0.01)
    with Simulator(world, RobotConfig(shape="body")) as sim:
        walls = sim.scene.walls  # boundary south, east, north, west, then the interior wall
        # 0.2 m east of the interior wall's centre line: its face is 0.195 m away.
        assert sim.scene.walls_near((0.2, 0.1), 0.196) == [walls[4]]
        assert sim.scene.walls_near((0.2, 0.1), 0.194) == []
        # Beyond its end: 0.2 m to the segment, less half the thickness (a bound that
        # never misses a wall; the box's end face is 0.2 m away).
        assert sim.scene.walls_near((0.0, 0.45), 0.194) == []
        assert sim.scene.walls_near((0.0, 0.45), 0.196) == [walls[4]]
        assert sim.scene.walls_near((1.0, -1.4), 0.1) == [walls[0], walls[1]]
