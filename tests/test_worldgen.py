"""The maze generator: the recipe of docs/model.md section 1, deterministic, valid or refused."""

import numpy as np
import pytest

from pcnav.config import RobotConfig, WorldConfig
from pcnav.errors import WorldError
from pcnav.geometry import Footprint, segment_distances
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
        validate(w, Footprint.of(RobotConfig(shape=shape)))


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
