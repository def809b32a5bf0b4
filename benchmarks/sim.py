"""Simulator speed: actions per second (mask + move + pose), kinematic and dynamic, and masks.

Usage: python benchmarks/sim.py [--json]. Random free actions from start 1 of a world of
20 random walls (``generate_world(20, seed=0)``, docs/model.md section 1); targets on one core:
kinematic >= 10,000 actions/s, dynamic >= 200 actions/s.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pcnav.config import RobotConfig
from pcnav.sim.simulator import Simulator
from pcnav.sim.worldgen import generate_world


def actions_per_second(robot: RobotConfig, n: int, world) -> float:
    rng = np.random.default_rng(0)
    with Simulator(world, robot) as sim:
        sim.reset(world.starts[0])
        t0 = time.perf_counter()
        for _ in range(n):
            mask = sim.action_mask()
            free = np.flatnonzero(mask)
            sim.step(int(free[rng.integers(len(free))]))
            sim.pose()
        return n / (time.perf_counter() - t0)


def masks_per_second(robot: RobotConfig, n: int, world) -> float:
    with Simulator(world, robot) as sim:
        sim.reset(world.starts[0])
        t0 = time.perf_counter()
        for _ in range(n):
            sim.action_mask()
        return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    args = parser.parse_args()
    world = generate_world(20, seed=0)
    result = {
        "kinematic_actions_per_s": actions_per_second(RobotConfig(), 20_000, world),
        "kinematic_body_actions_per_s": actions_per_second(RobotConfig(shape="body"), 20_000,
                                                           world),
        "dynamic_actions_per_s": actions_per_second(
            RobotConfig(motion="dynamic", shape="body"), 300, world),
        # The price of the default 30 solver iterations (10 let the wheels slip 10x more).
        "dynamic_10_iterations_actions_per_s": actions_per_second(
            RobotConfig(motion="dynamic", shape="body", solver_iterations=10), 300, world),
        "masks_per_s": masks_per_second(RobotConfig(shape="body"), 20_000, world),
        "point_masks_per_s": masks_per_second(RobotConfig(), 20_000, world),
    }
    for key, value in result.items():
        print(f"{key:36s} {value:12,.0f}")
    if args.json:
        print(json.dumps({k: round(v, 1) for k, v in result.items()}))


if __name__ == "__main__":
    main()
