"""Scripted cases shared by the learning-core tests: the arena's walls, isolated place
cells and a random walk, all built without the simulator."""

import math

import numpy as np

from pcnav.config import PlaceCellConfig
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells

ARENA = (-1.1, 1.1, -1.5, 1.5)
BOUNDARY = np.array([[-1.1, -1.5, 1.1, -1.5], [1.1, -1.5, 1.1, 1.5],
                     [1.1, 1.5, -1.1, 1.5], [-1.1, 1.5, -1.1, -1.5]])
FAR = np.array([10.0, 10.0])  # a goal outside every field


def isolated(centres, path):
    """Isolated cells (r = 0.04 m) at ``centres`` and a path matrix from visiting them in
    ``path`` order: each step activates one cell only, so c = +-atan(1/2) exactly."""
    cells = PlaceCells(np.asarray(centres, dtype=float), np.full(len(centres), 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    matrix.update_along(cells, cells.centres[path])
    return cells, matrix


def random_walk_matrix(steps, seed=0):
    """The uniform grid and a path matrix from a ``steps``-step random walk of 0.08 m moves
    from the centre, with one wall across the arena; returns (cells, matrix, points)."""
    cells = PlaceCells.uniform(PlaceCellConfig(), ARENA)
    matrix = PathMatrix(cells, np.vstack([BOUNDARY, [[-0.5, 0.0, 0.5, 0.0]]]))
    rng = np.random.default_rng(seed)
    xy, points = np.zeros(2), []
    while len(points) < steps:
        step = 0.08 * np.array([math.cos(a := rng.integers(8) * math.pi / 4), math.sin(a)])
        if (np.abs(xy + step) < [1.0, 1.4]).all():
            xy = xy + step
            points.append(xy)
    matrix.update_along(cells, np.array(points))
    return cells, matrix, points
