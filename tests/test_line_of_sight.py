"""Line-of-sight place fields (place_cells.fields = "line_of_sight"): no field reaches
through a wall, against hand-computed activations."""

import math

import numpy as np
import pytest

from pcnav.config import PlaceCellConfig, RobotConfig
from pcnav.core.place_cells import PlaceCells, sees, uncovered_spot
from pcnav.geometry import narrow_gaps
from pcnav.sim.world import World

ALPHA = 0.001
WALL = np.array([[0.0, -0.5, 0.0, 0.5]])  # along x = 0, 1 cm thick


def two_cells(walls=WALL, thickness=0.01):
    """Cells at (-0.05, 0) and (0.05, 0), fields of 0.16 m, either side of the wall."""
    return PlaceCells([[-0.05, 0.0], [0.05, 0.0]], [0.16, 0.16], ALPHA, walls, thickness)


def world(walls, arena=(-1.0, 1.0, -1.0, 1.0), thickness=0.01):
    return World("w", arena, np.asarray(walls, float).reshape(-1, 4), np.array([[-0.5, 0.0]]),
                 np.array([0.5, 0.0]), 0.1, thickness)


def test_a_field_does_not_reach_across_a_wall():
    idx, raw, p = two_cells().activations([0.02, 0.0])  # right of the wall
    assert list(idx) == [1]
    assert raw[0] == pytest.approx(math.exp(math.log(ALPHA) * 0.03 ** 2 / 0.16 ** 2))
    assert p[0] == 1.0
    idx, raw, _ = PlaceCells([[-0.05, 0.0], [0.05, 0.0]], [0.16, 0.16], ALPHA).activations(
        [0.02, 0.0])  # disc fields: both
    assert list(idx) == [0, 1]
    assert raw[0] == pytest.approx(math.exp(math.log(ALPHA) * 0.07 ** 2 / 0.16 ** 2))


def test_a_field_reaches_round_the_end_of_a_wall():
    short = two_cells(np.array([[0.0, -0.5, 0.0, 0.03]]))  # the wall ends at y = 0.03
    assert list(short.activations([0.03, 0.1])[0]) == [0, 1]  # the line passes above it
    assert list(short.activations([0.03, 0.0])[0]) == [1]


def test_sees_clips_the_segment_to_the_wall_box():
    boxes = np.array([[0.0, 0.0, 0.0, 1.0, 0.5, 0.005]])  # centre, direction, half sizes
    ptr, index = np.array([0, 1]), np.array([0])
    assert not sees(ptr, index, boxes, 0, -0.1, 0.0, 0.1, 0.0)   # straight through
    assert sees(ptr, index, boxes, 0, -0.1, 0.6, 0.1, 0.6)       # past its end
    assert not sees(ptr, index, boxes, 0, -0.1, 0.0, -0.005, 0.0)  # touches its face
    assert sees(ptr, index, boxes, 0, -0.1, 0.0, -0.0051, 0.0)   # stops short of it
    assert sees(ptr, index, boxes, 0, -0.1, 0.0, -0.1, 0.4)      # runs beside it
    assert not sees(ptr, index, boxes, 0, 0.0, 0.2, 0.3, 0.2)    # starts inside it


def test_a_cell_centred_in_a_wall_is_never_active():
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.16, 0.16], ALPHA, WALL, 0.01)
    for x in (-0.1, -0.02, 0.02, 0.1):
        assert 0 not in cells.activations([x, 0.05])[0]
    assert not cells.fields_containing([0.05, 0.0])[0] and cells.fields_containing([0.05, 0])[1]
    table = cells.centre_activations()
    assert list(table.indices[table.indptr[1]:table.indptr[2]]) == [1]


def test_for_world_uses_the_map_walls_only_when_asked():
    w = world(WALL)
    disc = PlaceCells.for_world(PlaceCellConfig(), w)
    sight = PlaceCells.for_world(PlaceCellConfig(fields="line_of_sight"), w)
    assert not disc.line_of_sight and sight.line_of_sight and len(disc) == len(sight)
    a, b = disc.centre_activations(), sight.centre_activations()
    assert len(b.indices) < len(a.indices)
    # every row of the line-of-sight table is the disc row without the cells behind the wall
    for i in range(len(sight)):
        row = set(b.indices[b.indptr[i]:b.indptr[i + 1]])
        assert row <= set(a.indices[a.indptr[i]:a.indptr[i + 1]])
        for j in row:
            assert np.sign(sight.centres[j, 0]) * np.sign(sight.centres[i, 0]) >= 0 \
                or abs(sight.centres[i, 1]) > 0.5 or abs(sight.centres[j, 1]) > 0.5 \
                or abs(sight.centres[i, 0]) <= 0.005


def test_the_coverage_check_sees_space_whose_fields_are_all_behind_walls():
    # A 4 cm slot between two walls 0.6 m long, no centre in it: every field that
    # contains its middle is centred outside, behind a wall; disc fields cover it all.
    slot = [[-0.3, 0.02, 0.3, 0.02], [-0.3, -0.02, 0.3, -0.02]]
    centres = [(x, y) for x in np.arange(-0.3, 0.31, 0.1) for y in (-0.1, 0.1)]
    arena = (-0.35, 0.35, -0.15, 0.15)
    disc = PlaceCells(centres, [0.16] * len(centres), ALPHA)
    assert uncovered_spot(disc, world(slot, arena)) is None
    sight = PlaceCells(centres, disc.radii, ALPHA, np.array(slot), 0.01)
    (x, y), depth = uncovered_spot(sight, world(slot, arena))
    assert depth == 0.0 and abs(y) < 0.015 and abs(x) < 0.3


def test_narrow_gaps_closes_a_gap_too_narrow_by_hand():
    # A wall along y = 0 ending at x = 0.9, the arena's side at x = 1.0: boxes 1 cm thick
    # lie 0.09 m apart, the gap runs from the wall's end to its foot on the side.
    side, wall = [1.0, -1.0, 1.0, 1.0], [0.0, 0.0, 0.9, 0.0]
    gaps = narrow_gaps(np.array([side, wall]), 0.01, 0.14)
    assert gaps.shape == (1, 4)
    assert sorted(map(tuple, gaps.reshape(2, 2).round(12))) == [(0.9, 0.0), (1.0, 0.0)]
    assert len(narrow_gaps(np.array([side, wall]), 0.01, 0.08)) == 0  # wide enough
    touching = [0.0, 0.0, 1.0, 0.0]  # reaches the side: no gap, nothing to close
    assert len(narrow_gaps(np.array([side, touching]), 0.01, 0.14)) == 0


def test_footprint_fields_do_not_reach_across_a_gap_the_body_cannot_pass():
    # The wall ends 0.1 m from the arena's side at x = 1: the point passes, the body's
    # footprint (2 x 0.07 m) does not. A cell above the gap, the robot below it, the
    # segment between them past the wall's end.
    w = world([[0.0, 0.05, 0.9, 0.05]])
    above, below = np.array([0.9, 0.11]), np.array([0.95, -0.02])
    robot = RobotConfig(shape="body", motion="dynamic")
    body = PlaceCells.for_world(PlaceCellConfig(fields="footprint"), w, robot)
    sight = PlaceCells.for_world(PlaceCellConfig(fields="line_of_sight"), w, robot)
    point = PlaceCells.for_world(PlaceCellConfig(fields="footprint"), w, RobotConfig())
    for cells in (body, sight, point):
        assert len(cells) == len(sight)
    i = int(np.argmin(np.linalg.norm(body.centres - above, axis=1)))
    assert np.linalg.norm(body.centres[i] - below) < 0.16  # its disc reaches the robot
    assert sight.fields_containing(below)[i] and point.fields_containing(below)[i]
    assert not body.fields_containing(below)[i]
    # away from the gap the footprint fields are the line-of-sight fields
    for xy in ([-0.5, 0.3], [-0.5, -0.3], [0.5, -0.6]):
        assert list(body.activations(xy)[0]) == list(sight.activations(xy)[0])


def test_the_coverage_check_keeps_to_where_the_footprint_fits():
    # Free space 5 cm deep between a wall and the arena's side (only a point fits), every field
    # that contains it centred outside: uncovered for a point, not for a 7 cm footprint.
    pocket = [[-0.3, 0.05, 0.25, 0.05]]
    centres = [(x, 0.15) for x in np.arange(-0.3, 0.31, 0.1)]
    arena = (-0.3, 0.3, 0.0, 0.2)
    cells = PlaceCells(centres, [0.16] * len(centres), ALPHA, np.array(pocket), 0.01)
    assert uncovered_spot(cells, world(pocket, arena)) is not None
    assert uncovered_spot(cells, world(pocket, arena), clearance=0.07) is None
