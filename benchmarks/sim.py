"""Simulator speed: actions per second (mask + move + pose), kinematic and dynamic, and masks.

Usage: python benchmarks/sim.py [--json] [--levers]. Random free actions from start 1 of a
world of 20 random walls (``generate_world(20, seed=0)``, docs/model.md section 1); targets on
one core: kinematic >= 10,000 actions/s, dynamic >= 600 actions/s. The kinematic point
robot is the baseline of the same run. Time is the process's CPU time, what one core
spends whatever else the machine runs (on an idle machine, the wall time).

Each dynamic figure comes with the odometry's drift (mm) after its 1,000 actions: a
faster robot that loses its odometry is not faster. ``dynamic_localized`` is the dynamic
robot with localization = 'scan_match' (a 180-beam scan and a match per action), at the
same settings, and ``localized_ratio`` its actions/s over the plain dynamic robot's
(target >= 0.6): the median of three pairs of 500 actions, each pair run back to back.
``dynamic_previous_physics`` runs the dynamic robot with the physics settings pcnav had
before (240 Hz, Bullet's sequential-impulse solver at 30 iterations, Bullet's contact
breaking threshold, turns at 8 rad/s and 60 rad/s^2); ``--levers`` also runs it with
each of today's settings undone on its own, to show what each one buys.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pcnav.config import RobotConfig
from pcnav.sim.simulator import Simulator
from pcnav.sim.worldgen import generate_world

LEVERS = {
    "240_hz": {"time_step": 1 / 240, "solver_iterations": 30},
    "sequential_impulse": {"constraint_solver": "sequential-impulse"},
    "contact_breaking_0.02": {"contact_breaking_threshold": 0.02},
    "slow_turns": {"max_turn_rate": 8.0, "max_turn_acceleration": 60.0},
}
"""Today's dynamic settings, each with the value it had before (RobotConfig overrides)."""

PREVIOUS_PHYSICS = {k: v for lever in LEVERS.values() for k, v in lever.items()}


def dynamic(**overrides) -> RobotConfig:
    return RobotConfig(motion="dynamic", shape="body", **overrides)


def actions_per_second(robot: RobotConfig, n: int, world) -> float:
    return run_actions(robot, n, world)[0]


def run_actions(robot: RobotConfig, n: int, world) -> tuple[float, float]:
    """Actions per second of n random free actions, and the odometry's drift then (mm)."""
    rng = np.random.default_rng(0)
    with Simulator(world, robot) as sim:
        sim.reset(world.starts[0], scan_rng=np.random.default_rng(1))
        t0 = time.process_time()
        for _ in range(n):
            mask = sim.action_mask()
            free = np.flatnonzero(mask)
            sim.step(int(free[rng.integers(len(free))]))
            sim.pose()
        rate = n / (time.process_time() - t0)
        return rate, 1000.0 * float(np.hypot(*(sim.true_pose() - sim.pose())[:2]))


def masks_per_second(robot: RobotConfig, n: int, world) -> float:
    with Simulator(world, robot) as sim:
        sim.reset(world.starts[0])
        t0 = time.process_time()
        for _ in range(n):
            sim.action_mask()
        return n / (time.process_time() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    parser.add_argument("--levers", action="store_true",
                        help="also the dynamic robot with each setting undone on its own")
    args = parser.parse_args()
    world = generate_world(20, seed=0)
    result = {
        "kinematic_actions_per_s": actions_per_second(RobotConfig(), 20_000, world),
        "kinematic_body_actions_per_s": actions_per_second(RobotConfig(shape="body"), 20_000,
                                                           world),
    }
    for name, robot in [("dynamic", dynamic()),
                        ("dynamic_previous_physics", dynamic(**PREVIOUS_PHYSICS))]:
        rate, drift = run_actions(robot, 1000, world)
        result[f"{name}_actions_per_s"] = rate
        result[f"{name}_drift_mm"] = drift  # odometry vs true position after the 1,000
    # Localized against plain, alternating, three times: the median ratio of the pairs.
    pairs = [(run_actions(dynamic(localization="scan_match"), 500, world),
              run_actions(dynamic(), 500, world)) for _ in range(3)]
    ratios = sorted(localized[0] / plain[0] for localized, plain in pairs)
    result["dynamic_localized_actions_per_s"] = float(np.median([p[0][0] for p in pairs]))
    result["dynamic_localized_drift_mm"] = float(np.median([p[0][1] for p in pairs]))
    result["localized_ratio"] = ratios[1]
    if args.levers:
        for name, overrides in LEVERS.items():
            result[f"dynamic_without_{name}_actions_per_s"] = actions_per_second(
                dynamic(**overrides), 300, world)
    result["masks_per_s"] = masks_per_second(RobotConfig(shape="body"), 20_000, world)
    result["point_masks_per_s"] = masks_per_second(RobotConfig(), 20_000, world)
    for key, value in result.items():
        print(f"{key:48s} {value:12,.2f}" if key.endswith("ratio") else
              f"{key:48s} {value:12,.0f}")
    if args.json:
        print(json.dumps({k: round(v, 3 if k.endswith("ratio") else 1)
                          for k, v in result.items()}))


if __name__ == "__main__":
    main()
