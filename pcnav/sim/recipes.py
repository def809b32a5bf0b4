"""Structured worlds (issue 25): rooms with doors, serpentine corridors, U traps and large
arenas with many walls, beside the random straight walls of pcnav.sim.worldgen.

Every recipe takes a seed (the same seed, the same world) and an arena ``scale`` (1:
the paper's 2.2 m x 3.0 m, 2: 4.4 m x 6.0 m, ...), draws its walls, four starts and a
goal, and keeps a layout only if it is valid for the robot (default: pcnav's body) and
for the point robot (pcnav.sim.world.validate, with the planner's geodesic search:
every start reaches the goal); otherwise it draws the next, up to ``MAX_LAYOUTS``.
Write one with :func:`pcnav.sim.world.save_world`, or ``pcnav world recipe``. A
world's name says its recipe, its scale (when not 1) and its seed.

A structured suite (:func:`structured_suite`, ``pcnav world suite --structured``) is
N worlds of every kind of :data:`SUITE_KINDS` at every scale of :data:`SUITE_SCALES`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import Footprint
from pcnav.sim.world import BODY, MAX_WALLS, World, validate
from pcnav.sim.worldgen import _draw_points, generate_world

MAX_LAYOUTS = 50
"""Layouts a recipe draws before it gives up."""

DOOR = 0.4
"""Width of a door between two rooms (m)."""

STEP = 0.08
"""The robot's step the worlds are validated for (m), the paper's."""

POINT = footprint_of(RobotConfig(shape="point"))
"""Every recipe's world is valid for the paper's point robot too."""


def _arena(scale: float) -> WorldConfig:
    if not scale > 0:
        raise WorldError(f"--scale must be > 0, not {scale:g}")
    base = WorldConfig()
    return dataclasses.replace(base, arena=tuple(scale * v for v in base.arena))


def _points(rng, cfg: WorldConfig, walls: np.ndarray, box, n: int, footprint: Footprint,
            min_distance: float, fixed: np.ndarray | None = None) -> np.ndarray | None:
    """n random points in ``box`` (xmin, xmax, ymin, ymax), room for a step all round,
    min_distance from each other and from the ``fixed`` points (m)."""
    inner = dataclasses.replace(cfg, arena=tuple(box))
    fixed = np.empty((0, 2)) if fixed is None else np.asarray(fixed, dtype=float)
    return _draw_points(n, rng, inner, walls, footprint.clearance + STEP, min_distance,
                        fixed.reshape(-1, 2))


def _name(stem: str, scale: float, seed: int) -> str:
    """A recipe's world name: 'rooms2x2-seed5', or with its scale 'rooms2x2-scale2-seed5'."""
    return f"{stem}-seed{seed}" if scale == 1 else f"{stem}-scale{scale:g}-seed{seed}"


def rooms(seed: int, scale: float = 1.0, shape: tuple[int, int] = (2, 2),
          footprint: Footprint | None = None, name: str | None = None) -> World:
    """The arena cut into columns x rows rooms; the rooms joined by doors of DOOR m at
    random places along the walls of a random spanning tree (one way between any two
    rooms), every other wall between rooms closed; starts and goal at random, 1 m apart.
    name: the world's (default :func:`_name`'s), as for every recipe."""
    cfg, (columns, rows) = _arena(scale), shape
    footprint = footprint or footprint_of(BODY)

    def layout(rng):
        x0, x1, y0, y1 = cfg.arena
        xs, ys = np.linspace(x0, x1, columns + 1), np.linspace(y0, y1, rows + 1)
        seen, stack, doors = {(0, 0)}, [(0, 0)], set()
        while stack:  # depth-first spanning tree of the rooms
            i, j = stack[-1]
            nxt = [(i + a, j + b) for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= i + a < columns and 0 <= j + b < rows and (i + a, j + b) not in seen]
            if not nxt:
                stack.pop()
                continue
            room = nxt[rng.integers(len(nxt))]
            doors.add(frozenset({(i, j), room}))
            seen.add(room)
            stack.append(room)
        walls = []
        for i in range(columns):
            for j in range(rows):
                for room, line in (((i + 1, j), (xs[i + 1], ys[j], xs[i + 1], ys[j + 1])),
                                   ((i, j + 1), (xs[i], ys[j + 1], xs[i + 1], ys[j + 1]))):
                    if room[0] < columns and room[1] < rows:
                        walls += _with_door(np.array(line), rng,
                                            frozenset({(i, j), room}) in doors)
        walls = np.array(walls)
        goal = _points(rng, cfg, walls, cfg.arena, 1, footprint, 1.0)
        return walls, goal, _points(rng, cfg, walls, cfg.arena, 4, footprint, 1.0, goal)

    return _draw(name or _name(f"rooms{columns}x{rows}", scale, seed), seed, cfg, footprint,
                 layout)


def _with_door(line: np.ndarray, rng, door: bool) -> list[np.ndarray]:
    """The wall ``line`` (4,), whole or with a DOOR-wide gap at a random place."""
    if not door:
        return [line]
    a, b = line[:2], line[2:]
    length = np.linalg.norm(b - a)
    t = rng.uniform(0.1 + DOOR / 2, length - 0.1 - DOOR / 2) / length
    half = DOOR / 2 / length
    return [np.hstack([a, a + (t - half) * (b - a)]), np.hstack([a + (t + half) * (b - a), b])]


def serpentine(seed: int, scale: float = 1.0, walls: int = 4,
               footprint: Footprint | None = None, name: str | None = None) -> World:
    """``walls`` walls across the arena at even heights, alternately from the west and
    the east side (the first side at random), each leaving an opening of 0.4-0.6 m x
    scale at the other; the goal in the top corridor, a start in each of the four
    below it (fewer corridors: several starts in the bottom one)."""
    cfg = _arena(scale)
    footprint = footprint or footprint_of(BODY)

    def layout(rng):
        x0, x1, y0, y1 = cfg.arena
        heights = np.linspace(y0, y1, walls + 2)
        side = rng.integers(2)
        lines = []
        for k, y in enumerate(heights[1:-1]):
            opening = scale * rng.uniform(0.4, 0.6)
            west = (k + side) % 2 == 0
            lines.append([x0, y, x1 - opening, y] if west else [x1, y, x0 + opening, y])
        lines = np.array(lines)
        corridor = [(x0, x1, heights[k], heights[k + 1]) for k in range(walls + 1)]
        points = _points(rng, cfg, lines, corridor[-1], 1, footprint, 0.0)
        for k in range(4):
            if points is not None:
                more = _points(rng, cfg, lines, corridor[max(walls - 1 - k, 0)], 1, footprint,
                               0.5 * scale, points)
                points = None if more is None else np.vstack([points, more])
        return lines, None if points is None else points[:1], None if points is None else (
            points[1:])

    return _draw(name or _name(f"serpentine{walls}", scale, seed), seed, cfg, footprint,
                 layout)


def u_trap(seed: int, scale: float = 1.0, footprint: Footprint | None = None,
           name: str | None = None) -> World:
    """A U of three walls (a bar 0.8-1.2 m x scale wide, arms 0.5-0.8 m x scale long)
    across the arena's middle, its cup open toward the starts below it and its bar
    between them and the goal above: the straight way leads into the cup."""
    cfg = _arena(scale)
    footprint = footprint or footprint_of(BODY)

    def layout(rng):
        x0, x1, y0, y1 = cfg.arena
        width, depth = scale * rng.uniform(0.8, 1.2), scale * rng.uniform(0.5, 0.8)
        xc = rng.uniform(x0 + width / 2 + 0.3 * scale, x1 - width / 2 - 0.3 * scale)
        yb = rng.uniform(0.5 * (y0 + y1), y1 - 0.6 * scale)
        a, b = xc - width / 2, xc + width / 2
        lines = np.array([[a, yb, b, yb], [a, yb, a, yb - depth], [b, yb, b, yb - depth]])
        goal = _points(rng, cfg, lines, (x0, x1, yb + 0.2 * scale, y1), 1, footprint, 0.0)
        cup = (a, b, max(y0, yb - depth - 0.6 * scale), yb)
        return lines, goal, _points(rng, cfg, lines, cup, 4, footprint, 0.2 * scale)

    return _draw(name or _name("utrap", scale, seed), seed, cfg, footprint, layout)


def large(seed: int, scale: float = 2.0, walls: int | None = None,
          footprint: Footprint | None = None, name: str | None = None) -> World:
    """``walls`` random walls 0.25-0.8 m long (None: 20 per paper arena of area, 80 at
    scale 2, 180 at scale 3; at most MAX_WALLS, what a world file holds), four random
    starts and a random goal 1 m x scale apart (pcnav.sim.worldgen.generate_world,
    validated by the geodesic planner)."""
    cfg = _arena(scale)
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    walls = round(20 * scale ** 2) if walls is None else walls
    if walls > MAX_WALLS:
        raise WorldError(f"{walls} walls: a world file holds at most {MAX_WALLS} (--walls)")
    return generate_world(walls, seed, cfg=cfg, footprint=footprint,
                          name=name or _name(f"large{walls}", scale, seed),
                          wall_length=(0.25, 0.8),
                          random_starts=4, random_goal=True, min_distance=scale,
                          max_layouts=MAX_LAYOUTS, heuristic="geodesic",
                          max_nodes=WorldConfig.planner_nodes)


def _draw(name: str, seed: int, cfg: WorldConfig, footprint: Footprint, layout) -> World:
    """The first valid world ``layout(rng)`` draws -> (walls, goal (1, 2), starts (4, 2)),
    a None among them meaning no room for the points; WorldError after MAX_LAYOUTS."""
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    rng = np.random.default_rng(seed)
    for _ in range(MAX_LAYOUTS):
        walls, goal, starts = layout(rng)
        if goal is None or starts is None:
            continue
        world = World(name=name, arena=cfg.arena, walls=walls, starts=starts, goal=goal[0],
                      goal_radius=cfg.goal_radius, wall_thickness=cfg.wall_thickness)
        try:
            for robot in (footprint, POINT):
                validate(world, robot, STEP)
        except WorldError:
            continue
        return world
    raise WorldError(f"{name}: no valid layout after {MAX_LAYOUTS} (seed {seed})")


RECIPES = {"rooms": rooms, "serpentine": serpentine, "u-trap": u_trap, "large": large}
"""The recipes by the name ``pcnav world recipe`` knows them by."""


SUITE_KINDS = {"rooms": "rooms", "serpentine": "serpentine", "u-trap": "u-trap",
               "walls": "large"}
"""The kinds of world of a structured suite -> the recipe that makes them: rooms with
doors, a serpentine corridor, a U trap, and random walls at the paper's density (20 walls
per 2.2 m x 3.0 m of area, the large recipe at any scale)."""

SUITE_KIND_NAMES = {"rooms": "rooms with doors (2 x 2)", "serpentine": "serpentine (4 walls)",
                    "u-trap": "U trap", "walls": "random walls (20 per paper arena of area)"}
"""How a structured suite's README names each kind."""

SUITE_SCALES = (1, 2)
"""A structured suite's arena sizes: the paper's 2.2 m x 3.0 m, and 4.4 m x 6.0 m (4x
the area)."""

SUITE_PER_KIND = 5
"""Worlds per kind and scale of a structured suite, by default."""

MAX_PER_KIND = 1000 // (len(SUITE_KINDS) * len(SUITE_SCALES))
"""The most worlds per kind and scale: a suite's seeds stay within its 1000 (seed
1000 S + 125 g + i for world i of group g), so suites of different seeds share none."""


@dataclass(frozen=True)
class StructuredWorld:
    """One world of a structured suite: its name, kind (:data:`SUITE_KINDS`), scale and
    recipe seed."""

    name: str
    kind: str
    scale: int
    seed: int

    def command(self) -> str:
        """The ``pcnav world recipe`` arguments that make this world alone (without --out)."""
        return (f"{SUITE_KINDS[self.kind]} --seed {self.seed} --scale {self.scale:g} "
                f"--name {self.name}")

    def generate(self) -> World:
        """The world, validated for pcnav's body robot and for the point robot."""
        world = RECIPES[SUITE_KINDS[self.kind]](self.seed, scale=self.scale, name=self.name)
        for robot in (footprint_of(BODY), POINT):
            validate(world, robot, STEP)
        return world


def structured_suite(seed: int, per_kind: int = SUITE_PER_KIND) -> list[StructuredWorld]:
    """The worlds of the structured suite made from ``seed``: for every scale and kind (in
    the order of SUITE_SCALES and SUITE_KINDS; group g from 0), worlds i = 0 ... per_kind - 1
    with seed 1000 seed + MAX_PER_KIND g + i, named '<kind>-scale<K>-<i + 1>'. A suite of
    fewer worlds per kind is the first worlds of a larger one."""
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    if not 1 <= per_kind <= MAX_PER_KIND:
        raise WorldError(f"--per-kind must be 1-{MAX_PER_KIND} (a suite's seeds stay within "
                         f"its 1000), not {per_kind}")
    groups = [(scale, kind) for scale in SUITE_SCALES for kind in SUITE_KINDS]
    return [StructuredWorld(f"{kind}-scale{scale}-{i + 1}", kind, scale,
                            1000 * seed + MAX_PER_KIND * g + i)
            for g, (scale, kind) in enumerate(groups) for i in range(per_kind)]
