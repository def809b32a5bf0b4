"""Change pairs: a world A and the world B it becomes after learning, A with walls added (a
blocked route) or removed (a shortcut) (docs/model.md section 6.3).

- :func:`new_walls`: the walls of B that A lacks; :func:`check_pair`: what a pair must
  share (arena, goal, goal radius, wall thickness) and that it differs at all;
- :func:`changed_world`: A with walls added and removed, as a config lists them;
- :func:`blocked_route`: A with one wall across the optimal route from the starts a
  trial uses after the change, for every robot, leaving a detour (B valid for every
  robot, the summed optimum longer by at least ``min_detour`` actions);
- :func:`opened_shortcut`: A without the one wall whose removal shortens the summed
  optimum the most (by at least ``min_gain`` actions for every robot).

Both generators are seeded (the same world and seed, the same B) and plan with
pcnav.sim.planner (its plans are kept, pcnav.sim.plan_cache); ``pcnav world change``
writes a pair.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from pcnav.config import RobotConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import Footprint, crosses_any_wall, segment_distances
from pcnav.sim.planner import min_actions, optimal_path
from pcnav.sim.world import BODY, World, check_name, validate

SAME_WALL = 1e-3
"""Two walls are one when their ends agree within this (m), in either direction."""

ROBOTS = (footprint_of(BODY), footprint_of(RobotConfig(shape="point")))
"""The robots a generated pair is made for: pcnav's body and the paper's point robot."""

AFTER_STARTS = (2, 3, 4)
"""The starts a trial uses after the change by default: the learnt routes to block."""

CANDIDATES = 500
"""Walls :func:`blocked_route` draws before it gives up."""


def _matches(walls: np.ndarray, wall: np.ndarray, tol: float) -> np.ndarray:
    """(K,) bool: each of ``walls`` (K, 4) is ``wall`` (4,) within ``tol``, either way round."""
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    flipped = np.asarray(wall, dtype=float)[[2, 3, 0, 1]]
    return (np.abs(walls - wall).max(axis=1, initial=0.0) <= tol) | (
        np.abs(walls - flipped).max(axis=1, initial=0.0) <= tol)


def new_walls(a: World, b: World, tol: float = SAME_WALL) -> np.ndarray:
    """(K, 4) the interior walls of ``b`` (its scene's) that ``a`` lacks."""
    walls = np.asarray(b.walls, dtype=float).reshape(-1, 4)
    old = np.asarray(a.walls, dtype=float).reshape(-1, 4)
    return walls[[not _matches(old, w, tol).any() for w in walls]].reshape(-1, 4)


def check_pair(a: World, b: World) -> None:
    """Raise WorldError unless ``b`` can follow ``a`` in a trial: the same arena (so the
    same place cells), goal, goal radius and wall thickness, and some wall added or
    removed."""
    for what, x, y in (("arena", a.arena, b.arena), ("goal", a.goal, b.goal),
                       ("goal_radius", a.goal_radius, b.goal_radius),
                       ("wall_thickness", a.wall_thickness, b.wall_thickness)):
        if not np.allclose(np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                           rtol=0.0, atol=1e-9):
            shown = [", ".join(f"{v:g}" for v in np.ravel(w)) for w in (x, y)]
            raise WorldError(f"{b.name}'s {what} [{shown[1]}] differs from {a.name}'s "
                             f"[{shown[0]}]: a change adds or removes walls, the {what} stays")
    if not len(new_walls(a, b)) and not len(new_walls(b, a)):
        raise WorldError(f"{b.name} has the walls of {a.name}: no change")


def changed_world(a: World, add: Sequence, remove: Sequence, name: str) -> World:
    """``a`` with the walls ``remove`` (each a wall of ``a``, within SAME_WALL m) removed
    and ``add`` added, named ``name``; not validated (:func:`pcnav.sim.world.validate`)."""
    walls = np.asarray(a.walls, dtype=float).reshape(-1, 4)
    mapped = np.ones(len(walls), dtype=bool) if a.mapped is None else np.asarray(a.mapped)
    keep = np.ones(len(walls), dtype=bool)
    for k, wall in enumerate(np.asarray(remove, dtype=float).reshape(-1, 4)):
        found = _matches(walls, wall, SAME_WALL) & keep
        if not found.any():
            raise WorldError(f"remove_walls[{k}] {wall.tolist()}: no wall of {a.name} there "
                             f"(within {SAME_WALL * 1000:g} mm)")
        keep[np.flatnonzero(found)[0]] = False
    added = np.asarray(add, dtype=float).reshape(-1, 4)
    flags = np.concatenate([mapped[keep], np.ones(len(added), dtype=bool)])
    return dataclasses.replace(a, name=name, walls=np.vstack([walls[keep], added]),
                               mapped=None if flags.all() else flags, source=None)


def _sums(world: World, robots: Sequence[Footprint], starts: Sequence[int],
          step: float) -> list[int]:
    """Per robot, the optimal actions from ``starts`` (1-based) summed."""
    return [sum(min_actions(world, world.starts[k - 1], fp, step) for k in starts)
            for fp in robots]


def _valid(world: World, robots: Sequence[Footprint], step: float) -> bool:
    try:
        for fp in robots:
            validate(world, fp, step)
    except WorldError:
        return False
    return True


def _along(path: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """The point a fraction ``u`` of the way along polyline ``path`` (K, 2), and the unit
    direction of the path around it (over two steps either side)."""
    lengths = np.hypot(*np.diff(path, axis=0).T)
    at = u * lengths.sum()
    k = min(int(np.searchsorted(np.cumsum(lengths), at)), len(lengths) - 1)
    before = at - (np.cumsum(lengths)[k] - lengths[k])
    point = path[k] + (path[k + 1] - path[k]) * (before / max(lengths[k], 1e-12))
    d = path[min(k + 3, len(path) - 1)] - path[max(k - 2, 0)]
    return point, d / max(np.hypot(*d), 1e-12)


def _crossed(path: np.ndarray, wall: np.ndarray) -> bool:
    return bool(crosses_any_wall(path[:-1], path[1:], wall.reshape(1, 4)).any())


def blocked_route(world: World, seed: int, *, robots: Sequence[Footprint] = ROBOTS,
                  starts: Sequence[int] = AFTER_STARTS, length: tuple[float, float] = (0.6, 1.2),
                  min_detour: int = 8, min_routes: int = 2, gap: float = 0.1,
                  wall_gap: float = 0.0, step: float = RobotConfig.step,
                  name: str | None = None) -> World:
    """``world`` with one more wall, across its learnt route: drawn (from
    ``numpy.random.default_rng(seed)``) across the optimal path of a robot from one of
    ``starts``, at 50-90 % of its length, about square to it (+-20 degrees), ``length``
    m long with the path crossing it off-centre; kept when it crosses the optimal paths of
    at least ``min_routes`` of the starts for every robot, keeps ``gap`` m from the arena's
    sides and ``wall_gap`` m from every other wall (0: it may join them), leaves every
    start a way to the goal for every robot (validate) and lengthens each robot's summed
    optimum from ``starts`` by at least ``min_detour`` actions."""
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    name = name or f"{world.name}-blocked"
    check_name(name)
    rng = np.random.default_rng(seed)
    routes = [[optimal_path(world, world.starts[k - 1], fp, step) for k in starts]
              for fp in robots]
    before = _sums(world, robots, starts, step)
    x0, x1, y0, y1 = world.arena
    for _ in range(CANDIDATES):
        path = routes[rng.integers(len(robots))][rng.integers(len(starts))]
        point, direction = _along(path, rng.uniform(0.5, 0.9))
        angle = math.atan2(direction[1], direction[0]) + math.pi / 2 + rng.uniform(-0.35, 0.35)
        half = 0.5 * rng.uniform(*length)
        shift = rng.uniform(-0.5, 0.5) * half
        normal = np.array([math.cos(angle), math.sin(angle)])
        wall = np.hstack([point + (shift - half) * normal, point + (shift + half) * normal])
        ends = wall.reshape(2, 2)
        if not ((ends[:, 0] > x0 + gap).all() and (ends[:, 0] < x1 - gap).all()
                and (ends[:, 1] > y0 + gap).all() and (ends[:, 1] < y1 - gap).all()):
            continue
        old = np.asarray(world.walls, dtype=float).reshape(-1, 4)
        if wall_gap > 0 and len(old) and segment_distances(wall, old).min() < wall_gap:
            continue
        if any(sum(_crossed(p, wall) for p in paths) < min(min_routes, len(starts))
               for paths in routes):
            continue
        changed = changed_world(world, [wall], [], name)
        if not _valid(changed, robots, step):
            continue
        after = _sums(changed, robots, starts, step)
        if all(b - a >= min_detour for a, b in zip(before, after, strict=True)):
            return changed
    raise WorldError(f"{world.name}: no wall across the route from starts "
                     f"{', '.join(map(str, starts))} leaves a detour after {CANDIDATES} "
                     f"candidates (seed {seed})")


def opened_shortcut(world: World, seed: int, *, robots: Sequence[Footprint] = ROBOTS,
                    starts: Sequence[int] = AFTER_STARTS, min_gain: int = 4,
                    step: float = RobotConfig.step, name: str | None = None) -> World:
    """``world`` without the wall whose removal shortens the smallest, over ``robots``, of
    the summed optima from ``starts`` the most (ties: the first in the order that
    ``numpy.random.default_rng(seed)`` permutes the walls), by at least ``min_gain``."""
    if seed < 0:
        raise WorldError(f"--seed must be >= 0, not {seed}")
    name = name or f"{world.name}-shortcut"
    check_name(name)
    walls = np.asarray(world.walls, dtype=float).reshape(-1, 4)
    before = _sums(world, robots, starts, step)
    best, best_gain = None, min_gain - 1
    for k in np.random.default_rng(seed).permutation(len(walls)):
        changed = changed_world(world, [], [walls[k]], name)
        if not _valid(changed, robots, step):
            continue
        gain = min(a - b for a, b in zip(before, _sums(changed, robots, starts, step),
                                         strict=True))
        if gain > best_gain:
            best, best_gain = changed, gain
    if best is None:
        raise WorldError(f"{world.name}: removing no single wall shortens the way from starts "
                         f"{', '.join(map(str, starts))} by {min_gain} actions or more for "
                         "every robot")
    return best
