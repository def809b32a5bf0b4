"""Optimal paths planned once per world and robot (pcnav.sim.planner).

A plan is keyed by a hash of what decides it: the arena, the walls, their thickness,
the goal and its radius, the start, the robot's footprint, its step, the planner's
heuristic and version. Every plan is kept for the process; one whose search expanded
more than ``CACHE_NODES`` lattice nodes (a second or more) is also written to the
user's cache folder (``$PCNAV_CACHE``, else ``$XDG_CACHE_HOME/pcnav/plans``, else
``~/.cache/pcnav/plans``; ``PCNAV_CACHE=""`` keeps none on disk), one small JSON file
per plan, so a long detour is planned once per machine, never next to the world file
or in the repository.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

import numpy as np

CACHE_NODES = 50_000
"""Plans whose search expanded more lattice nodes than this are kept on disk (counted,
not timed: the same plans on any machine, the first one's compilation aside)."""

PLANNER_VERSION = 2
"""Raised whenever the planner may find other paths: older plans are then not read."""

_MEMORY: dict[str, np.ndarray] = {}


def cache_folder() -> Path | None:
    """The folder of the plans kept on disk, None when ``PCNAV_CACHE`` is empty."""
    chosen = os.environ.get("PCNAV_CACHE")
    if chosen is not None:
        return Path(chosen) if chosen else None
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "pcnav" / "plans"


def plan_key(world, start, footprint, step: float, heuristic: str) -> str:
    """Hex digest naming the plan from ``start`` (m) in ``world`` for this footprint,
    step (m) and planner heuristic."""
    content = {"planner": PLANNER_VERSION, "arena": list(map(float, world.arena)),
               "walls": np.asarray(world.walls, dtype=float).reshape(-1, 4).tolist(),
               "wall_thickness": float(world.wall_thickness),
               "goal": np.asarray(world.goal, dtype=float).tolist(),
               "goal_radius": float(world.goal_radius),
               "start": np.asarray(start, dtype=float).reshape(2).tolist(),
               "footprint": [float(footprint.radius), float(footprint.clearance),
                             int(footprint.rays)], "step": float(step),
               "heuristic": heuristic}
    return hashlib.sha256(json.dumps(content).encode()).hexdigest()


def recall(key: str) -> np.ndarray | None:
    """The (M + 1, 2) path planned under ``key``, or None if none is kept."""
    if key in _MEMORY:
        return _MEMORY[key].copy()
    folder = cache_folder()
    if folder is None:
        return None
    try:
        text = (folder / f"{key}.json").read_text(encoding="utf-8")
        path = np.array(json.loads(text)["path"], dtype=float).reshape(-1, 2)
    except (OSError, ValueError, KeyError, TypeError):
        return None  # none kept, or unreadable: plan again
    _MEMORY[key] = path
    return path.copy()


def remember(key: str, path: np.ndarray, expanded: int) -> None:
    """Keep ``path`` under ``key``: for the process, and on disk if its search expanded
    more than CACHE_NODES nodes (a folder that cannot be written keeps nothing)."""
    _MEMORY[key] = np.array(path, dtype=float)
    folder = cache_folder()
    if folder is None or expanded <= CACHE_NODES:
        return
    tmp = folder / f".{key}.{os.getpid()}.tmp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps({"path": _MEMORY[key].tolist()}), encoding="utf-8")
        os.replace(tmp, folder / f"{key}.json")
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
