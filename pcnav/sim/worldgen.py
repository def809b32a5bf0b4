"""The maze generator (docs/model.md section 1): N walls at random, and evaluation suites.

Walls are drawn one at a time, each with a uniformly random centre in the arena, a
uniformly random orientation and a length (fixed, or uniform in a range); a wall closer
than ``wall_gap`` to an earlier wall or to the arena's sides (centre lines) is redrawn.
Random starts and a random goal, when asked for, are drawn after the walls, uniformly
over the points clear of every wall, at least ``min_distance`` from each other. A
finished layout is kept only if it is valid (:func:`pcnav.sim.world.validate`: starts
and goal clear of the walls, every start reaching the goal by the planner); otherwise
the whole layout is redrawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pcnav.config import WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import Footprint, segment_distances, wall_distances
from pcnav.sim.world import BODY, World, validate

MAX_LAYOUTS = 200
"""Layouts tried before the generator gives up (dense long walls block a start often)."""

WALL_DRAWS = 1000
"""Candidate positions tried for one wall before its layout is abandoned."""

BATCH = 32
"""Candidates drawn at once for one wall, or for one random start or goal."""

POINT_DRAWS = 4096
"""Candidate positions tried for one random start or goal before its layout is abandoned."""

MIN_DISTANCE = 1.0
"""Default minimum distance between random starts and the goal (m)."""

PLAN_NODES = 10_000
"""A* expansions allowed per start when a random layout is validated, with the straight
(octile) heuristic: a layout whose start needs more (a path through a labyrinth, or
none at all) is redrawn. The rule the shipped mazes and suites were drawn by: the same
seed draws the same world."""

GRID = 0.005
"""Cell size of the occupancy grid that screens layouts before the planner (m)."""


def _area_bound(n_walls: int, cfg: WorldConfig, length: float) -> None:
    """Refuse at once what cannot fit: the (gap/2)-neighbourhoods of the walls (of at
    least ``length`` m) are disjoint and lie inside the arena shrunk by gap/2, so their
    areas must add up."""
    x0, x1, y0, y1 = cfg.arena
    g = cfg.wall_gap
    room = max(0.0, x1 - x0 - g) * max(0.0, y1 - y0 - g)
    need = n_walls * (length * g + np.pi * (g / 2) ** 2)
    if need > room:
        raise WorldError(f"{n_walls} walls of {length:g} m kept {g:g} m apart need at least "
                         f"{need:.2f} m^2, the arena has {room:.2f} m^2")


def _point_bound(n_points: int, cfg: WorldConfig, min_distance: float) -> None:
    """Refuse at once points that cannot be ``min_distance`` apart: discs of radius
    min_distance / 2 around them are disjoint and lie in the arena grown by that radius."""
    x0, x1, y0, y1 = cfg.arena
    h = min_distance / 2
    room = (x1 - x0 + 2 * h) * (y1 - y0 + 2 * h)
    if n_points > 1 and n_points * np.pi * h**2 > room:
        raise WorldError(f"{n_points} starts and goal cannot be {min_distance:g} m apart "
                         f"in an arena of {x1 - x0:g} m x {y1 - y0:g} m")


def _draw_walls(n_walls: int, rng: np.random.Generator, cfg: WorldConfig,
                lengths: tuple[float, float], draws: int) -> np.ndarray | None:
    """(n_walls, 4) walls drawn one by one, or None if one found no room in ``draws`` tries.

    lengths: (shortest, longest) wall length (m); equal ends draw no length (the stream of
    random numbers is then that of the fixed-length recipe)."""
    x0, x1, y0, y1 = cfg.arena
    g, half = cfg.wall_gap, 0.5 * lengths[1]
    walls = np.empty((0, 4))
    for _ in range(n_walls):
        for _ in range(0, draws, BATCH):
            centre = rng.uniform([x0, y0], [x1, y1], size=(BATCH, 2))
            angle = rng.uniform(0.0, np.pi, size=BATCH)
            half_len = (0.5 * rng.uniform(*lengths, size=(BATCH, 1))
                        if lengths[0] < lengths[1] else half)
            d = half_len * np.stack([np.cos(angle), np.sin(angle)], axis=1)
            cand = np.hstack([centre - d, centre + d])
            xs, ys = cand[:, [0, 2]], cand[:, [1, 3]]
            ok = ((xs.min(axis=1) >= x0 + g) & (xs.max(axis=1) <= x1 - g)
                  & (ys.min(axis=1) >= y0 + g) & (ys.max(axis=1) <= y1 - g))
            # Only walls whose centres are closer than length + gap can be too close.
            mid = 0.5 * (walls[:, :2] + walls[:, 2:])
            near = np.flatnonzero(np.linalg.norm(mid[None] - centre[:, None], axis=2).min(
                axis=0, initial=np.inf) < 2 * half + g) if len(walls) else []
            if len(near):
                ok &= segment_distances(cand, walls[near]).min(axis=1) >= g
            good = np.flatnonzero(ok)
            if len(good):
                walls = np.vstack([walls, cand[good[0]]])
                break
        else:
            return None
    return walls


def _draw_points(n_points: int, rng: np.random.Generator, cfg: WorldConfig,
                 walls: np.ndarray, clearance: float, min_distance: float,
                 fixed: np.ndarray) -> np.ndarray | None:
    """(n_points, 2) positions at least ``clearance`` from every wall box and
    ``min_distance`` from each other and from the ``fixed`` (K, 2) points, or None."""
    x0, x1, y0, y1 = cfg.arena
    probe = World(name="", arena=cfg.arena, walls=walls, starts=np.empty((0, 2)),
                  goal=np.zeros(2), goal_radius=cfg.goal_radius,
                  wall_thickness=cfg.wall_thickness)
    segments = probe.segments()
    points = np.asarray(fixed, dtype=float).reshape(-1, 2)
    for _ in range(n_points):
        for _ in range(0, POINT_DRAWS, BATCH):
            cand = rng.uniform([x0, y0], [x1, y1], size=(BATCH, 2))
            ok = wall_distances(cand, segments, cfg.wall_thickness) >= clearance
            if len(points):
                ok &= np.linalg.norm(cand[:, None] - points[None], axis=2).min(
                    axis=1) >= min_distance
            good = np.flatnonzero(ok)
            if len(good):
                points = np.vstack([points, cand[good[0]]])
                break
        else:
            return None
    return points[len(points) - n_points:]


def _passable(world: World, footprint: Footprint) -> bool:
    """Whether every start may reach the goal region: a quick screen before the planner.

    A free move of a disc robot keeps its centre about the footprint's radius from every
    wall box, less the gap between two of its rays. On a grid of ``GRID`` cells, a cell
    is open when its centre lies that far (less two cells, for the grid's own error) from
    the rasterised walls; a start whose open region holds no cell of the goal region
    cannot reach the goal, and the planner (A*, which must explore everything it can
    reach before it gives up) need not be asked. The margins are an estimate, not a
    proof: the screen may turn away a layout A* would accept (the generator then draws
    the next one), never the reverse, and the shipped mazes come out as before. A point
    robot (radius 0) passes everywhere here.
    """
    spacing = 2 * footprint.radius / max(footprint.rays - 1, 1)
    keep = footprint.radius - spacing - 2 * GRID
    if keep <= 0:
        return True
    x0, x1, y0, y1 = world.arena
    shape = (int(np.ceil((x1 - x0) / GRID)) + 1, int(np.ceil((y1 - y0) / GRID)) + 1)
    walls = np.zeros(shape, dtype=bool)
    for ax, ay, bx, by in world.segments():
        t = np.linspace(0.0, 1.0, int(np.hypot(bx - ax, by - ay) / (0.5 * GRID)) + 2)
        i = np.clip(np.rint((ax + t * (bx - ax) - x0) / GRID).astype(int), 0, shape[0] - 1)
        j = np.clip(np.rint((ay + t * (by - ay) - y0) / GRID).astype(int), 0, shape[1] - 1)
        walls[i, j] = True
    room = ndimage.distance_transform_edt(~walls) * GRID - 0.5 * world.wall_thickness
    regions, _ = ndimage.label(room > keep, structure=np.ones((3, 3)))
    gx, gy = np.meshgrid(x0 + GRID * np.arange(shape[0]), y0 + GRID * np.arange(shape[1]),
                         indexing="ij")
    near_goal = np.hypot(gx - world.goal[0], gy - world.goal[1]) <= world.goal_radius + GRID
    goal_regions = set(np.unique(regions[near_goal])) - {0}
    for sx, sy in world.starts:
        i, j = int(round((sx - x0) / GRID)), int(round((sy - y0) / GRID))
        if regions[i, j] not in goal_regions:
            return False
    return True


def generate_world(n_walls: int, seed: int, *, cfg: WorldConfig | None = None,
                   footprint: Footprint | None = None, step: float = 0.08,
                   name: str | None = None, wall_length: tuple[float, float] | None = None,
                   random_starts: int = 0, random_goal: bool = False,
                   min_distance: float = MIN_DISTANCE, max_layouts: int = MAX_LAYOUTS,
                   wall_draws: int = WALL_DRAWS, heuristic: str = "straight",
                   max_nodes: int = PLAN_NODES,
                   progress: Callable[[int], None] | None = None) -> World:
    """A valid world of ``n_walls`` random walls, the same for the same seed.

    cfg: arena, starts, goal and wall recipe (None: the paper's, docs/model.md section
    1); footprint: the robot the world must be valid for (None: pcnav's body robot,
    which also makes it valid for the point robot); wall_length: (shortest, longest)
    wall length in metres, drawn uniformly per wall (None: ``cfg.wall_length`` for every
    wall); random_starts: when > 0, that many starts drawn at random instead of
    ``cfg.starts``; random_goal: a goal drawn at random instead of ``cfg.goal`` (drawn
    before the starts); min_distance: the least distance between any two random points
    and between a random point and the fixed goal or starts it must keep away from (m).
    heuristic, max_nodes: the planner's, validating each layout (the default, the
    straight search within PLAN_NODES, is the rule the shipped worlds were drawn by;
    'geodesic' and the planner's own limit keep large arenas). Raises WorldError when no
    valid layout turns up within ``max_layouts`` layouts, or at once when the request
    cannot be met. ``progress(k)`` is called as layout k (1, 2, ...) is drawn.
    """
    cfg = cfg or WorldConfig()
    footprint = footprint or footprint_of(BODY)
    lengths = wall_length or (cfg.wall_length, cfg.wall_length)
    if n_walls < 0:
        raise WorldError(f"--walls must be >= 0, not {n_walls}")
    if not 0 < lengths[0] <= lengths[1]:
        raise WorldError(f"--wall-length must be > 0 (and a range low:high with low <= high), "
                         f"not {lengths[0]:g}:{lengths[1]:g}")
    if random_starts < 0:
        raise WorldError(f"--random-starts must be >= 0, not {random_starts}")
    if not 0 <= min_distance < math.inf:
        raise WorldError(f"--min-distance must be a finite number >= 0 (m), not {min_distance:g}")
    _area_bound(n_walls, cfg, lengths[0])
    _point_bound(random_starts + bool(random_goal), cfg, min_distance)
    rng = np.random.default_rng(seed)
    name = name or f"walls{n_walls}-seed{seed}"
    if (random_starts or random_goal) and min_distance <= cfg.goal_radius:
        raise WorldError(f"--min-distance {min_distance:g} m must exceed the goal radius "
                         f"{cfg.goal_radius:g} m, or a start could lie in the goal region")
    clearance = footprint.clearance + step  # a random point has room for one step all round
    packed = 0
    placed = 0
    for layout in range(1, max_layouts + 1):
        if progress is not None:
            progress(layout)
        walls = _draw_walls(n_walls, rng, cfg, lengths, wall_draws)
        if walls is None:
            continue
        packed += 1
        goal, starts = np.array(cfg.goal), np.array(cfg.starts)
        if random_goal:
            drawn = _draw_points(1, rng, cfg, walls, clearance, min_distance,
                                 np.empty((0, 2)) if random_starts else starts)
            if drawn is None:
                continue
            goal = drawn[0]
        if random_starts:
            starts = _draw_points(random_starts, rng, cfg, walls, clearance, min_distance,
                                  goal[None])
            if starts is None:
                continue
        placed += 1
        world = World(name=name, arena=cfg.arena, walls=walls, starts=starts,
                      goal=goal, goal_radius=cfg.goal_radius,
                      wall_thickness=cfg.wall_thickness)
        if not _passable(world, footprint):
            continue
        try:
            validate(world, footprint, step, max_nodes=max_nodes, heuristic=heuristic)
        except WorldError:
            continue
        return world
    why = ("no room for all the walls" if packed == 0
           else f"no room for the random starts and goal in {packed} packed layouts"
           if placed == 0 else f"{placed} packed layouts all blocked a start or the goal")
    raise WorldError(f"no valid world with {n_walls} walls (seed {seed}) after "
                     f"{max_layouts} layouts: {why}")


SUITE_CLASSES = ((0, 0.25), (10, 0.25), (20, 0.25), (40, 0.25), (10, 0.5), (25, 0.5),
                 (10, 0.8), (15, 0.8))
"""The clutter classes of an evaluation suite: (wall count, wall length in m)."""

SUITE_WORLDS_PER_CLASS = 3
"""Worlds per clutter class: the first with the paper's starts and goal, the others with
four random starts and a random goal."""


@dataclass(frozen=True)
class SuiteWorld:
    """One world of a suite: its name, clutter class and generator arguments."""

    name: str
    walls: int
    wall_length: float
    seed: int
    random_points: bool

    def command(self) -> str:
        """The ``pcnav world generate`` options that make this world alone."""
        extra = " --random-starts 4 --random-goal" if self.random_points else ""
        return (f"--walls {self.walls} --wall-length {self.wall_length:g}{extra} "
                f"--seed {self.seed} --name {self.name}")

    def generate(self) -> World:
        return generate_world(self.walls, self.seed, name=self.name,
                              wall_length=(self.wall_length, self.wall_length),
                              random_starts=4 if self.random_points else 0,
                              random_goal=self.random_points)


def suite(seed: int) -> list[SuiteWorld]:
    """The worlds of the suite made from ``seed``: world k (from 0) has seed 1000 seed + k."""
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    worlds = []
    for walls, length in SUITE_CLASSES:
        for i in range(SUITE_WORLDS_PER_CLASS):
            worlds.append(SuiteWorld(name=f"{walls:02d}x{length:.2f}-{i + 1}", walls=walls,
                                     wall_length=length, seed=1000 * seed + len(worlds),
                                     random_points=i > 0))
    return worlds
