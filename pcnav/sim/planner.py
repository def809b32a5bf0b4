"""Ground truth for the extra step ratio (docs/model.md section 6).

``min_actions``: A* over the 8-direction lattice of ``step``-long moves, nodes merged
on a 1 mm grid (as the authors did), each move checked with exactly the simulator's
rule (:func:`pcnav.geometry.free_distances` + :func:`pcnav.geometry.action_mask` on the
wall boxes). ``euclidean_shortest``: the exact shortest path around the walls
inflated by the robot's footprint radius (a visibility graph), a lower bound on
``min_actions * step``.
"""

from __future__ import annotations

import heapq
import math
import weakref

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from pcnav.config import RobotConfig
from pcnav.errors import WorldError
from pcnav.geometry import HEADINGS, Footprint, action_mask, crosses_any_wall, ray_distances

MERGE_GRID = 1e-3
"""Lattice nodes closer than this grid (m) are one node."""

OCTILE_MAX = math.sqrt(4.0 - 2.0 * math.sqrt(2.0))
"""Largest ratio of the octile norm to the Euclidean norm (at 22.5 degrees)."""

MAX_NODES = 200_000
"""A* gives up after expanding this many lattice nodes (about 30 s; the paper's mazes
need < 1,000, a detour round a 1.5 m wall some 20,000)."""

ARC_SEGMENTS = 4
"""Chords per quarter circle when a wall's rounded corners are drawn as a polygon."""


class SearchLimitError(WorldError):
    """A* gave up after its node limit: the goal may be reachable, the lattice is too
    fine (or the detour too long) to tell."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


def octile(v: np.ndarray) -> np.ndarray:
    """Octile norm of displacement(s) v (..., 2): the fewest unit moves along the 8 headings
    that cover v when moves may be fractional (m, or moves of 1 m)."""
    a = np.abs(np.asarray(v, dtype=float))
    hi, lo = a.max(axis=-1), a.min(axis=-1)
    return hi + (math.sqrt(2.0) - 1.0) * lo


class Lattice:
    """The 8-direction move lattice of one world and robot, with the simulator's mask.

    mask(xy) -> (8,) bool: which actions are free at xy, by the very rule the
    simulator's ray casts apply.
    """

    def __init__(self, world, footprint: Footprint, step: float = RobotConfig.step):
        self.world = world
        self.footprint = footprint
        self.step = float(step)
        self.edges = world.edges()
        self.max_range = self.step + footprint.clearance + 1.0
        self.moves = self.step * np.stack([np.cos(HEADINGS), np.sin(HEADINGS)], axis=1)
        # A spatial index of the edges: a ray can block a move only where it meets an edge
        # within step + clearance of its origin, at most ``reach`` from the robot.
        self.reach = self.step + footprint.clearance + footprint.radius + 1e-6
        self._edge_lo = np.minimum(self.edges[:, :2], self.edges[:, 2:])
        self._edge_hi = np.maximum(self.edges[:, :2], self.edges[:, 2:])
        self._near: dict[tuple[int, int], np.ndarray] = {}
        # The rays of free_distances, relative to the robot, computed once.
        self._ray_offsets, self._ray_directions = footprint.rays_at(np.zeros(2))
        self._setbacks = footprint.setbacks()

    def edges_near(self, xy: np.ndarray) -> np.ndarray:
        """The edges within ``reach`` of any point of xy's index cell (a square of side
        ``reach``): the only ones that can decide the mask at xy."""
        cell = (math.floor(xy[0] / self.reach), math.floor(xy[1] / self.reach))
        if cell not in self._near:
            lo = np.array(cell) * self.reach - self.reach
            hi = lo + 3 * self.reach
            keep = ((self._edge_hi >= lo) & (self._edge_lo <= hi)).all(axis=1)
            self._near[cell] = self.edges[keep]
        return self._near[cell]

    def mask(self, xy: np.ndarray) -> np.ndarray:
        """:func:`pcnav.geometry.free_distances` and ``action_mask`` at xy, on the edges
        near it."""
        dist = ray_distances(xy + self._ray_offsets, self._ray_directions, self.edges_near(xy),
                             self.max_range)
        free = (dist.reshape(8, -1) + self._setbacks).min(axis=1)
        return action_mask(free, self.step, self.footprint.clearance)

    def masks(self, points: np.ndarray) -> np.ndarray:
        """(M, 8) bool: :meth:`mask` at each of the points (M, 2) m, e.g. the place cells'
        centres (the actions replay may teach, ``[replay] free_actions``)."""
        return np.array([self.mask(xy) for xy in np.asarray(points, dtype=float)],
                        dtype=bool).reshape(-1, 8)

    def heuristic(self, xy: np.ndarray) -> int:
        """Admissible, consistent lower bound on the actions from xy to the goal region."""
        w = self.world
        bound = (octile(w.goal - xy) - OCTILE_MAX * w.goal_radius) / self.step
        return max(0, math.ceil(bound - 1e-9))


def _key(xy: np.ndarray) -> tuple[int, int]:
    return (round(float(xy[0]) / MERGE_GRID), round(float(xy[1]) / MERGE_GRID))


def _astar(world, start_xy, footprint: Footprint, step: float,
           max_nodes: int) -> list[np.ndarray]:
    """Positions of one shortest action sequence from start_xy into the goal region.

    Raises WorldError when the goal region cannot be reached. The lattice is dense (1 mm
    merging), so proving that by exhausting it could take millions of nodes: the walls'
    own geometry is checked first (no robot passes where a point cannot), and the
    search gives up after ``max_nodes`` expansions.
    """
    start = np.asarray(start_xy, dtype=float).reshape(2)
    where = f"{world.name}: start ({start[0]:g}, {start[1]:g}) cannot reach the goal"
    euclidean_shortest(world, start, Footprint(radius=0.0, clearance=0.0, rays=1))
    lat = Lattice(world, footprint, step)
    nodes: dict[tuple[int, int], tuple[np.ndarray, int, tuple[int, int] | None]] = {}
    k0 = _key(start)
    nodes[k0] = (start, 0, None)
    heap = [(lat.heuristic(start), 0, 0, k0)]
    closed: set[tuple[int, int]] = set()
    counter = 0
    while heap:
        *_, k = heapq.heappop(heap)
        if k in closed:
            continue
        closed.add(k)
        if len(closed) > max_nodes:
            raise SearchLimitError(
                f"no path to the goal found within {max_nodes:,} lattice nodes of "
                f"{step:g} m moves, where the planner stops (the goal is at least "
                f"{lat.heuristic(start)} moves away: a long detour, or robot.step too short)")
        xy, g, _ = nodes[k]
        if world.at_goal(xy):
            path = []
            while k is not None:
                path.append(nodes[k][0])
                k = nodes[k][2]
            return path[::-1]
        for j in np.flatnonzero(lat.mask(xy)):
            nxy = xy + lat.moves[j]
            nk = _key(nxy)
            if nk in closed or (nk in nodes and nodes[nk][1] <= g + 1):
                continue
            # A merged node keeps the first position found for it (the authors' rule).
            pos = nodes[nk][0] if nk in nodes else nxy
            nodes[nk] = (pos, g + 1, k)
            counter += 1
            heapq.heappush(heap, (g + 1 + lat.heuristic(pos), -(g + 1), counter, nk))
    raise WorldError(f"{where} (every lattice path is blocked)")


def optimal_path(world, start_xy, footprint: Footprint, step: float = RobotConfig.step, *,
                 max_nodes: int | None = None) -> np.ndarray:
    """(M+1, 2) positions of one shortest action sequence from start_xy to the goal region (m).

    Raises WorldError when the goal region cannot be reached.
    """
    return np.array(_astar(world, start_xy, footprint, step,
                           MAX_NODES if max_nodes is None else max_nodes))


def min_actions(world, start_xy, footprint: Footprint, step: float = RobotConfig.step, *,
                max_nodes: int | None = None) -> int:
    """M: the fewest actions from start_xy into the goal region under the simulator's mask."""
    return len(optimal_path(world, start_xy, footprint, step, max_nodes=max_nodes)) - 1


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


def _inside_any(points: np.ndarray, polygons: list[np.ndarray]) -> np.ndarray:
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


def _goal_distances(world, radius: float) -> tuple[list[np.ndarray], np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """The grown walls, the corners usable by a path with each one's two neighbours on
    its polygon, and each corner's shortest distance to the goal (inf if none) for one
    world and inflation radius; cached."""
    cache = _GOAL_DISTANCES.setdefault(world, {})
    if radius in cache:
        return cache[radius]
    polygons = inflated_walls(world, radius)
    x0, x1, y0, y1 = world.arena
    inset = 0.5 * world.wall_thickness + radius
    corners = np.vstack(polygons) if polygons else np.empty((0, 2))
    around = (np.vstack([np.stack([np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)], axis=1)
                         for p in polygons]) if polygons else np.empty((0, 2, 2)))
    keep = ((corners[:, 0] > x0 + inset) & (corners[:, 0] < x1 - inset)
            & (corners[:, 1] > y0 + inset) & (corners[:, 1] < y1 - inset))
    keep[keep] = ~_inside_any(corners[keep], polygons)  # inside another grown wall
    corners, around = corners[keep], around[keep]
    nodes = np.vstack([world.goal, corners])
    nodes_around = np.concatenate([np.broadcast_to(world.goal, (1, 2, 2)), around])
    i, j = _visible_pairs(nodes, nodes_around, polygons)
    graph = csr_matrix((np.linalg.norm(nodes[i] - nodes[j], axis=1), (i, j)),
                       shape=(len(nodes), len(nodes)))
    to_goal = dijkstra(graph, directed=False, indices=0)[1:]
    cache[radius] = (polygons, corners, around, to_goal)
    return cache[radius]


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
    polygons, corners, around, to_goal = _goal_distances(world, footprint.radius)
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
