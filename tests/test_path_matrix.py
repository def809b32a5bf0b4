"""Path matrix (docs/model.md section 4): Eq. 10, the obstacle inhibitor, sparse storage."""

import math

import numpy as np
import pytest
import scipy.sparse.csgraph
from scripted import ARENA, BOUNDARY

from pcnav.config import PlaceCellConfig
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells


def segment(a, b, step):
    n = int(np.ceil(np.linalg.norm(np.subtract(b, a)) / step))
    return np.linspace(a, b, n + 1)


def strength(matrix, i, j):
    return matrix.to_csr()[i, j]


def test_eq10_on_one_step_hand_computed():
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.1, 0.1], 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)))
    matrix.update_along(cells, np.array([[0.02, 0.0], [0.06, 0.0]]))
    # P'_A = 0.001^(d^2/r^2): 0.001^0.04 at t, 0.001^0.36 at t+1; P'_B: 0.001^0.64, 0.001^0.16.
    a_t, a_t1, b_t, b_t1 = (0.001 ** e for e in (0.04, 0.36, 0.64, 0.16))
    assert strength(matrix, 0, 1) == pytest.approx(math.atan((a_t1 + a_t) / 2 * (b_t1 - b_t)))
    assert strength(matrix, 1, 0) == pytest.approx(math.atan((b_t1 + b_t) / 2 * (a_t1 - a_t)))
    assert strength(matrix, 0, 1) > 0 > strength(matrix, 1, 0)


def test_moving_from_a_centre_toward_a_neighbour_builds_a_directed_connection():
    cells = PlaceCells.uniform(PlaceCellConfig(), ARENA)
    matrix = PathMatrix(cells, BOUNDARY)
    i, j = 250, 251  # j is i's east neighbour
    matrix.update_along(cells, segment(cells.centres[i], cells.centres[j], 0.02))
    assert strength(matrix, i, j) > 0
    assert strength(matrix, j, i) <= 0
    target, value = matrix.strongest_connections()
    assert target[i] == j and value[i] == strength(matrix, i, j)
    assert target[j] != i  # j points onward (to 252), never back


def test_a_wall_between_two_centres_keeps_their_connection_at_zero():
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.1, 0.1], 0.001)
    path = segment([0.0, 0.0], [0.1, 0.0], 0.02)
    open_matrix = PathMatrix(cells, np.zeros((0, 4)))
    open_matrix.update_along(cells, path)
    assert strength(open_matrix, 0, 1) > 0  # the control: without the wall they connect
    walled = PathMatrix(cells, np.array([[0.05, -0.1, 0.05, 0.1]]))
    walled.update_along(cells, path)  # the scripted path goes through the wall: O still holds
    assert walled.to_csr().nnz == 0
    assert not walled.inhibitor.any()


def test_border_cell_on_the_outer_wall_still_connects_to_its_neighbours():
    cells = PlaceCells.uniform(PlaceCellConfig(), ARENA)
    matrix = PathMatrix(cells, BOUNDARY)
    corner, east, north = 0, 1, 20  # cell 0 sits on the south-west corner of the arena
    assert (cells.centres[corner] == [-1.1, -1.5]).all()
    matrix.update_along(cells, segment(cells.centres[corner], cells.centres[east], 0.02))
    matrix.update_along(cells, segment(cells.centres[corner], cells.centres[north], 0.02))
    assert strength(matrix, corner, east) > 0 and strength(matrix, corner, north) > 0
    row = slice(matrix.indptr[corner], matrix.indptr[corner + 1])
    assert matrix.inhibitor[row].all()


def test_connections_only_through_candidates_and_a_too_long_step_is_refused():
    cells = PlaceCells.uniform(PlaceCellConfig(), ARENA)
    matrix = PathMatrix(cells, BOUNDARY, max_step=0.08)
    rng = np.random.default_rng(2)
    points = np.cumsum(np.vstack([[0.0, 0.0], rng.normal(0, 0.03, (200, 2))]), axis=0)
    points = np.clip(points, [-1.0, -1.4], [1.0, 1.4])
    matrix.update_along(cells, points)
    csr = matrix.to_csr()
    assert csr.shape == (560, 560) and csr.nnz > 0
    rows, cols = csr.nonzero()
    d = np.linalg.norm(cells.centres[rows] - cells.centres[cols], axis=1)
    assert (d < 0.16 + 0.16 + 0.08).all() and (rows != cols).all()
    far = cells.activations([0.0, 0.0]), cells.activations([0.5, 0.0])
    with pytest.raises(ValueError, match="step is too long"):
        matrix.update(far[0][0], far[0][1], far[1][0], far[1][1])


def test_a_clearance_cuts_segments_passing_close_to_a_wall_tip_and_nothing_else():
    # Centres (0, 0) and (0.2, 0); the wall's tip is 0.05 m above their segment's middle.
    cells = PlaceCells([[0.0, 0.0], [0.2, 0.0]], [0.12, 0.12], 0.001)
    tip_wall = np.array([[0.1, 0.05, 0.1, 0.3]])
    path = segment([0.0, 0.0], [0.2, 0.0], 0.02)
    for clearance, connected in ((0.0, True), (0.049, True), (0.051, False)):
        matrix = PathMatrix(cells, tip_wall, clearance=clearance, obstacles=tip_wall)
        matrix.update_along(cells, path)
        assert bool(strength(matrix, 0, 1) > 0) is connected, clearance
        assert bool(matrix.inhibitor.all()) is connected  # both directions, 1 or 0
    # Only the obstacles count: the same wall given as a plain wall (no crossing) is harmless.
    beside = PathMatrix(cells, tip_wall, clearance=0.1, obstacles=np.zeros((0, 4)))
    assert beside.inhibitor.all()


def test_the_wall_screen_gives_every_pair_the_dense_answer():
    """free_segments against every segment tested with every wall, in a cluttered world."""
    from pcnav.core.path_matrix import free_segments
    from pcnav.geometry import crosses_any_wall, segment_distances
    from pcnav.sim.worldgen import generate_world

    world = generate_world(40, seed=4)
    rng = np.random.default_rng(0)
    a = rng.uniform([-1.1, -1.5], [1.1, 1.5], (4000, 2))
    b = a + rng.uniform(-0.45, 0.45, (4000, 2))
    walls, obstacles = world.segments(), np.asarray(world.walls, dtype=float)
    crossing = crosses_any_wall(a, b, walls)
    near = segment_distances(np.hstack([a, b]), obstacles).min(axis=1) < 0.06
    assert 100 < crossing.sum() < 3900 and (near & ~crossing).sum() > 100
    np.testing.assert_array_equal(free_segments(a, b, walls, obstacles, 0.0), ~crossing)
    np.testing.assert_array_equal(free_segments(a, b, walls, obstacles, 0.06), ~crossing & ~near)


def test_the_footprint_inhibitor_cuts_a_gap_the_body_passes_and_the_centre_line_one_does_not():
    # A wall along y = 0 with a 0.16 m gap (x from 0 to 0.16): wider than the body's
    # 0.14 m sweep, but every line between the two cell columns (x = 0 and x = 0.1) that
    # crosses it passes within 0.075 m of a tip. The robot walks up the gap's middle.
    centres = [[x, y] for x in (0.0, 0.1) for y in (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)]
    cells = PlaceCells(centres, [0.16] * len(centres), 0.001)
    walls = np.array([[-1.0, 0.0, 0.0, 0.0], [0.16, 0.0, 1.0, 0.0]])
    below, above = [0, 6], [5, 11]  # the cells at y = -0.3 and y = 0.3
    for clearance, chained in ((0.0, True), (0.075, False)):
        matrix = PathMatrix(cells, walls, clearance=clearance, obstacles=walls)
        matrix.update_along(cells, segment([0.08, -0.3], [0.08, 0.3], 0.02))
        forward = matrix.to_csr()
        forward.data[forward.data < 0] = 0
        hops = scipy.sparse.csgraph.shortest_path(forward, unweighted=True, indices=below)
        assert bool(np.isfinite(hops[:, above]).all()) is chained, clearance
