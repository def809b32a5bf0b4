"""Scan matching against a map of wall edges: Gauss-Newton on point-to-edge distances.

The map is the edges of the wall boxes the robot knows (the world file's walls, (E, 4)
segments x1, y1, x2, y2 in m). A scan is the points where the beams returned, in the
robot's body frame (N, 2). A match finds the pose (x, y, heading) that lays the points
on the map's edges, starting from the odometric prediction and pulled toward it by a
weak prior, so a direction the scan cannot fix (along a corridor) keeps the odometry.

Each iteration pairs every point with the nearest point of the nearest edge (an
outlier if that is farther than the gate, four times ``inlier_distance`` in the
first third of the iterations, then ``inlier_distance``), and takes one Gauss-Newton
step on the point-to-line residuals (the distance along the edge's normal; the
Euclidean distance where the nearest point is an edge's end). The nearest edge is
looked up in a grid of candidate lists (:class:`EdgeGrid`), built once per map, so a
match costs O(points x a few edges x iterations).

The kernels are compiled with numba; ``match_points.py_func`` is the same code in
plain Python (the tests run both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

GRID_CELL = 0.05
"""Side of a candidate-grid cell (m)."""
COARSE = 4.0
"""The first third of the iterations gate at this many times ``inlier_distance``."""
CONVERGED = 1e-6
"""A match stops when a step moves the pose less than this (m, and rad)."""


@numba.njit(cache=True)
def _wrap(angle):
    """Angle in [-pi, pi] (rad); math.remainder, which numba lacks."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


@numba.njit(cache=True)
def _nearest_on_edge(px, py, x1, y1, x2, y2):
    """Nearest point (qx, qy) on segment (x1, y1)-(x2, y2) to (px, py), its squared
    distance and whether it lies strictly inside the segment (not at an end)."""
    dx, dy = x2 - x1, y2 - y1
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 <= 0.0 else ((px - x1) * dx + (py - y1) * dy) / length2
    inside = 0.0 < t < 1.0
    t = min(max(t, 0.0), 1.0)
    qx, qy = x1 + t * dx, y1 + t * dy
    return qx, qy, (px - qx) ** 2 + (py - qy) ** 2, inside


@numba.njit(cache=True)
def build_edge_grid(edges, x0, y0, cell, columns, rows, reach):
    """CSR candidate lists: for each grid cell (row-major, ``rows`` x ``columns`` cells of
    side ``cell`` from corner (x0, y0)), the edges within ``reach`` of some point of the
    cell. Returns (offsets (cells + 1,), indices (total,)) as int64."""
    half_diagonal = cell * math.sqrt(0.5)
    limit2 = (reach + half_diagonal) ** 2
    counts = np.zeros(rows * columns + 1, dtype=np.int64)
    hits = []
    for r in range(rows):
        cy = y0 + (r + 0.5) * cell
        for c in range(columns):
            cx = x0 + (c + 0.5) * cell
            for e in range(edges.shape[0]):
                _, _, d2, _ = _nearest_on_edge(cx, cy, edges[e, 0], edges[e, 1], edges[e, 2],
                                               edges[e, 3])
                if d2 <= limit2:
                    hits.append(e)
                    counts[r * columns + c + 1] += 1
    offsets = np.cumsum(counts)
    indices = np.empty(len(hits), dtype=np.int64)
    for k in range(len(hits)):
        indices[k] = hits[k]
    return offsets, indices


@numba.njit(cache=True)
def _correspond(wx, wy, edges, offsets, indices, x0, y0, cell, columns, rows, gate2):
    """The nearest edge point to world point (wx, wy) among its grid cell's candidates:
    (found, qx, qy, squared distance, edge index, inside the edge)."""
    c = int(math.floor((wx - x0) / cell))
    r = int(math.floor((wy - y0) / cell))
    if c < 0 or r < 0 or c >= columns or r >= rows:
        return False, 0.0, 0.0, 0.0, -1, False
    k = r * columns + c
    best, bqx, bqy, bedge, binside = gate2, 0.0, 0.0, -1, False
    for m in range(offsets[k], offsets[k + 1]):
        e = indices[m]
        qx, qy, d2, inside = _nearest_on_edge(wx, wy, edges[e, 0], edges[e, 1], edges[e, 2],
                                              edges[e, 3])
        if d2 <= best:
            best, bqx, bqy, bedge, binside = d2, qx, qy, e, inside
    return bedge >= 0, bqx, bqy, best, bedge, binside


@numba.njit(cache=True)
def match_points(points, edges, offsets, indices, x0, y0, cell, columns, rows, prior,
                 iterations, inlier_distance, prior_weight_xy, prior_weight_heading):
    """Gauss-Newton match of body-frame ``points`` (N, 2) to the map, from ``prior``
    (3,) x, y, heading. prior_weight_*: (scan std / prior std)^2, the weight of the
    prior's residuals against a point's.

    Returns (pose (3,), inliers, rms): the pose found, how many points lie within
    ``inlier_distance`` of the map there, and their RMS distance to it (m).
    """
    x, y, th = prior[0], prior[1], prior[2]
    n = points.shape[0]
    coarse_until = iterations // 3
    for it in range(iterations):
        gate = inlier_distance * (COARSE if it < coarse_until else 1.0)
        gate2 = gate * gate
        cos, sin = math.cos(th), math.sin(th)
        h = np.zeros((3, 3))
        g = np.zeros(3)
        for k in range(n):
            px, py = points[k, 0], points[k, 1]
            wx, wy = cos * px - sin * py + x, sin * px + cos * py + y
            found, qx, qy, d2, e, inside = _correspond(wx, wy, edges, offsets, indices, x0,
                                                       y0, cell, columns, rows, gate2)
            if not found:
                continue
            if inside:  # the edge's normal: slide along the wall freely
                ex, ey = edges[e, 2] - edges[e, 0], edges[e, 3] - edges[e, 1]
                norm = math.sqrt(ex * ex + ey * ey)
                nx, ny = -ey / norm, ex / norm
            else:
                dist = math.sqrt(d2)
                if dist <= 0.0:
                    continue
                nx, ny = (wx - qx) / dist, (wy - qy) / dist
            residual = nx * (wx - qx) + ny * (wy - qy)
            j0, j1 = nx, ny
            j2 = nx * (-sin * px - cos * py) + ny * (cos * px - sin * py)
            jac = (j0, j1, j2)
            for a in range(3):
                g[a] += jac[a] * residual
                for b in range(3):
                    h[a, b] += jac[a] * jac[b]
        # The prior: the odometric prediction, with its own weight.
        dth = _wrap(th - prior[2])
        h[0, 0] += prior_weight_xy
        h[1, 1] += prior_weight_xy
        h[2, 2] += prior_weight_heading
        g[0] += prior_weight_xy * (x - prior[0])
        g[1] += prior_weight_xy * (y - prior[1])
        g[2] += prior_weight_heading * dth
        step = np.linalg.solve(h, -g)
        x += step[0]
        y += step[1]
        th = _wrap(th + step[2])
        if it >= coarse_until and abs(step[0]) + abs(step[1]) + abs(step[2]) < CONVERGED:
            break
    cos, sin = math.cos(th), math.sin(th)
    inliers, total = 0, 0.0
    gate2 = inlier_distance * inlier_distance
    for k in range(n):
        px, py = points[k, 0], points[k, 1]
        wx, wy = cos * px - sin * py + x, sin * px + cos * py + y
        found, _, _, d2, _, _ = _correspond(wx, wy, edges, offsets, indices, x0, y0, cell,
                                            columns, rows, gate2)
        if found:
            inliers += 1
            total += d2
    pose = np.empty(3)
    pose[0], pose[1], pose[2] = x, y, th
    return pose, inliers, math.sqrt(total / inliers) if inliers else math.inf


@dataclass(frozen=True)
class Match:
    """One scan match: the pose found (3,) x, y, heading (m, rad), the share of the
    returns that are inliers there, their RMS distance to the map (m), and whether the
    gate accepted it."""

    pose: np.ndarray
    inlier_share: float
    residual: float
    accepted: bool


class EdgeGrid:
    """A map of wall edges (E, 4) with its candidate grid, over ``bounds`` (xmin, xmax,
    ymin, ymax, m) grown by ``reach``; ``reach`` (m) is the farthest a point may lie
    from its edge and still be paired with it."""

    def __init__(self, edges: np.ndarray, bounds, reach: float, cell: float = GRID_CELL):
        self.edges = np.ascontiguousarray(np.asarray(edges, dtype=float).reshape(-1, 4))
        x0, x1, y0, y1 = (float(b) for b in bounds)
        self.x0, self.y0, self.cell = x0 - reach, y0 - reach, cell
        self.columns = max(1, math.ceil((x1 - x0 + 2.0 * reach) / cell))
        self.rows = max(1, math.ceil((y1 - y0 + 2.0 * reach) / cell))
        self.offsets, self.indices = build_edge_grid(self.edges, self.x0, self.y0, cell,
                                                     self.columns, self.rows, reach)

    def match(self, points: np.ndarray, prior: np.ndarray, *, iterations: int,
              inlier_distance: float, prior_weight_xy: float,
              prior_weight_heading: float) -> tuple[np.ndarray, int, float]:
        """:func:`match_points` of ``points`` (N, 2) from ``prior`` (3,) on this map."""
        return match_points(np.ascontiguousarray(points, dtype=float), self.edges,
                            self.offsets, self.indices, self.x0, self.y0, self.cell,
                            self.columns, self.rows, np.asarray(prior, dtype=float),
                            iterations, inlier_distance, prior_weight_xy,
                            prior_weight_heading)
