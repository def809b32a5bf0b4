"""Check the planner against the optima it found before the geodesic heuristic (issue 25).

Usage: python tools/check_optima.py. For every shipped world (worlds/*.toml,
worlds/*/*.toml) and robot (the point robot, the body, the body with side_margin 0),
plans every start afresh (no plan kept, ``PCNAV_CACHE=""``), checks that each path is
made of free lattice moves (the simulator's mask at each node; a merged node lies
within 1 mm of the move's end) ending in the goal region, and compares its length with
tools/shipped_optima.json, the pure-Python A*'s optima (octile heuristic, pcnav
before issue 25). Prints one line per world and robot, then the counts; exits 1 if any
start now takes more actions, or a path is invalid.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

os.environ["PCNAV_CACHE"] = ""

from pcnav.config import RobotConfig, WorldConfig, footprint_of  # noqa: E402
from pcnav.geometry import HEADINGS, action_mask, free_distances  # noqa: E402
from pcnav.sim.planner import optimal_path  # noqa: E402
from pcnav.sim.world import _from_toml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"point": footprint_of(RobotConfig(shape="point")),
          "body": footprint_of(RobotConfig(shape="body")),
          "body_sm0": footprint_of(RobotConfig(shape="body", side_margin=0.0))}
UNIT = 0.08 * np.stack([np.cos(HEADINGS), np.sin(HEADINGS)], axis=1)


def valid(world, path: np.ndarray, footprint) -> bool:
    """Every move a free lattice move from its node, the last node alone in the goal."""
    for p, q in zip(path[:-1], path[1:], strict=True):
        j = int(np.argmin(np.linalg.norm(UNIT - (q - p), axis=1)))
        free = free_distances(p, world.edges(), footprint, 2.0)
        if np.abs(UNIT[j] - (q - p)).max() > 1.5e-3 or not action_mask(
                free, 0.08, footprint.clearance)[j]:
            return False
    return world.at_goal(path[-1]) and not any(world.at_goal(p) for p in path[:-1])


def main() -> int:
    recorded = json.loads((ROOT / "tools/shipped_optima.json").read_text())
    files = sorted({*ROOT.glob("worlds/*.toml"), *ROOT.glob("worlds/*/*.toml")})
    counts = {"same": 0, "shorter": 0, "longer": 0, "invalid": 0, "unrecorded": 0}
    for file in files:
        world = _from_toml(file, WorldConfig())
        for robot, footprint in ROBOTS.items():
            key = f"{file.relative_to(ROOT).as_posix()}|{robot}"
            paths = [optimal_path(world, s, footprint, 0.08) for s in world.starts]
            now = [len(p) - 1 for p in paths]
            before = recorded.get(key)
            counts["invalid"] += sum(not valid(world, p, footprint) for p in paths)
            if before is None:
                counts["unrecorded"] += 1
            else:
                for a, b in zip(now, before, strict=True):
                    counts["same" if a == b else "shorter" if a < b else "longer"] += 1
            print(f"{key:<48} before {before} now {now}", flush=True)
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    return 1 if counts["longer"] or counts["invalid"] else 0


if __name__ == "__main__":
    sys.exit(main())
