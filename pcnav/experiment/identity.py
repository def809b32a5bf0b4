"""A results folder's identity: what every trial stored in it shares (the config, minus
the keys that only grow a sweep; each world's layout and place cells), as hashes and
the first difference between two configs."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

GROWABLE_KEYS = (("protocol", "worlds"), ("protocol", "budgets"), ("protocol", "trials"))
"""Config keys that may differ between runs into one folder: they only add or drop trials."""


def sweep_identity(config: dict[str, Any]) -> dict[str, Any]:
    """The part of a config (``Config.to_dict()``) that every trial of one folder shares.

    Everything that can change a trial's result counts (learning, replay, robot,
    place cells, world recipe, protocol.seed, protocol.max_actions). The world list,
    the budget list and the trial count do not: changing them extends (or narrows) the
    sweep, and trials already stored are reused.
    """
    identity = json.loads(json.dumps(config))
    for section, key in GROWABLE_KEYS:
        identity.get(section, {}).pop(key, None)
    return identity


def world_fingerprint(world: Any) -> str:
    """A hash of what makes a world's layout (walls, starts, goal, arena), not its path."""
    layout = {
        "arena": [float(v) for v in world.arena],
        "walls": np.round(np.asarray(world.walls, dtype=float).reshape(-1, 4), 9).tolist(),
        "starts": np.round(np.asarray(world.starts, dtype=float), 9).tolist(),
        "goal": np.round(np.asarray(world.goal, dtype=float), 9).tolist(),
        "goal_radius": float(world.goal_radius),
        "wall_thickness": float(world.wall_thickness),
        "place_cells": Path(world.place_cells).name if world.place_cells else None,
    }
    mapped = getattr(world, "mapped", None)
    if mapped is not None and not np.all(mapped):  # (absent before unmapped walls existed)
        layout["unmapped"] = np.flatnonzero(~np.asarray(mapped)).tolist()
    return hashlib.sha256(json.dumps(layout, sort_keys=True).encode()).hexdigest()[:16]


def layout_fingerprint(cells: Any) -> str:
    """A hash of a place-cell layout's contents (centres and radii, m)."""
    digest = hashlib.sha256()
    for array in (cells.centres, cells.radii):
        digest.update(np.ascontiguousarray(np.asarray(array, dtype=np.float64)).tobytes())
    return digest.hexdigest()[:16]


def first_difference(a: Any, b: Any, defaults: Any, where: str = "") -> str | None:
    """The dotted key of the first difference between a stored identity ``a`` and this
    one, ``b``, with both values. A key ``a`` lacks (results stored before pcnav had it)
    matches when ``b`` holds its default: a new key's default is the behaviour before it."""
    if isinstance(a, dict) and isinstance(b, dict):
        defaults = defaults if isinstance(defaults, dict) else {}
        for key in sorted(set(a) | set(b)):
            sub = f"{where}.{key}" if where else key
            if key not in a and key in b and key in defaults and b[key] == defaults[key]:
                continue
            if key not in a or key not in b:
                return f"{sub} missing on one side"
            diff = first_difference(a[key], b[key], defaults.get(key), sub)
            if diff:
                return diff
        return None
    return None if a == b else f"{where} is {json.dumps(a)} there, {json.dumps(b)} here"
