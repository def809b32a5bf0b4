"""The maze generator: the recipe of docs/model.md section 1, deterministic, valid or refused."""

import numpy as np
import pytest

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import segment_distances
from pcnav.sim.world import validate
from pcnav.sim.worldgen import generate_world


def test_same_seed_same_world_other_seed_other_world():
    a, b, c = generate_world(10, 7), generate_world(10, 7), generate_world(10, 8)
    np.testing.assert_array_equal(a.walls, b.walls)
    assert not np.array_equal(a.walls, c.walls)


def test_walls_follow_the_recipe():
    cfg = WorldConfig()
    w = generate_world(20, 3)
    assert w.walls.shape == (20, 4)
    lengths = np.hypot(w.walls[:, 2] - w.walls[:, 0], w.walls[:, 3] - w.walls[:, 1])
    np.testing.assert_allclose(lengths, cfg.wall_length)
    d = segment_distances(w.walls, w.walls)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= cfg.wall_gap
    assert (segment_distances(w.walls, w.boundary()).min(axis=1) >= cfg.wall_gap - 1e-12).all()
    assert w.wall_thickness == cfg.wall_thickness and w.goal_radius == cfg.goal_radius


def test_generated_worlds_are_valid_for_both_robots():
    w = generate_world(10, 11)
    for shape in ("body", "point"):
        validate(w, footprint_of(RobotConfig(shape=shape)))


def test_segment_distances_hand_values():
    a = np.array([[0.0, 0.0, 1.0, 0.0]])
    b = np.array([[0.5, 0.3, 0.5, 1.0], [2.0, 0.0, 3.0, 0.0], [0.5, -1.0, 0.5, 1.0]])
    np.testing.assert_allclose(segment_distances(a, b), [[0.3, 1.0, 0.0]])


def test_impossible_requests_fail_clearly():
    with pytest.raises(WorldError, match="500 walls .* need at least .* the arena has"):
        generate_world(500, 0)
    with pytest.raises(WorldError, match="must be >= 0"):
        generate_world(-1, 0)
    # A start inside the boundary's clearance makes every layout invalid.
    cfg = WorldConfig(starts=((1.09, -1.4),))
    with pytest.raises(WorldError, match="after 3 layouts: 3 packed layouts all blocked"):
        generate_world(5, 0, cfg=cfg, max_layouts=3)


def test_wall_length_fixed_and_range():
    w = generate_world(8, 5, wall_length=(0.6, 0.6))
    lengths = np.hypot(w.walls[:, 2] - w.walls[:, 0], w.walls[:, 3] - w.walls[:, 1])
    np.testing.assert_allclose(lengths, 0.6)
    r = generate_world(12, 5, wall_length=(0.3, 0.7))
    lengths = np.hypot(r.walls[:, 2] - r.walls[:, 0], r.walls[:, 3] - r.walls[:, 1])
    assert lengths.min() >= 0.3 and lengths.max() <= 0.7 and np.ptp(lengths) > 0.1
    d = segment_distances(r.walls, r.walls)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= WorldConfig().wall_gap


def test_fixed_length_range_keeps_the_paper_recipe_stream():
    """A degenerate range draws no lengths: the shipped mazes come out of it unchanged."""
    np.testing.assert_array_equal(generate_world(10, 104).walls,
                                  generate_world(10, 104, wall_length=(0.25, 0.25)).walls)


def test_random_starts_and_goal_are_deterministic_valid_and_apart():
    kw = dict(wall_length=(0.5, 0.5), random_starts=4, random_goal=True, min_distance=0.9)
    a, b = generate_world(10, 21, **kw), generate_world(10, 21, **kw)
    np.testing.assert_array_equal(a.starts, b.starts)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert a.starts.shape == (4, 2)
    assert not np.allclose(a.goal, WorldConfig().goal)
    points = np.vstack([a.starts, a.goal])
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.9
    for shape in ("body", "point"):  # every start reaches the goal, for both robots
        validate(a, footprint_of(RobotConfig(shape=shape)))
    c = generate_world(10, 22, **kw)
    assert not np.array_equal(a.starts, c.starts)


def test_random_goal_alone_keeps_the_paper_starts():
    w = generate_world(5, 3, random_goal=True)
    np.testing.assert_array_equal(w.starts, np.array(WorldConfig().starts))
    assert np.linalg.norm(w.starts - w.goal, axis=1).min() >= 1.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(wall_length=(0.0, 0.5)), "--wall-length must be > 0"),
    (dict(wall_length=(0.6, 0.3)), "low <= high"),
    (dict(random_starts=-1), "--random-starts must be >= 0"),
    (dict(random_starts=30, min_distance=1.0), "30 starts and goal cannot be 1 m apart"),
    (dict(random_starts=2, min_distance=0.05), "must exceed the goal radius"),
    (dict(wall_length=(2.0, 2.0)), "need at least|no room"),
])
def test_impossible_generator_requests_are_refused(kwargs, message):
    with pytest.raises(WorldError, match=message):
        generate_world(20, 0, max_layouts=2, **kwargs)


def test_suite_members_are_fixed_by_the_seed():
    from pcnav.sim.worldgen import SUITE_CLASSES, SUITE_WORLDS_PER_CLASS, suite

    a, b = suite(3), suite(4)
    assert len(a) == len(SUITE_CLASSES) * SUITE_WORLDS_PER_CLASS >= 24
    assert [m.seed for m in a] == [3000 + k for k in range(len(a))]
    assert {m.seed for m in a}.isdisjoint(m.seed for m in b)
    assert len({m.name for m in a}) == len(a)
    assert {(m.walls, m.wall_length) for m in a} == set(SUITE_CLASSES)
    assert sum(m.random_points for m in a) == len(a) - len(SUITE_CLASSES)
    with pytest.raises(WorldError, match="--seed must be >= 0"):
        suite(-1)
