"""Simulator speed: actions per second (mask + move + pose), kinematic and dynamic, and masks.

Usage: python benchmarks/sim.py [--json]. Random free actions in a world of 20 random
walls; targets on one core: kinematic >= 10,000 actions/s, dynamic >= 200 actions/s.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_scene import cluttered_world, free_positions  # noqa: E402

from pcnav.config import RobotConfig  # noqa: E402
from pcnav.sim.simulator import Simulator  # noqa: E402


def actions_per_second(robot: RobotConfig, n: int, world) -> float:
    rng = np.random.default_rng(0)
    with Simulator(world, robot) as sim:
        start = free_positions(world, 1, 0.1, seed=0)[0]
        sim.reset(start)
        t0 = time.perf_counter()
        for _ in range(n):
            mask = sim.action_mask()
            free = np.flatnonzero(mask)
            sim.step(int(free[rng.integers(len(free))]))
            sim.pose()
        return n / (time.perf_counter() - t0)


def masks_per_second(robot: RobotConfig, n: int, world) -> float:
    with Simulator(world, robot) as sim:
        sim.reset(free_positions(world, 1, 0.1, seed=0)[0])
        t0 = time.perf_counter()
        for _ in range(n):
            sim.action_mask()
        return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    args = parser.parse_args()
    world = cluttered_world(20, seed=0)
    result = {
        "kinematic_actions_per_s": actions_per_second(RobotConfig(), 20_000, world),
        "kinematic_body_actions_per_s": actions_per_second(RobotConfig(shape="body"), 20_000,
                                                           world),
        "dynamic_actions_per_s": actions_per_second(
            RobotConfig(motion="dynamic", shape="body"), 300, world),
        "masks_per_s": masks_per_second(RobotConfig(shape="body"), 20_000, world),
        "point_masks_per_s": masks_per_second(RobotConfig(), 20_000, world),
    }
    for key, value in result.items():
        print(f"{key:30s} {value:12,.0f}")
    if args.json:
        print(json.dumps({k: round(v, 1) for k, v in result.items()}))


if __name__ == "__main__":
    main()
