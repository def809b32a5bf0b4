"""Place cells: the state representation (docs/model.md section 2).

Cell i has a centre c_i (m) and a field radius r_i (m). At position x, with
d = |x - c_i|, its unnormalised activation is

    P'_i = exp(ln(alpha) * d^2 / r_i^2)   if d < r_i, else 0,

(1 at the centre, alpha at the border) and its normalised activation is
P_i = P'_i / sum_k P'_k. Activations are returned sparsely (indices of the active
cells and their values), found through a grid index whose bins are as wide as the
largest radius, so that a lookup reads 3 x 3 bins instead of every cell.

Line-of-sight fields (``place_cells.fields = "line_of_sight"``, docs/model.md section
2): P'_i = 0 also where a wall box meets the segment from c_i to x, so no field reaches
through a wall; each cell keeps the list of walls that come within its radius.
Footprint fields (``"footprint"``) see the gaps too narrow for the body as walls.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from scipy.spatial import QhullError, Voronoi, cKDTree

from pcnav.config import PlaceCellConfig, RobotConfig, footprint_sight
from pcnav.errors import PcnavError
from pcnav.geometry import narrow_gaps, wall_distances


class PlaceCellError(PcnavError):
    """A place-cell layout (CSV file or parameters) that cannot be used."""


COVERAGE_GRID = 0.02
"""Spacing of the points (m) at which :func:`uncovered_spot` looks for free space no
field reaches (with the corners of the centres' Voronoi diagram, where a grid of equal
fields leaves its largest gaps)."""


def uniform_shape(cfg: PlaceCellConfig, arena: tuple[float, float, float, float]
                  ) -> tuple[int, int]:
    """(columns, rows) of the uniform grid: cfg.columns and cfg.rows, or where one is 0,
    as many cells as keep cfg.spacing (m) across the arena, its sides included (20 x 28
    over the paper's 2.2 m x 3.0 m, 39 x 55 over 4.4 m x 6.0 m), at least 2."""
    xmin, xmax, ymin, ymax = arena
    follow = [max(2, round(length / gap) + 1)
              for length, gap in zip((xmax - xmin, ymax - ymin), cfg.spacing, strict=True)]
    return cfg.columns or follow[0], cfg.rows or follow[1]


class CentreActivations(NamedTuple):
    """Activations at every cell centre, in compressed sparse rows.

    Row i (the state "at the centre of cell i") holds the cells
    ``indices[indptr[i]:indptr[i + 1]]`` (ascending, always including i itself)
    with unnormalised activations ``raw`` and normalised activations ``normalised``
    at the same positions. indptr: (N + 1,) int64; the others: (nnz,).
    """

    indptr: np.ndarray
    indices: np.ndarray
    raw: np.ndarray
    normalised: np.ndarray


_EMPTY_INDEX = np.zeros(0, dtype=np.int64)
_EMPTY_VALUES = np.zeros(0)


class PlaceCells:
    """A fixed layout of N place cells with Gaussian-like fields of finite radius.

    centres: (N, 2) metres; radii: (N,) metres, > 0; alpha: activation at the
    field border, 0 < alpha <= 1. walls: None (disc fields), or (K, 4) wall segments
    (m), each a box ``wall_thickness`` wide, that fields do not see through
    (line-of-sight fields), kept as ``walls`` and ``wall_thickness`` ((0, 4) for disc
    fields). Treat instances as immutable.
    """

    def __init__(self, centres: np.ndarray, radii: np.ndarray, alpha: float,
                 walls: np.ndarray | None = None, wall_thickness: float = 0.0):
        centres = np.array(centres, dtype=float).reshape(-1, 2)
        radii = np.array(radii, dtype=float).reshape(-1)
        if len(centres) == 0:
            raise PlaceCellError("place cells: the layout has no cells")
        if len(radii) != len(centres):
            raise PlaceCellError(f"place cells: {len(centres)} centres but {len(radii)} radii")
        if not (np.isfinite(centres).all() and np.isfinite(radii).all() and (radii > 0).all()):
            raise PlaceCellError("place cells: centres must be finite and radii finite and > 0")
        if not 0.0 < alpha <= 1.0:
            raise PlaceCellError(f"place_cells.alpha: must be in (0, 1], not {alpha!r}")
        self.centres = centres
        self.radii = radii
        self.alpha = float(alpha)
        self._log_alpha = math.log(self.alpha)
        self._build_grid()
        self._build_occluders(walls, wall_thickness)
        self._centre_table: CentreActivations | None = None

    def __len__(self) -> int:
        return len(self.centres)

    # ------------------------------------------------------------------ layouts
    @classmethod
    def uniform(cls, cfg: PlaceCellConfig, arena: tuple[float, float, float, float],
                walls: np.ndarray | None = None, wall_thickness: float = 0.0) -> PlaceCells:
        """The columns x rows grid covering the arena, borders included
        (:func:`uniform_shape`: the paper's 20 x 28 in its 2.2 m x 3.0 m arena, its
        spacing in any other).

        x = linspace(xmin, xmax, columns), y = linspace(ymin, ymax, rows); cells are
        numbered row by row from (xmin, ymin), x varying fastest (as in u16_20.csv).
        """
        xmin, xmax, ymin, ymax = arena
        columns, rows = uniform_shape(cfg, arena)
        x = np.linspace(xmin, xmax, columns)
        y = np.linspace(ymin, ymax, rows)
        gx, gy = np.meshgrid(x, y)
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        return cls(centres, np.full(len(centres), cfg.radius), cfg.alpha, walls, wall_thickness)

    @classmethod
    def from_csv(cls, path: str | Path, alpha: float, walls: np.ndarray | None = None,
                 wall_thickness: float = 0.0) -> PlaceCells:
        """Read a layout from a CSV file with header ``x,y,r`` and one cell per line (m);
        walls, wall_thickness: as for the constructor.

        Blank lines are skipped. A malformed file raises PlaceCellError naming the
        file, the line and the reason.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise PlaceCellError(f"{path}: no such place-cell file") from None
        except (OSError, UnicodeDecodeError) as err:
            raise PlaceCellError(f"{path}: cannot read ({err})") from None
        rows = [(n, row) for n, row in enumerate(csv.reader(text.splitlines()), start=1)
                if any(field.strip() for field in row)]
        if not rows:
            raise PlaceCellError(f"{path}: empty file (expected a header x,y,r)")
        line, header = rows[0]
        if [h.strip().lower() for h in header] != ["x", "y", "r"]:
            raise PlaceCellError(f"{path}:{line}: header must be x,y,r, not {','.join(header)}")
        values = []
        for line, row in rows[1:]:
            if len(row) != 3:
                raise PlaceCellError(f"{path}:{line}: expected 3 values x,y,r, got {len(row)}")
            try:
                x, y, r = (float(v) for v in row)
            except ValueError:
                raise PlaceCellError(f"{path}:{line}: not a number in {','.join(row)}") from None
            if not all(math.isfinite(v) for v in (x, y, r)):
                raise PlaceCellError(f"{path}:{line}: values must be finite")
            if r <= 0:
                raise PlaceCellError(f"{path}:{line}: radius must be > 0, not {r!r}")
            values.append((x, y, r))
        if not values:
            raise PlaceCellError(f"{path}: no cells after the header")
        data = np.array(values)
        return cls(data[:, :2], data[:, 2], alpha, walls, wall_thickness)

    @classmethod
    def from_config(cls, cfg: PlaceCellConfig, arena: tuple[float, float, float, float],
                    base_dir: Path | None = None, walls: np.ndarray | None = None,
                    wall_thickness: float = 0.0) -> PlaceCells:
        """``cfg.layout == 'uniform'``: the grid; otherwise a CSV path, relative to base_dir.
        walls, wall_thickness: the walls line-of-sight fields do not see through (unused
        for ``cfg.fields == 'disc'``)."""
        if cfg.fields == "disc":
            walls = None
        if cfg.layout == "uniform":
            return cls.uniform(cfg, arena, walls, wall_thickness)
        path = Path(cfg.layout)
        if base_dir is not None and not path.is_absolute():
            path = Path(base_dir) / path
        return cls.from_csv(path, cfg.alpha, walls, wall_thickness)

    @classmethod
    def for_world(cls, cfg: PlaceCellConfig, world, robot: RobotConfig | None = None
                  ) -> PlaceCells:
        """The layout a world runs with: the config's, except that a world naming its own
        layout (``world.place_cells``, a CSV path) uses that one when the config asks for
        the uniform grid. A CSV path of the config is relative to the world's file.

        Line-of-sight fields do not see through the walls of the robot's map (its
        interior walls; the arena's sides, on which the grid's outer cells are centred,
        bound every position anyway). Footprint fields do not see through those walls
        nor across a gap narrower than the footprint of ``robot`` (None: RobotConfig()),
        between two walls of the map or a wall and the arena's side: each such gap is
        closed by a wall across it (:func:`pcnav.geometry.narrow_gaps`); for the point
        robot they are line-of-sight fields.

        world: anything with ``arena``, ``place_cells`` and ``source`` (and for
        line-of-sight fields ``map_walls()``, ``map_segments()`` and ``wall_thickness``),
        as :class:`pcnav.sim.world.World`.
        """
        if cfg.layout == "uniform" and world.place_cells:
            cfg = dataclasses.replace(cfg, layout=world.place_cells)
        base_dir = Path(world.source).parent if world.source else None
        if cfg.fields == "disc":
            return cls.from_config(cfg, world.arena, base_dir=base_dir)
        walls = world.map_walls()
        radius = footprint_sight(cfg, robot or RobotConfig())
        if radius > 0:
            walls = np.vstack([walls, narrow_gaps(world.map_segments(), world.wall_thickness,
                                                  2 * radius)])
        return cls.from_config(cfg, world.arena, base_dir=base_dir, walls=walls,
                               wall_thickness=world.wall_thickness)

    # -------------------------------------------------------------- activations
    def _build_grid(self) -> None:
        """Bin the centres on a square grid of side max(r) (cells sorted by bin)."""
        self._bin = float(self.radii.max())
        self._origin = self.centres.min(axis=0)
        cell_bins = np.floor((self.centres - self._origin) / self._bin).astype(np.int64)
        self._shape = cell_bins.max(axis=0) + 1  # bins along x, y
        flat = cell_bins[:, 1] * self._shape[0] + cell_bins[:, 0]
        self._order = np.argsort(flat, kind="stable")
        self._bin_ptr = np.searchsorted(flat[self._order], np.arange(self._shape.prod() + 1))

    def _build_occluders(self, walls: np.ndarray | None, thickness: float) -> None:
        """Per cell, the walls whose box comes within its radius, in compressed rows:
        cell i's are ``boxes[wall_index[wall_ptr[i]:wall_ptr[i + 1]]]``, each box a row
        (centre x, y, unit direction x, y, half length, half thickness) in m."""
        self.line_of_sight = walls is not None
        walls = np.zeros((0, 4)) if walls is None else np.asarray(walls, float).reshape(-1, 4)
        self.walls, self.wall_thickness = walls, thickness
        d = walls[:, 2:] - walls[:, :2]
        length = np.linalg.norm(d, axis=1)
        u = np.where(length[:, None] > 0, d / np.maximum(length, 1e-300)[:, None], [1.0, 0.0])
        self._boxes = np.column_stack([(walls[:, :2] + walls[:, 2:]) / 2, u, length / 2,
                                       np.full(len(walls), thickness / 2)])
        near = [np.flatnonzero(wall_distances(self.centres, w, thickness) < self.radii)
                for w in walls]
        cells = np.concatenate([*near, _EMPTY_INDEX])
        index = np.concatenate([*(np.full(len(n), k) for k, n in enumerate(near)), _EMPTY_INDEX])
        order = np.argsort(cells, kind="stable")
        self._wall_index = index[order].astype(np.int64)
        self._wall_ptr = np.searchsorted(cells[order], np.arange(len(self) + 1)).astype(np.int64)

    @property
    def occluders(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wall_ptr (N + 1,), wall_index, boxes (K, 6)): see :meth:`_build_occluders`;
        no walls for disc fields."""
        return self._wall_ptr, self._wall_index, self._boxes

    def _candidates(self, xy: np.ndarray) -> np.ndarray:
        """Cells in the 3 x 3 bins around xy: every cell whose field can contain xy."""
        bx, by = np.floor((xy - self._origin) / self._bin).astype(np.int64)
        nx, ny = self._shape
        x0, x1 = max(bx - 1, 0), min(bx + 1, nx - 1)
        if x0 > x1:
            return _EMPTY_INDEX
        parts = [self._order[self._bin_ptr[row * nx + x0]:self._bin_ptr[row * nx + x1 + 1]]
                 for row in range(max(by - 1, 0), min(by + 1, ny - 1) + 1)]
        return np.concatenate(parts) if parts else _EMPTY_INDEX

    def activations(self, xy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sparse activations at position xy (2,) metres.

        Returns (idx, raw, p): idx (k,) int64 ascending, the active cells (d < r_i);
        raw (k,) their unnormalised P'; p (k,) the normalised P, summing to 1.
        Where no field contains xy (outside every field), all three are empty.
        """
        xy = np.asarray(xy, dtype=float).reshape(2)
        idx = np.sort(self._candidates(xy))
        d2 = ((self.centres[idx] - xy) ** 2).sum(axis=1)
        r2 = self.radii[idx] ** 2
        inside = d2 < r2
        if not inside.any():
            return _EMPTY_INDEX, _EMPTY_VALUES, _EMPTY_VALUES
        idx, d2, r2 = idx[inside], d2[inside], r2[inside]
        if self.line_of_sight:
            seen = cells_see(*self.occluders, self.centres, idx, xy[0], xy[1])
            if not seen.any():
                return _EMPTY_INDEX, _EMPTY_VALUES, _EMPTY_VALUES
            idx, d2, r2 = idx[seen], d2[seen], r2[seen]
        raw = np.exp(self._log_alpha * d2 / r2)
        return idx, raw, raw / raw.sum()

    def centre_activations(self) -> CentreActivations:
        """The activation table at every cell centre (computed once, then cached)."""
        if self._centre_table is None:
            rows = [self.activations(c) for c in self.centres]
            lengths = np.array([len(r[0]) for r in rows])
            indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
            self._centre_table = CentreActivations(
                indptr,
                np.concatenate([r[0] for r in rows]).astype(np.int64),
                np.concatenate([r[1] for r in rows]),
                np.concatenate([r[2] for r in rows]))
        return self._centre_table

    def fields_containing(self, xy) -> np.ndarray:
        """(N,) bool: whether each cell's field contains xy (|xy - c_i| < r_i, and for
        line-of-sight fields no wall between c_i and xy)."""
        xy = np.asarray(xy, dtype=float).reshape(2)
        inside = ((self.centres - xy) ** 2).sum(axis=1) < self.radii ** 2
        if self.line_of_sight:
            idx = np.flatnonzero(inside)
            inside[idx] = cells_see(*self.occluders, self.centres, idx, xy[0], xy[1])
        return inside


@numba.njit(cache=True)
def sees(wall_ptr, wall_index, boxes, i, cx, cy, x, y) -> bool:
    """Whether no wall box near cell i meets the segment (cx, cy) -> (x, y) (m): the
    segment clipped to each box in the box's frame (Liang-Barsky); touching counts."""
    dx, dy = x - cx, y - cy
    for n in range(wall_ptr[i], wall_ptr[i + 1]):
        bx, by, ux, uy, half_length, half_thickness = boxes[wall_index[n]]
        along, across = (cx - bx) * ux + (cy - by) * uy, (cy - by) * ux - (cx - bx) * uy
        d_along, d_across = dx * ux + dy * uy, dy * ux - dx * uy
        t0, t1 = 0.0, 1.0
        for p, q in ((-d_along, along + half_length), (d_along, half_length - along),
                     (-d_across, across + half_thickness), (d_across, half_thickness - across)):
            if p == 0.0:
                if q < 0.0:
                    t0, t1 = 1.0, 0.0  # parallel to this side and outside it: no contact
            elif p < 0.0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        if t0 <= t1:
            return False
    return True


@numba.njit(cache=True)
def cells_see(wall_ptr, wall_index, boxes, centres, idx, x, y) -> np.ndarray:
    """(k,) bool: :func:`sees` for each cell of idx (k,) at (x, y) (m)."""
    seen = np.ones(len(idx), dtype=np.bool_)
    for n in range(len(idx)):
        i = idx[n]
        seen[n] = sees(wall_ptr, wall_index, boxes, i, centres[i, 0], centres[i, 1], x, y)
    return seen


def uncovered_spot(cells: PlaceCells, world, clearance: float = 0.0
                   ) -> tuple[np.ndarray, float] | None:
    """The free point of ``world`` farthest outside every field, and how far outside the
    nearest field's border it lies (m, >= 0: activations there are alpha at most), or
    None where every free point lies inside some field (d < r). With line-of-sight
    fields, a point inside fields that all lie behind walls counts as uncovered, 0 m
    outside (when no point lies farther out).

    Free: inside the arena, farther than ``clearance`` (m) from every wall box (for
    footprint fields the footprint's radius: the action mask keeps the body's centre that
    far from the walls) and outside the boxes the fields do not see through (the walls
    across narrow gaps included). Looked for on a COVERAGE_GRID
    grid and at the corners of the centres' Voronoi diagram. world: anything with
    ``arena``, ``segments()``, ``map_walls()`` and ``wall_thickness``, as
    :class:`pcnav.sim.world.World`.
    """
    xmin, xmax, ymin, ymax = world.arena
    gx, gy = np.meshgrid(np.arange(xmin, xmax + COVERAGE_GRID / 2, COVERAGE_GRID),
                         np.arange(ymin, ymax + COVERAGE_GRID / 2, COVERAGE_GRID))
    points = np.stack([np.minimum(gx, xmax).ravel(), np.minimum(gy, ymax).ravel()], axis=1)
    if len(cells) >= 4:
        with contextlib.suppress(QhullError):  # centres on one line: no diagram
            corners = Voronoi(cells.centres).vertices
            inside = ((corners[:, 0] >= xmin) & (corners[:, 0] <= xmax)
                      & (corners[:, 1] >= ymin) & (corners[:, 1] <= ymax))
            points = np.vstack([points, corners[inside]])
    tree = cKDTree(cells.centres)
    dist, idx = tree.query(points, k=min(16, len(cells)))
    dist, idx = dist.reshape(len(points), -1), idx.reshape(len(points), -1)
    outside = (dist - cells.radii[idx]).min(axis=1)
    if cells.line_of_sight:  # inside fields, but are they all behind walls?
        near = np.flatnonzero((outside < 0) & (wall_distances(
            points, world.map_walls(), world.wall_thickness) < cells.radii.max()))
        blind = [k for k in near if cells.activations(points[k])[0].size == 0]
        outside[blind] = 0.0
    points, outside = points[outside >= 0], outside[outside >= 0]
    # Fields beyond the 16 nearest may reach a point all those miss: ask them all.
    reach = [not cells.fields_containing(p).any() for p in points]
    points, outside = points[reach], outside[reach]
    free = ((wall_distances(points, world.segments(), world.wall_thickness) > clearance)
            & (wall_distances(points, cells.walls, cells.wall_thickness) > 0.0))
    if not free.any():
        return None
    k = int(np.argmax(np.where(free, outside, -np.inf)))
    return points[k], float(outside[k])
