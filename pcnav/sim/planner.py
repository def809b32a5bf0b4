"""Ground truth for the extra step ratio (docs/model.md section 6).

``min_actions``: A* over the 8-direction lattice of ``step``-long moves, nodes merged
on a 1 mm grid (as the authors did), each move checked with exactly the simulator's
rule (:func:`pcnav.geometry.free_distances` + :func:`pcnav.geometry.action_mask` on the
wall boxes). Its heuristic is the shortest path round the walls grown by the
footprint, in the octile norm (pcnav.sim.visibility), divided by the step: a lower
bound that is tight along corridors, so a long detour expands little more than its
own lattice band. The search is compiled (pcnav.sim.lattice_search), and each plan is
made once (pcnav.sim.plan_cache). ``euclidean_shortest``: the exact Euclidean length
of that path round the grown walls, a lower bound on ``min_actions * step``.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from tqdm import tqdm

from pcnav.config import RobotConfig, WorldConfig
from pcnav.errors import WorldError
from pcnav.geometry import HEADINGS, MASK_TOLERANCE, Footprint
from pcnav.sim.lattice_search import (
    EXHAUSTED,
    FULL,
    KEY_ROW,
    LIMIT,
    PAUSED,
    geodesic,
    mask_bits,
    moves_to_goal,
    rehash,
    search,
)
from pcnav.sim.plan_cache import plan_key, recall, remember
from pcnav.sim.visibility import (
    OCTILE_MAX,
    euclidean_shortest,
    goal_distances,
    goal_seen,
    inside_any,
    outward_normals,
)

MERGE_GRID = 1e-3
"""Lattice nodes closer than this grid (m) are one node."""

MERGE_DRIFT = 0.01
"""How much shorter (m) than any path of exact moves the heuristic lets the rest of a
path be: a merged node keeps a position < 1 mm from the move's exact end."""

GROWTH_SAFETY = 2e-3
"""The heuristic grows the walls by the footprint's radius less this (m), so that no
merge nor ray spacing lets a lattice path cut a grown corner it does not see."""

HEURISTIC_ARCS = 2
"""Chords per quarter circle of the heuristic's grown walls: fewer corners to test, and
still inside the grown box (a lower bound)."""

PROGRESS_EVERY = 100_000
"""Expansions between two progress updates."""

PROGRESS_DELAY = 3.0
"""A search shows its progress once it has run this long (s)."""


class SearchLimitError(WorldError):
    """A* gave up after its node limit (``world.planner_nodes``): the goal may be
    reachable, the lattice is too fine (or the detour too long) to tell."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class Lattice:
    """The 8-direction move lattice of one world and robot, with the simulator's mask.

    mask(xy) -> (8,) bool: which actions are free at xy, by the very rule (and the very
    floating-point operations) of the simulator's ray casts, compiled
    (:func:`pcnav.sim.lattice_search.mask_bits`) on the wall edges near xy.
    """

    def __init__(self, world, footprint: Footprint, step: float = RobotConfig.step):
        self.world = world
        self.footprint = footprint
        self.step = float(step)
        self.moves = self.step * np.stack([np.cos(HEADINGS), np.sin(HEADINGS)], axis=1)
        edges = world.edges()
        # A ray can block a move only where it meets an edge within step + clearance of
        # its origin, at most ``reach`` from the robot: each index cell (a square of side
        # reach) lists the edges within reach of any of its points.
        reach = self.step + footprint.clearance + footprint.radius + 1e-6
        # Two cells beyond those of the edges' own extent, no cell lists an edge.
        (x0, y0), (x1, y1) = edges.reshape(-1, 2).min(axis=0), edges.reshape(-1, 2).max(axis=0)
        cx = np.arange(math.floor(x0 / reach) - 2, math.floor(x1 / reach) + 3)
        cy = np.arange(math.floor(y0 / reach) - 2, math.floor(y1 / reach) + 3)
        lo = np.stack(np.meshgrid(cx, cy, indexing="ij"), axis=-1).reshape(-1, 1, 2) * reach - reach
        near = ((np.maximum(edges[:, :2], edges[:, 2:]) >= lo)
                & (np.minimum(edges[:, :2], edges[:, 2:]) <= lo + 3 * reach)).all(axis=2)
        cells, which = np.nonzero(near)
        origins, directions = footprint.rays_at(np.zeros(2))
        self._mask_data = (
            np.hstack([origins, directions, np.tile(footprint.setbacks(), 8)[:, None]]),
            edges, np.searchsorted(cells, np.arange(len(cx) * len(cy) + 1)).astype(np.int64),
            which.astype(np.int64), np.array([cx[0], cy[0], len(cx), len(cy)], dtype=np.int64),
            np.array([reach, self.step + footprint.clearance + 1.0,
                      self.step + footprint.clearance + MASK_TOLERANCE]))

    def mask(self, xy: np.ndarray) -> np.ndarray:
        """(8,) bool: :func:`pcnav.geometry.free_distances` and ``action_mask`` at xy (m)."""
        bits = mask_bits(float(xy[0]), float(xy[1]), *self._mask_data)
        return (bits >> np.arange(8)) & 1 == 1

    def masks(self, points: np.ndarray) -> np.ndarray:
        """(M, 8) bool: :meth:`mask` at each of the points (M, 2) m, e.g. the place cells'
        centres (the actions replay may teach, ``[replay] free_actions``)."""
        return np.array([self.mask(xy) for xy in np.asarray(points, dtype=float)],
                        dtype=bool).reshape(-1, 8)


def _heuristic(world, footprint: Footprint, start: np.ndarray,
               kind: str) -> tuple[tuple, float, float]:
    """The heuristic's data for lattice_search, its mode and what it takes off the
    distance (m). Mode 1 (kind 'geodesic'): the octile geodesic to the goal, less the
    goal radius and MERGE_DRIFT; mode 0: the straight octile distance less the goal
    radius, for kind 'straight' (the search before the geodesic, whose expansions the
    random-wall generator still counts), where a free point of the goal disc may not see
    its centre (:func:`goal_seen`), or where a grown wall holds the start. Raises
    WorldError when the grown walls close every way."""
    radius = max(0.0, footprint.radius - GROWTH_SAFETY)
    polygons, corners, around, to_goal = goal_distances(world, radius, "octile",
                                                        HEURISTIC_ARCS)
    sizes = [len(p) for p in polygons]
    verts = np.vstack(polygons) if polygons else np.empty((0, 2))
    normals, offsets = outward_normals(polygons, verts)
    boxes = np.array([np.hstack([p.min(axis=0), p.max(axis=0)]) for p in polygons]).reshape(-1, 4)
    data = (np.asarray(world.goal, dtype=float), corners, np.ascontiguousarray(around), to_goal,
            verts, np.cumsum([0] + sizes).astype(np.int64), normals, offsets, boxes)
    radius_off = OCTILE_MAX * world.goal_radius
    if (kind == "straight" or not goal_seen(world, polygons, normals, offsets)
            or inside_any(start[None], polygons)[0]):
        return data, 0.0, radius_off
    if not np.isfinite(geodesic(start[0], start[1], np.inf, *data)):
        raise WorldError(f"{world.name}: start ({start[0]:g}, {start[1]:g}) cannot reach the "
                         "goal (the walls grown by the robot's footprint close every way)")
    return data, 1.0, radius_off + MERGE_DRIFT


def _astar(world, start_xy, footprint: Footprint, step: float, max_nodes: int,
           heuristic: str) -> tuple[np.ndarray, int]:
    """(M + 1, 2) positions of one shortest action sequence from start_xy into the goal
    region, and the number of nodes expanded.

    Raises WorldError when the goal region cannot be reached: by the walls' own geometry
    (no robot passes where a point cannot), by the walls grown by the footprint, or
    when the lattice is exhausted; SearchLimitError after ``max_nodes`` expansions.
    A search longer than a few seconds shows its progress on stderr.
    """
    start = np.asarray(start_xy, dtype=float).reshape(2)
    where = f"{world.name}: start ({start[0]:g}, {start[1]:g}) cannot reach the goal"
    euclidean_shortest(world, start, Footprint(radius=0.0, clearance=0.0, rays=1))
    lat = Lattice(world, footprint, step)
    data, mode, off = _heuristic(world, footprint, start, heuristic)
    params = np.array([world.goal[0], world.goal[1], world.goal_radius ** 2, MERGE_GRID, mode,
                       off, lat.step])
    nodes = _Nodes(4096)
    nodes.pos[0], nodes.g[0], nodes.parent[0] = start, 0, -1
    nodes.h[0], nodes.geo[0] = moves_to_goal(start[0], start[1], np.inf, data, params)
    nodes.table = rehash(np.array([[round(start[0] / MERGE_GRID) * KEY_ROW
                                    + round(start[1] / MERGE_GRID), 0]]), 2 * 4096)
    nodes.heap[0] = (nodes.h[0], 0, 0, 0)
    state = np.array([1, 0, 0, -1, 1, nodes.h[0]], dtype=np.int64)
    with tqdm(unit=" nodes", desc=f"planning {world.name} from ({start[0]:g}, {start[1]:g})",
              file=sys.stderr, delay=PROGRESS_DELAY, unit_scale=True) as bar:
        while True:
            status = search(nodes.pos, nodes.g, nodes.parent, nodes.closed, nodes.h, nodes.geo,
                            nodes.table, nodes.heap, state, lat.moves, lat._mask_data,
                            data, params, max_nodes, PROGRESS_EVERY)
            if status == FULL:
                nodes.grow()
            elif status == PAUSED:
                bar.set_postfix_str(f"the goal at least {state[5]} moves away", refresh=False)
                bar.update(int(state[2]) - bar.n)
            else:
                break
    if status == LIMIT:
        raise SearchLimitError(
            f"no path to the goal found within {max_nodes:,} lattice nodes of {step:g} m "
            f"moves (world.planner_nodes), where the planner stops (the goal is at least "
            f"{state[5]} moves away: a long detour, or robot.step too short)")
    if status == EXHAUSTED:
        raise WorldError(f"{where} (every lattice path is blocked)")
    path, k = [], int(state[3])
    while k >= 0:
        path.append(nodes.pos[k].copy())
        k = int(nodes.parent[k])
    return np.array(path[::-1]), int(state[2])


class _Nodes:
    """The search's arrays (:func:`pcnav.sim.lattice_search.search`), doubled as it
    needs: per node its position (m), actions from the start, parent (-1: the start),
    whether expanded, its heuristic (actions) and geodesic (m); the merge table and the
    queue."""

    def __init__(self, capacity: int):
        self.pos = np.empty((capacity, 2))
        self.g = np.empty(capacity, dtype=np.int64)
        self.parent = np.empty(capacity, dtype=np.int64)
        self.closed = np.zeros(capacity, dtype=bool)
        self.h = np.empty(capacity, dtype=np.int64)
        self.geo = np.empty(capacity)
        self.heap = np.empty((capacity, 4), dtype=np.int64)
        self.table = np.full((2 * capacity, 2), -1, dtype=np.int64)

    def grow(self) -> None:
        for name in ("pos", "g", "parent", "closed", "h", "geo", "heap"):
            a = getattr(self, name)
            setattr(self, name, np.concatenate([a, np.zeros_like(a)]))
        self.table = rehash(self.table, 4 * len(self.g))


def optimal_path(world, start_xy, footprint: Footprint, step: float = RobotConfig.step, *,
                 max_nodes: int = WorldConfig.planner_nodes,
                 heuristic: str = "geodesic") -> np.ndarray:
    """(M+1, 2) positions of one shortest action sequence from start_xy to the goal region (m).

    heuristic: 'geodesic' or 'straight' (:func:`_heuristic`). Planned once per world,
    start, footprint, step and heuristic (pcnav.sim.plan_cache). Raises WorldError when
    the goal region cannot be reached.
    """
    key = plan_key(world, start_xy, footprint, step, heuristic)
    path = recall(key)
    if path is None:
        path, expanded = _astar(world, start_xy, footprint, step, max_nodes, heuristic)
        remember(key, path, expanded)
    return path


def min_actions(world, start_xy, footprint: Footprint, step: float = RobotConfig.step, *,
                max_nodes: int = WorldConfig.planner_nodes, heuristic: str = "geodesic") -> int:
    """M: the fewest actions from start_xy into the goal region under the simulator's mask."""
    return len(optimal_path(world, start_xy, footprint, step, max_nodes=max_nodes,
                            heuristic=heuristic)) - 1


