"""The planner: minimum actions (A*) under the simulator's mask, and the Euclidean bound."""

import math
from pathlib import Path

import numpy as np
import pytest

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import HEADINGS, Footprint, action_mask, free_distances, wall_distances
from pcnav.sim.planner import (
    OCTILE_MAX,
    euclidean_shortest,
    inflated_walls,
    min_actions,
    octile,
    optimal_path,
)
from pcnav.sim.world import World, load_world
from pcnav.sim.worldgen import generate_world

REF = Path(__file__).resolve().parents[2] / "shared/reference/scs"
POINT = footprint_of(RobotConfig(shape="point"))
BODY = footprint_of(RobotConfig(shape="body"))
ARENA = (-1.1, 1.1, -1.5, 1.5)


def world(walls=(), goal=(0.5, 1.0), starts=((1.0, -1.4),), thickness=0.01):
    return World("t", ARENA, np.array(walls, dtype=float).reshape(-1, 4),
                 np.array(starts, dtype=float), np.array(goal, dtype=float), 0.1, thickness)


def test_hand_computed_minimum_actions_in_the_open():
    # 0.45 m east: 5 moves reach x = 0.40, 0.05 from the goal; 4 moves leave 0.13.
    assert min_actions(world(goal=(0.45, 0.0)), (0.0, 0.0), POINT) == 5
    # 0.424 m diagonally: 4 moves (0.32 m) stay 0.104 > 0.1 away, 5 reach it.
    assert min_actions(world(goal=(0.3, 0.3)), (0.0, 0.0), POINT) == 5
    assert min_actions(world(goal=(0.05, 0.0)), (0.0, 0.0), POINT) == 0


def test_optimal_path_is_made_of_free_lattice_moves_and_ends_in_the_goal():
    w = world(walls=[[0.4, 0.0, 1.1, 0.0]])  # a wall across the way to the goal
    for fp in (POINT, BODY):
        path = optimal_path(w, w.starts[0], fp)
        moves = np.diff(path, axis=0)
        unit = 0.08 * np.stack([np.cos(HEADINGS), np.sin(HEADINGS)], axis=1)
        for p, m in zip(path[:-1], moves, strict=True):
            j = np.argmin(np.linalg.norm(unit - m, axis=1))
            assert np.linalg.norm(unit[j] - m) < 1e-9
            free = free_distances(p, w.edges(), fp, 2.0)
            assert action_mask(free, 0.08, fp.clearance)[j]
        assert w.at_goal(path[-1]) and not any(w.at_goal(p) for p in path[:-1])
        assert min_actions(w, w.starts[0], fp) == len(path) - 1
        # The wall forces a detour: more actions than in the open.
        assert len(path) - 1 > min_actions(world(), w.starts[0], fp)


def test_start_on_the_exact_tolerance_is_blocked_on_both_sides():
    # Start 1 is 1.1 - 1.0 = 0.10000000000000009 m from the east wall, start 2 is
    # 0.09999999999999998 m from the west wall: the point robot's rule "free > 0.10"
    # with the 1e-9 tolerance blocks both, symmetrically.
    w = world(thickness=0.0)
    for xy, j in (((1.0, -1.4), 0), ((-1.0, -1.4), 4)):
        mask = action_mask(free_distances(np.array(xy), w.edges(), POINT, 2.0), 0.08,
                           POINT.clearance)
        assert not mask[j] and mask[2]


def test_search_gives_up_after_max_nodes():
    # The goal is geometrically reachable, but through a gap (0.06 m) the body cannot use.
    gap = [[-1.1, 0.0, -0.03, 0.0], [0.03, 0.0, 1.1, 0.0]]
    w = world(walls=gap)
    assert min_actions(w, (1.0, -1.4), POINT) > 32
    with pytest.raises(WorldError, match="no path to the goal found within 300 lattice nodes"):
        min_actions(w, (1.0, -1.4), BODY, max_nodes=300)


def test_unreachable_goal_is_a_world_error():
    box = [[0.3, 0.8, 0.7, 0.8], [0.7, 0.8, 0.7, 1.2], [0.7, 1.2, 0.3, 1.2], [0.3, 1.2, 0.3, 0.8]]
    with pytest.raises(WorldError, match="cannot reach the goal"):
        min_actions(world(walls=box), (1.0, -1.4), POINT)
    with pytest.raises(WorldError, match="cannot reach the goal"):
        euclidean_shortest(world(walls=box), (1.0, -1.4), POINT)


def test_octile_norm_and_its_bound():
    assert octile(np.array([3.0, -4.0])) == pytest.approx(4.0 + (math.sqrt(2) - 1) * 3.0)
    ang = np.linspace(0, 2 * np.pi, 721)
    ratio = octile(np.stack([np.cos(ang), np.sin(ang)], axis=1))
    assert ratio.min() == pytest.approx(1.0) and ratio.max() == pytest.approx(OCTILE_MAX)


def test_euclidean_in_the_open_is_the_straight_line_minus_the_radius():
    w = world()
    assert euclidean_shortest(w, (1.0, -1.4), POINT) == pytest.approx(
        math.hypot(0.5, 2.4) - 0.1, abs=1e-12)


def test_euclidean_around_a_thin_wall_hand_computed():
    wall = [[0.0, -0.5, 0.0, 0.5]]
    t = 0.01
    w = world(walls=wall, goal=(0.5, 0.0), thickness=t)
    # Point robot: over a corner of the box, across its end, down to the goal.
    exact = 2 * math.hypot(0.5 - t / 2, 0.5) + t - 0.1
    assert euclidean_shortest(w, (-0.5, 0.0), POINT) == pytest.approx(exact, abs=1e-12)
    # A body of radius 0.05 round a zero-thickness wall: two tangents and an arc of the
    # end circle. The chords of the inscribed polygon keep it a lower bound within 2 mm.
    w0 = world(walls=wall, goal=(0.5, 0.0), thickness=0.0)
    rho, d = 0.05, math.sqrt(0.5)
    tangent_arc = 2 * math.sqrt(d * d - rho * rho) + rho * (3 * math.pi / 2
                                                           - 2 * math.acos(rho / d)) - 0.1
    got = euclidean_shortest(w0, (-0.5, 0.0), Footprint(radius=rho, clearance=0.07))
    assert tangent_arc - 2e-3 < got <= tangent_arc + 1e-12


def test_inflated_walls_are_convex_and_inside_the_grown_box():
    w = world(walls=[[0.0, 0.0, 0.2, 0.15]])
    for poly in inflated_walls(w, 0.05):
        e = np.roll(poly, -1, axis=0) - poly
        f = np.roll(e, -1, axis=0)
        assert (e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0] > 0).all()  # convex, CCW
        assert (wall_distances(poly, w.walls, w.wall_thickness) <= 0.05 + 1e-12).all()


@pytest.mark.parametrize("seed", [1, 2])
def test_euclidean_is_a_lower_bound_on_the_lattice_path(seed):
    w = generate_world(20, seed)
    for fp in (POINT, BODY):
        for s in w.starts:
            assert euclidean_shortest(w, s, fp) <= min_actions(w, s, fp) * 0.08 + 1e-9


@pytest.mark.skipif(not REF.is_dir(), reason="../shared/reference/scs not present")
@pytest.mark.parametrize("maze", ["open", "M104", "M204", "M100", "M200"])
@pytest.mark.parametrize("thickness", [0.0, 0.01])
def test_the_authors_minimum_actions(maze, thickness):
    w = load_world(REF / f"{maze}.xml", defaults=WorldConfig(wall_thickness=thickness),
                   footprint=POINT)
    assert [min_actions(w, s, POINT) for s in w.starts] == [32, 37, 23, 13]
