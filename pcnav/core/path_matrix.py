"""The path matrix: what the robot remembers of its paths (docs/model.md section 4).

After every online step t -> t+1, for every pair i != j of cells active at t or t+1,

    c_ij <- O_ij * (c_ij + atan((P'_i(t+1) + P'_i(t)) / 2 * (P'_j(t+1) - P'_j(t))))

with the UNnormalised activations P'. O_ij, the obstacle inhibitor, is 0 when the
segment between the two centres properly crosses a wall. With a ``clearance`` > 0
(pcnav's body robot, ``[learning] inhibitor = 'footprint'``) it is also 0 when the
segment passes within ``clearance`` of one of the ``obstacles`` (the interior
walls): a robot of that radius could not follow it.

Which pairs can ever change: a cell active only at t and another active only at
t+1 can be up to r_i + r_j + |x_{t+1} - x_t| apart, so every ordered pair closer
than r_i + r_j + max_step is a *candidate*, and O is computed once for the
candidates here. A step that brings together cells farther apart than that (a step
longer than max_step) raises ValueError instead of being silently truncated.

The Johnson-Redish rule (``rule="johnson-redish"``, the rule this paper extends)
uses the activation at t+1 instead of the average of t and t+1,

    c_ij <- c_ij + atan(P'_i(t+1) * (P'_j(t+1) - P'_j(t))),

and has no obstacle inhibitor (``inhibitor=False``: every O_ij = 1).

Storage: the candidates in compressed sparse rows (``indptr``, ``indices``, with
ascending columns in each row) and their strengths ``values``; a candidate blocked
by a wall keeps the value 0 for ever.
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree

from pcnav.config import RobotConfig
from pcnav.core.place_cells import PlaceCells
from pcnav.geometry import crosses_any_wall, segment_distances

RULES = ("paper", "johnson-redish")
"""Path-matrix learning rules: the paper's Eq. 10 and Johnson & Redish's original."""



def too_long_step(key: int, n_cells: int, max_step: float) -> ValueError:
    """The error of an update bringing together the cells of pair key = i * n_cells + j."""
    return ValueError(
        f"path matrix: cells {key // n_cells} and {key % n_cells} are both active across one "
        f"step but farther apart than r_i + r_j + max_step ({max_step} m): the step is too long")


SCREEN_TILE = 0.5
"""Side (m) of the square tiles by which :func:`free_segments` screens the walls."""


def free_segments(a: np.ndarray, b: np.ndarray, walls: np.ndarray, obstacles: np.ndarray | None,
                  clearance: float) -> np.ndarray:
    """(M,) bool O_ij of the segments a[m] -> b[m]: no proper crossing of one of ``walls``
    (K, 4) and, with clearance > 0, no point within ``clearance`` of one of ``obstacles``.

    The same answer as testing every segment against every wall, in time that grows
    with the segments and the walls near them: segments are grouped by the tile of
    their first end, and each group is tested against the walls whose bounding boxes
    come within its reach (the longest segment plus the clearance plus 1 um) of the
    tile; a wall farther can neither cross a segment nor come within the clearance.
    """
    free = np.ones(len(a), dtype=bool)
    if len(a) == 0:
        return free
    checks = [(walls, None)]
    if clearance > 0.0 and obstacles is not None and len(obstacles):
        checks.append((obstacles, clearance))
    reach = float(np.linalg.norm(b - a, axis=1).max()) + clearance + 1e-6
    origin = a.min(axis=0)
    tile = np.floor((a - origin) / SCREEN_TILE).astype(np.int64)
    key = tile[:, 0] * (tile[:, 1].max() + 1) + tile[:, 1]
    order = np.argsort(key, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(key[order]) != 0])
    for group in np.split(order, starts[1:]):
        low = origin + tile[group[0]] * SCREEN_TILE - reach
        high = low + SCREEN_TILE + 2 * reach
        for segments, within in checks:
            near = ((np.minimum(segments[:, 0], segments[:, 2]) <= high[0])
                    & (np.maximum(segments[:, 0], segments[:, 2]) >= low[0])
                    & (np.minimum(segments[:, 1], segments[:, 3]) <= high[1])
                    & (np.maximum(segments[:, 1], segments[:, 3]) >= low[1]))
            if not near.any():
                continue
            if within is None:
                free[group] &= ~crosses_any_wall(a[group], b[group], segments[near])
            else:
                distances = segment_distances(np.hstack([a[group], b[group]]), segments[near])
                free[group] &= distances.min(axis=1) >= within
    return free


class PathMatrix:
    """A sparse N x N matrix of connection strengths c_ij, zero at the start of a trial.

    cells: the place cells; walls: (K, 4) wall segments including the arena's
    boundary; max_step: the longest step between two updates (m); rule: one of
    RULES; inhibitor: whether O_ij blocks connections across walls; clearance (m):
    O_ij also blocks segments closer than this to one of ``obstacles`` (K', 4).
    """

    def __init__(self, cells: PlaceCells, walls: np.ndarray,
                 max_step: float = RobotConfig.step,
                 rule: str = "paper", inhibitor: bool = True, clearance: float = 0.0,
                 obstacles: np.ndarray | None = None):
        if rule not in RULES:
            raise ValueError(f"path matrix rule must be one of {RULES}, not {rule!r}")
        self.n_cells = len(cells)
        self.max_step = float(max_step)
        self.rule = rule
        centres, radii = cells.centres, cells.radii
        reach = 2.0 * radii.max() + self.max_step
        pairs = cKDTree(centres).query_pairs(reach, output_type="ndarray").reshape(-1, 2)
        i, j = pairs[:, 0], pairs[:, 1]
        distance = np.linalg.norm(centres[i] - centres[j], axis=1)
        close = distance <= radii[i] + radii[j] + self.max_step + 1e-12
        i, j = i[close], j[close]
        free = free_segments(centres[i], centres[j], np.asarray(walls, dtype=float).reshape(-1, 4),
                             None if obstacles is None else
                             np.asarray(obstacles, dtype=float).reshape(-1, 4), clearance)
        if not inhibitor:
            free = np.ones_like(free)
        rows, cols = np.concatenate([i, j]), np.concatenate([j, i])
        free = np.concatenate([free, free])
        order = np.lexsort((cols, rows))
        rows, cols, self.inhibitor = rows[order], cols[order], free[order]
        self._keys = rows.astype(np.int64) * self.n_cells + cols
        self.indptr = np.searchsorted(rows, np.arange(self.n_cells + 1)).astype(np.int64)
        self.indices = cols.astype(np.int64)
        self.rows = rows.astype(np.int64)
        self.values = np.zeros(len(cols))

    def update_along(self, cells: PlaceCells, positions: np.ndarray) -> None:
        """Apply :meth:`update` for every step of a walk through ``positions`` (M, 2), m."""
        previous = cells.activations(positions[0])
        for xy in positions[1:]:
            current = cells.activations(xy)
            self.update(previous[0], previous[1], current[0], current[1])
            previous = current

    def update(self, idx_t, raw_t, idx_t1, raw_t1) -> None:
        """Apply the rule (Eq. 10 by default) for the step t -> t+1, given both positions'
        sparse UNnormalised activations (indices ascending, as from PlaceCells.activations)."""
        cells = np.union1d(idx_t, idx_t1).astype(np.int64)
        if len(cells) < 2:
            return
        before = np.zeros(len(cells))
        after = np.zeros(len(cells))
        before[np.searchsorted(cells, idx_t)] = raw_t
        after[np.searchsorted(cells, idx_t1)] = raw_t1
        presynaptic = after if self.rule == "johnson-redish" else (after + before) / 2.0
        term = np.arctan(np.outer(presynaptic, after - before))
        keys = (cells[:, None] * self.n_cells + cells[None, :]).ravel()
        term = term.ravel()
        off_diagonal = keys // self.n_cells != keys % self.n_cells
        keys, term = keys[off_diagonal], term[off_diagonal]
        at = np.searchsorted(self._keys, keys)
        found = np.zeros(len(keys), dtype=bool)
        inside = at < len(self._keys)
        found[inside] = self._keys[at[inside]] == keys[inside]
        if not found.all():
            raise too_long_step(int(keys[~found][0]), self.n_cells, self.max_step)
        free = self.inhibitor[at]
        self.values[at[free]] += term[free]

    def to_csr(self) -> scipy.sparse.csr_matrix:
        """The N x N matrix C, zero entries dropped."""
        nonzero = self.values != 0
        return scipy.sparse.csr_matrix(
            (self.values[nonzero], (self.rows[nonzero], self.indices[nonzero])),
            shape=(self.n_cells, self.n_cells))

    def strongest_only(self) -> PathMatrix:
        """A copy in which each row keeps only its strongest connection (the first
        column on ties); every other strength is 0, so it is never replayed."""
        kept = np.zeros_like(self.values)
        for i in np.flatnonzero(np.diff(self.indptr)):
            lo, hi = self.indptr[i], self.indptr[i + 1]
            k = lo + int(np.argmax(self.values[lo:hi]))
            kept[k] = self.values[k]
        reduced = copy.copy(self)
        reduced.values = kept
        return reduced

    def strongest_connections(self, threshold: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Each cell's strongest outgoing connection, for the Fig. 4 plots.

        Returns target (N,) int64, the cell j maximising c_ij, or -1 if no c_ij
        exceeds ``threshold``; and strength (N,), that c_ij (0 where target is -1).
        """
        target = np.full(self.n_cells, -1, dtype=np.int64)
        strength = np.zeros(self.n_cells)
        for i in range(self.n_cells):
            lo, hi = self.indptr[i], self.indptr[i + 1]
            if hi > lo:
                k = lo + int(np.argmax(self.values[lo:hi]))
                if self.values[k] > threshold:
                    target[i], strength[i] = self.indices[k], self.values[k]
        return target, strength
