"""The maze generator (MODEL.md section 1): N walls of fixed length at random.

Walls are drawn one at a time, each with a uniformly random centre in the arena and a
uniformly random orientation; a wall closer than ``wall_gap`` to an earlier wall or to
the arena's sides (centre lines) is redrawn. A finished layout is kept only if it is
valid (:func:`pcnav.sim.world.validate`: starts and goal clear of the walls, every
start reaching the goal by the planner); otherwise the whole layout is redrawn.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pcnav.config import WorldConfig
from pcnav.errors import WorldError
from pcnav.geometry import Footprint, segment_distances
from pcnav.sim.world import BODY, World, validate

MAX_LAYOUTS = 50
"""Layouts tried before the generator gives up."""

WALL_DRAWS = 1000
"""Candidate positions tried for one wall before its layout is abandoned."""

BATCH = 32
"""Candidates drawn at once for one wall."""


def _area_bound(n_walls: int, cfg: WorldConfig) -> None:
    """Refuse at once what cannot fit: the (gap/2)-neighbourhoods of the walls are
    disjoint and lie inside the arena shrunk by gap/2, so their areas must add up."""
    x0, x1, y0, y1 = cfg.arena
    g, length = cfg.wall_gap, cfg.wall_length
    room = max(0.0, x1 - x0 - g) * max(0.0, y1 - y0 - g)
    need = n_walls * (length * g + np.pi * (g / 2) ** 2)
    if need > room:
        raise WorldError(f"{n_walls} walls of {length:g} m kept {g:g} m apart need at least "
                         f"{need:.2f} m^2, the arena has {room:.2f} m^2")


def _draw_walls(n_walls: int, rng: np.random.Generator, cfg: WorldConfig,
                draws: int) -> np.ndarray | None:
    """(n_walls, 4) walls drawn one by one, or None if one found no room in ``draws`` tries."""
    x0, x1, y0, y1 = cfg.arena
    g, half = cfg.wall_gap, 0.5 * cfg.wall_length
    walls = np.empty((0, 4))
    for _ in range(n_walls):
        for _ in range(0, draws, BATCH):
            centre = rng.uniform([x0, y0], [x1, y1], size=(BATCH, 2))
            angle = rng.uniform(0.0, np.pi, size=BATCH)
            d = half * np.stack([np.cos(angle), np.sin(angle)], axis=1)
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


def generate_world(n_walls: int, seed: int, *, cfg: WorldConfig | None = None,
                   footprint: Footprint | None = None, step: float = 0.08,
                   name: str | None = None, max_layouts: int = MAX_LAYOUTS,
                   wall_draws: int = WALL_DRAWS,
                   progress: Callable[[int], None] | None = None) -> World:
    """A valid world of ``n_walls`` random walls, the same for the same seed.

    cfg: arena, starts, goal and wall recipe (None: MODEL.md's); footprint: the robot
    the world must be valid for (None: pcnav's body robot, which also makes it valid
    for the point robot). Raises WorldError when no valid layout turns up within
    ``max_layouts`` layouts, or at once when the walls cannot fit in the arena.
    ``progress(k)`` is called as layout k (1, 2, ...) is drawn.
    """
    cfg = cfg or WorldConfig()
    footprint = footprint or Footprint.of(BODY)
    if n_walls < 0:
        raise WorldError(f"--walls must be >= 0, not {n_walls}")
    _area_bound(n_walls, cfg)
    rng = np.random.default_rng(seed)
    name = name or f"walls{n_walls}-seed{seed}"
    packed = 0
    for layout in range(1, max_layouts + 1):
        if progress is not None:
            progress(layout)
        walls = _draw_walls(n_walls, rng, cfg, wall_draws)
        if walls is None:
            continue
        packed += 1
        world = World(name=name, arena=cfg.arena, walls=walls, starts=np.array(cfg.starts),
                      goal=np.array(cfg.goal), goal_radius=cfg.goal_radius,
                      wall_thickness=cfg.wall_thickness)
        try:
            validate(world, footprint, step)
        except WorldError:
            continue
        return world
    why = ("no room for all the walls" if packed == 0
           else f"{packed} packed layouts all blocked a start or the goal")
    raise WorldError(f"no valid world with {n_walls} walls (seed {seed}) after "
                     f"{max_layouts} layouts: {why}")
