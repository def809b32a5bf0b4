"""The planner: minimum actions (A*) under the simulator's mask, and the Euclidean bound."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from authors_format import REFERENCE, needs_reference, shipped_as_xml

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import HEADINGS, Footprint, action_mask, free_distances, wall_distances
from pcnav.sim import plan_cache, planner
from pcnav.sim.lattice_search import geodesic
from pcnav.sim.planner import Lattice, SearchLimitError, min_actions, optimal_path
from pcnav.sim.visibility import OCTILE_MAX, euclidean_shortest, inflated_walls, octile
from pcnav.sim.world import World, load_world
from pcnav.sim.worldgen import generate_world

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


def test_search_gives_up_after_max_nodes_naming_the_setting(monkeypatch):
    monkeypatch.setenv("PCNAV_CACHE", "")  # plan afresh
    monkeypatch.setattr(plan_cache, "_MEMORY", {})
    w = world(walls=[[-0.6, 0.0, 1.1, 0.0]])  # a detour round the wall's west end
    with pytest.raises(SearchLimitError, match=r"no path to the goal found within 30 "
                       r"lattice nodes of 0.08 m moves \(world.planner_nodes\)"):
        min_actions(w, (1.0, -1.4), POINT, max_nodes=30)
    assert min_actions(w, (1.0, -1.4), POINT) > 32


def test_a_gap_narrower_than_the_body_is_refused_at_once():
    # The goal is geometrically reachable, but through a gap (0.06 m) the body cannot use:
    # the walls grown by its footprint close it, with no search.
    gap = [[-1.1, 0.0, -0.03, 0.0], [0.03, 0.0, 1.1, 0.0]]
    w = world(walls=gap)
    assert min_actions(w, (1.0, -1.4), POINT) > 32
    with pytest.raises(WorldError, match="grown by the robot's footprint close every way"):
        min_actions(w, (1.0, -1.4), BODY, max_nodes=300)


def pipe(half_width=0.03):
    """A serpentine pipe: three legs along y = -0.4, 0, 0.4 from x = -0.8 to 0.8, joined
    by connectors up x = 0.8 and x = -0.8; walls of zero thickness half_width from the
    centre lines."""
    w, a, b = half_width, 0.8, 0.4
    walls = [[-a - w, -b - w, a + w, -b - w], [-a - w, -b + w, a - w, -b + w],
             [-a - w, -b - w, -a - w, -b + w],  # leg 1 and its west end
             [a + w, -b - w, a + w, w], [a - w, -b + w, a - w, -w],  # connector 1
             [-a - w, -w, a - w, -w], [-a + w, w, a + w, w],  # leg 2
             [-a - w, -w, -a - w, b + w], [-a + w, w, -a + w, b - w],  # connector 2
             [-a + w, b - w, a + w, b - w], [-a - w, b + w, a + w, b + w],
             [a + w, b - w, a + w, b + w]]  # leg 3 and its east end
    return world(walls=walls, goal=(a, b), starts=((-a, -b),), thickness=0.0)


def test_hand_computed_minimum_actions_through_a_serpentine():
    # 0.03 m from the walls on each side, every diagonal ray meets a wall within
    # 0.03 sqrt(2) < step + margin = 0.10 m, and every move across a leg within 0.03 m:
    # the point robot moves only along the centre lines, in steps of 0.08 m. Leg 1 is
    # 1.6 m (20 moves), connector 1 0.4 m (5), leg 2 20, connector 2 5; along leg 3, 18
    # moves reach x = 0.64, 0.16 m from the goal, and the 19th x = 0.72, inside its
    # 0.1 m. (Diagonals cannot cut a corner either: from 0.08 m before a junction's
    # centre, the ray at 45 degrees meets the leg's inner wall 0.05 m before its end.)
    w = pipe()
    path = optimal_path(w, w.starts[0], POINT)
    assert len(path) - 1 == 20 + 5 + 20 + 5 + 19
    moves = np.diff(path, axis=0)
    assert np.allclose(np.abs(moves).max(axis=1), 0.08) and np.allclose(moves.prod(axis=1), 0)
    # Wide open (0.1 m each side), diagonals cut the corners: fewer moves.
    assert min_actions(pipe(0.1), (-0.8, -0.4), POINT) < 69


def test_the_compiled_mask_is_the_simulators_rule():
    w = generate_world(20, 3)
    rng = np.random.default_rng(0)
    points = rng.uniform((-2.1, -2.5), (2.1, 2.5), size=(600, 2))  # some outside the arena
    for fp in (POINT, BODY):
        lattice = Lattice(w, fp, 0.08)
        expected = [action_mask(free_distances(p, w.edges(), fp, 0.08 + fp.clearance + 1.0),
                                0.08, fp.clearance) for p in points]
        assert (lattice.masks(points) == np.array(expected)).all()


def test_the_heuristic_is_a_lower_bound_tighter_than_the_straight_line():
    w = world(walls=[[-0.6, 0.0, 1.1, 0.0], [-1.1, 0.6, 0.6, 0.6]])
    for fp in (POINT, BODY):
        data, mode, _ = planner._heuristic(w, fp, w.starts[0], "geodesic")
        bound = (geodesic(*w.starts[0], np.inf, *data) - OCTILE_MAX * 0.1) / 0.08
        assert mode == 1
        assert octile(w.goal - w.starts[0]) / 0.08 + 10 < bound <= min_actions(w, w.starts[0], fp)


def test_a_wall_behind_the_goal_leaves_the_straight_heuristic():
    # The wall's far side lies 0.055 m from the goal: a point of the goal disc beyond it
    # does not see the centre, so the geodesic to the centre is no bound there.
    w = world(walls=[[0.3, 1.05, 0.7, 1.05], [-0.6, 0.0, 1.1, 0.0]])
    assert planner._heuristic(w, POINT, w.starts[0], "geodesic")[1] == 0
    assert min_actions(w, w.starts[0], POINT) == min_actions(
        world(walls=[[-0.6, 0.0, 1.1, 0.0]]), w.starts[0], POINT)


def test_a_long_plan_is_kept_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("PCNAV_CACHE", str(tmp_path))
    monkeypatch.setattr(plan_cache, "CACHE_NODES", 0)  # keep every plan
    monkeypatch.setattr(plan_cache, "_MEMORY", {})
    w = world(walls=[[-0.6, 0.0, 1.1, 0.0]])
    path = optimal_path(w, (1.0, -1.4), POINT)
    assert len(list(tmp_path.glob("*.json"))) == 1
    monkeypatch.setattr(plan_cache, "_MEMORY", {})
    monkeypatch.setattr(planner, "_astar", None)  # no planning from here on
    assert (optimal_path(w, (1.0, -1.4), POINT) == path).all()
    with pytest.raises(TypeError):  # another robot: another plan
        optimal_path(w, (1.0, -1.4), BODY)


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


@pytest.mark.parametrize("maze", ["M000", "M104", "M204"])
@pytest.mark.parametrize("thickness", [0.0, 0.01])
def test_minimum_actions_of_a_maze_in_the_authors_xml_are_its_tomls(tmp_path, maze, thickness):
    cfg = WorldConfig(wall_thickness=thickness)
    xml = load_world(shipped_as_xml(tmp_path, maze), defaults=cfg, footprint=POINT)
    toml = load_world(Path(__file__).resolve().parents[1] / f"worlds/{maze}.toml",
                      footprint=POINT)
    toml = dataclasses.replace(toml, wall_thickness=thickness)
    assert [min_actions(xml, s, POINT) for s in xml.starts] == \
        [min_actions(toml, s, POINT) for s in toml.starts]


@needs_reference
@pytest.mark.parametrize("maze", ["open", "M104", "M204", "M100", "M200"])
@pytest.mark.parametrize("thickness", [0.0, 0.01])
def test_the_authors_minimum_actions(maze, thickness):
    w = load_world(REFERENCE / f"{maze}.xml", defaults=WorldConfig(wall_thickness=thickness),
                   footprint=POINT)
    assert [min_actions(w, s, POINT) for s in w.starts] == [32, 37, 23, 13]
