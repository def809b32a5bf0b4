"""Shortest paths round the walls grown by a robot's footprint (pcnav.sim.planner).

Each wall box grown by a radius is a convex polygon (its rounded corners drawn as
inscribed chords, so it lies inside the grown box); a path that keeps the robot's
centre out of them bends only round their corners, so the visibility graph of the
corners holds the shortest one, in the Euclidean norm as in the octile norm (in which
every lattice move is ``step`` long). ``euclidean_shortest`` is a lower bound on
``min_actions * step``; the octile distances are the planner's heuristic.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from pcnav.errors import WorldError
from pcnav.geometry import Footprint, crosses_any_wall, point_segment_distances

OCTILE_MAX = math.sqrt(4.0 - 2.0 * math.sqrt(2.0))
"""Largest ratio of the octile norm to the Euclidean norm (at 22.5 degrees)."""

ARC_SEGMENTS = 4
"""Chords per quarter circle when a wall's rounded corners are drawn as a polygon."""


def octile(v: np.ndarray) -> np.ndarray:
    """Octile norm of displacement(s) v (..., 2): the fewest unit moves along the 8 headings
    that cover v when moves may be fractional (m, or moves of 1 m)."""
    a = np.abs(np.asarray(v, dtype=float))
    hi, lo = a.max(axis=-1), a.min(axis=-1)
    return hi + (math.sqrt(2.0) - 1.0) * lo


def inflated_walls(world, radius: float, arc_segments: int = ARC_SEGMENTS) -> list[np.ndarray]:
    """Each interior wall's box grown by ``radius``, as a convex polygon (V, 2), CCW.

    The rounded corners of the true grown box are replaced by inscribed chords
    (``arc_segments`` per quarter circle), so the polygon lies inside it and paths
    around it stay lower bounds. A wall with neither thickness nor radius stays a
    2-vertex segment.
    """
    polygons = []
    angles = np.linspace(0.0, 2.0 * np.pi, 4 * arc_segments, endpoint=False)
    for x1, y1, x2, y2 in np.reshape(world.walls, (-1, 4)):
        d = np.array([x2 - x1, y2 - y1]) / math.hypot(x2 - x1, y2 - y1)
        n = np.array([-d[1], d[0]])
        h = 0.5 * world.wall_thickness
        corners = np.array([[x1, y1], [x2, y2]])
        corners = np.vstack([corners + h * n, corners - h * n])
        if radius > 0.0:
            # Arc end points along the box's own side normals keep the straight sides exact.
            dirs = np.vstack([np.stack([np.cos(angles), np.sin(angles)], axis=1), d, -d, n, -n])
            corners = (corners[:, None, :] + radius * dirs[None, :, :]).reshape(-1, 2)
        polygons.append(_convex_hull(corners))
    return polygons


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """(V, 2) CCW convex hull of points (monotone chain); collinear points dropped."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _blocked(a: np.ndarray, b: np.ndarray, polygons: list[np.ndarray]) -> np.ndarray:
    """(M,) whether each segment a[m] -> b[m] passes through the interior of a polygon
    (running along an edge or touching a vertex is allowed). 2-vertex polygons block
    proper crossings only."""
    blocked = np.zeros(len(a), dtype=bool)
    flat = [p for p in polygons if len(p) == 2]
    if flat:
        blocked |= crosses_any_wall(a, b, np.array([np.hstack(p) for p in flat]))
    solid = [p for p in polygons if len(p) > 2]
    if not solid:
        return blocked
    e_max = max(len(p) for p in solid)
    normals = np.zeros((len(solid), e_max, 2))
    offsets = np.ones((len(solid), e_max))  # padding: 0 . x < 1 always holds
    for i, p in enumerate(solid):
        e = np.roll(p, -1, axis=0) - p
        normals[i, :len(p)] = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(
            e, axis=1, keepdims=True)  # outward for a CCW polygon
        offsets[i, :len(p)] = (normals[i, :len(p)] * p).sum(axis=1)
    eps = 1e-9
    box_lo = np.array([p.min(axis=0) for p in solid]) - eps
    box_hi = np.array([p.max(axis=0) for p in solid]) + eps
    for lo in range(0, len(a), 4096):  # chunks keep the arrays small
        pa, d = a[lo:lo + 4096], b[lo:lo + 4096] - a[lo:lo + 4096]
        # Only a polygon whose bounding box meets the segment's can block it.
        seg_lo, seg_hi = np.minimum(pa, pa + d), np.maximum(pa, pa + d)
        m, o = np.nonzero(((seg_hi[:, None] >= box_lo[None]) & (seg_lo[:, None] <= box_hi[None]))
                          .all(axis=2))
        # Interior: n . (pa + t d) < offset - eps for every edge, with t in [0, 1].
        num = offsets[o] - eps - np.einsum("iek,ik->ie", normals[o], pa[m])
        den = np.einsum("iek,ik->ie", normals[o], d[m])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = num / den
        t_hi = np.where(den > 0, ratio, np.inf).min(axis=1, initial=np.inf).clip(max=1.0)
        t_lo = np.where(den < 0, ratio, -np.inf).max(axis=1, initial=-np.inf).clip(min=0.0)
        parallel_out = ((den == 0) & (num <= 0)).any(axis=1)
        blocked[lo + m[(t_hi - t_lo > 1e-12) & ~parallel_out]] = True
    return blocked


def inside_any(points: np.ndarray, polygons: list[np.ndarray]) -> np.ndarray:
    """(P,) whether each point lies strictly inside one of the convex CCW polygons."""
    out = np.zeros(len(points), dtype=bool)
    for p in polygons:
        if len(p) > 2:
            e = np.roll(p, -1, axis=0) - p
            r = points[:, None, :] - p[None, :, :]
            side = e[:, 0] * r[..., 1] - e[:, 1] * r[..., 0]
            out |= (side > 1e-12).all(axis=1)
    return out


def _tangent(u: np.ndarray, around: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(M,) whether the line from node u[m] to point v[m] is tangent at u to u's polygon,
    whose neighbours of u are around[m] (2, 2): both on one side of the line (or on it).
    A shortest path bends only round polygon corners, along tangents at both ends, so
    the other visibility-graph edges can be left out without changing any distance."""
    d = v - u
    side = [d[:, 0] * (around[:, k, 1] - u[:, 1]) - d[:, 1] * (around[:, k, 0] - u[:, 0])
            for k in (0, 1)]
    return side[0] * side[1] >= -1e-18


def goal_distances(world, radius: float, metric: str = "euclidean",
                    arc_segments: int = ARC_SEGMENTS) -> tuple[list[np.ndarray], np.ndarray,
                                                              np.ndarray, np.ndarray]:
    """The grown walls, the corners usable by a path with each one's two neighbours on
    its polygon, and each corner's shortest distance to the goal (inf if none) in the
    metric ('euclidean' or 'octile') for one world and inflation radius; cached.

    Any norm's shortest path round convex polygons can be pulled taut without getting
    longer, so the tangent visibility graph holds one in either metric."""
    cache = _GOAL_DISTANCES.setdefault(world, {})
    if (radius, metric, arc_segments) in cache:
        return cache[radius, metric, arc_segments]
    polygons = inflated_walls(world, radius, arc_segments)
    x0, x1, y0, y1 = world.arena
    inset = 0.5 * world.wall_thickness + radius
    corners = np.vstack(polygons) if polygons else np.empty((0, 2))
    around = (np.vstack([np.stack([np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)], axis=1)
                         for p in polygons]) if polygons else np.empty((0, 2, 2)))
    keep = ((corners[:, 0] > x0 + inset) & (corners[:, 0] < x1 - inset)
            & (corners[:, 1] > y0 + inset) & (corners[:, 1] < y1 - inset))
    keep[keep] = ~inside_any(corners[keep], polygons)  # inside another grown wall
    corners, around = corners[keep], around[keep]
    nodes = np.vstack([world.goal, corners])
    nodes_around = np.concatenate([np.broadcast_to(world.goal, (1, 2, 2)), around])
    i, j = _visible_pairs(nodes, nodes_around, polygons)
    length = octile(nodes[i] - nodes[j]) if metric == "octile" else np.linalg.norm(
        nodes[i] - nodes[j], axis=1)
    graph = csr_matrix((length, (i, j)), shape=(len(nodes), len(nodes)))
    to_goal = dijkstra(graph, directed=False, indices=0)[1:]
    cache[radius, metric, arc_segments] = (polygons, corners, around, to_goal)
    return cache[radius, metric, arc_segments]


def _visible_pairs(nodes: np.ndarray, around: np.ndarray,
                   polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i < j, of the nodes joined by a segment that is tangent at
    both ends and passes through no polygon: the edges of the visibility graph."""
    n = len(nodes)
    per_chunk = max(1, 2_000_000 // max(n, 1))  # rows of pairs tested at once
    found_i, found_j = [], []
    for first in range(0, n, per_chunk):
        rows = np.arange(first, min(first + per_chunk, n))
        i = np.repeat(rows, n - rows - 1)
        j = np.concatenate([np.arange(r + 1, n) for r in rows])
        tangent = (_tangent(nodes[i], around[i], nodes[j])
                   & _tangent(nodes[j], around[j], nodes[i]))
        i, j = i[tangent], j[tangent]
        free = ~_blocked(nodes[i], nodes[j], polygons)
        found_i.append(i[free])
        found_j.append(j[free])
    return np.concatenate(found_i), np.concatenate(found_j)


_GOAL_DISTANCES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def euclidean_shortest(world, start_xy, footprint: Footprint) -> float:
    """Shortest path length (m) from start_xy to the goal region around the walls.

    Each wall box is grown by ``footprint.radius`` (the half-width the mask's rays keep
    free beside the robot; the margin is demanded only straight ahead, so it is not
    added) and the arena shrunk by as much; the length is the shortest path to the goal
    through the visibility graph of the grown walls' corners, minus the goal radius.
    This is exact when no grown wall reaches into the goal disk (a lower bound on
    ``min_actions * step`` in any case). Raises WorldError if the goal is unreachable.
    """
    polygons, corners, around, to_goal = goal_distances(world, footprint.radius)
    start = np.asarray(start_xy, dtype=float).reshape(2)
    targets = np.vstack([world.goal, corners])
    via = np.concatenate([[0.0], to_goal])
    toward = np.broadcast_to(start, corners.shape)
    seen = np.concatenate([[True], _tangent(corners, around, toward)])
    seen[seen] = ~_blocked(np.broadcast_to(start, targets[seen].shape), targets[seen], polygons)
    length = (np.linalg.norm(targets - start, axis=1) + via)[seen].min(initial=np.inf)
    if not np.isfinite(length):
        raise WorldError(f"{world.name}: start ({start[0]:g}, {start[1]:g}) cannot reach the goal")
    return max(0.0, float(length) - world.goal_radius)


def outward_normals(polygons: list[np.ndarray], verts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, 2) unit outward normals n and (V,) offsets n . x of each polygon's edges from
    its corner to the next (zero for 2-corner polygons, which are segments)."""
    normals, offsets = np.zeros_like(verts), np.zeros(len(verts))
    first = 0
    for p in polygons:
        if len(p) > 2:
            e = np.roll(p, -1, axis=0) - p
            n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1, keepdims=True)
            normals[first:first + len(p)] = n
            offsets[first:first + len(p)] = (n * p).sum(axis=1)
        first += len(p)
    return normals, offsets


def goal_seen(world, polygons: list[np.ndarray], normals: np.ndarray,
               offsets: np.ndarray) -> bool:
    """Whether every point of the goal disc outside the grown walls sees the goal's
    centre (so a path into the disc is at most OCTILE_MAX * radius short of the
    centre): the centre lies outside every grown wall and no edge facing away from it
    (a wall's far side, or a segment) comes within the radius."""
    goal = np.asarray(world.goal, dtype=float)
    if polygons and inside_any(goal[None], polygons)[0]:
        return False
    first = 0
    for p in polygons:
        ends = np.hstack([p, np.roll(p, -1, axis=0)])
        if len(p) > 2:
            far = offsets[first:first + len(p)] - normals[first:first + len(p)] @ goal > -1e-12
            ends = ends[far]
        first += len(p)
        if (point_segment_distances(goal, ends) < world.goal_radius).any():
            return False
    return True
