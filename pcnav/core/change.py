"""The path matrix when the world changes after learning (docs/model.md section 6.3).

A trial of the change protocol learns its path matrix on world A; then walls are added
(a blocked route) or removed (a shortcut), and the trial goes on in world B with what it
learnt. What the matrix stored does not see the change:

- :func:`stale_connections` counts the connections that B's new walls cut: the stored
  pairs i -> j whose strength exceeds the replay threshold T and whose centre segment
  c_i c_j properly crosses a wall of B that A lacks (the inhibitor's test, section 4);
  replay keeps following them through the new wall;
- :func:`adopt_walls` is the modelling variant ``recompute``: O_ij computed again from
  B's walls (as the paper computes it once per world), every stored pair it blocks set
  to 0, so the matrix forgets what crosses B's new walls and may learn what a removed
  wall had blocked. The default, ``keep``, leaves A's O_ij (the paper's: O_ij is
  computed once, for the world the trial began in).

Walls are plain (K, 4) segments here: the learning core knows no simulator.
"""

from __future__ import annotations

import numpy as np

from pcnav.core.path_matrix import PathMatrix, free_segments
from pcnav.core.place_cells import PlaceCells
from pcnav.geometry import crosses_any_wall


def pair_ends(path_matrix: PathMatrix, cells: PlaceCells) -> tuple[np.ndarray, np.ndarray]:
    """The centres (M, 2) of the source and target cell of every stored pair (m)."""
    return cells.centres[path_matrix.rows], cells.centres[path_matrix.indices]


def crossing(path_matrix: PathMatrix, cells: PlaceCells, walls: np.ndarray) -> np.ndarray:
    """(M,) bool: each stored pair's centre segment properly crosses one of ``walls`` (K, 4)."""
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    if not len(walls):
        return np.zeros(len(path_matrix.values), dtype=bool)
    a, b = pair_ends(path_matrix, cells)
    return crosses_any_wall(a, b, walls)


def stale_connections(path_matrix: PathMatrix, cells: PlaceCells, new_walls: np.ndarray,
                      threshold: float) -> int:
    """How many stored pairs i -> j (each direction counts) have c_ij > ``threshold``
    (replay.threshold: what replay follows) and a centre segment that properly crosses one
    of ``new_walls`` (K, 4), the walls of B absent from A."""
    strong = path_matrix.values > threshold
    if not strong.any():
        return 0
    return int((crossing(path_matrix, cells, new_walls) & strong).sum())


def adopt_walls(path_matrix: PathMatrix, cells: PlaceCells, segments: np.ndarray,
                obstacles: np.ndarray, clearance: float, new_walls: np.ndarray,
                inhibited: bool = True) -> int:
    """The ``recompute`` variant, in place: O_ij from world B's ``segments`` (every wall of
    its map, boundary included) and, with ``clearance`` > 0, its interior ``obstacles``
    (the footprint inhibitor), every stored pair O_ij blocks set to 0. A matrix learnt
    without inhibitor (``inhibited`` false: the Johnson-Redish rule, every O_ij = 1) keeps
    it, and has the pairs that cross ``new_walls`` set to 0 once. Returns how many nonzero
    strengths were zeroed."""
    if not inhibited:
        blocked = crossing(path_matrix, cells, new_walls)
    else:
        a, b = pair_ends(path_matrix, cells)
        free = free_segments(a, b, np.asarray(segments, dtype=float).reshape(-1, 4),
                             np.asarray(obstacles, dtype=float).reshape(-1, 4), clearance)
        path_matrix.inhibitor = free
        blocked = ~free
    zeroed = int(np.count_nonzero(path_matrix.values[blocked]))
    path_matrix.values[blocked] = 0.0
    return zeroed
