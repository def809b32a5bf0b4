"""Online speed: actions per second of the full online loop with learning, kinematic point robot.

Usage: python benchmarks/online.py [--json] [--actions N] [--repeats R]. Episodes of
``run_episode`` (mask, action choice, move, activations, TD and path-matrix updates)
from the starts of a world of 20 random walls (``generate_world(20, seed=0)``), one
learner carried over, until N actions; the goal ends an episode. Three figures in the
same run, each the best of R: ``online_actions_per_s`` (the compiled learner step,
target >= 20,000), ``reference_online_actions_per_s`` (the numpy step, the baseline)
and ``mask_move_actions_per_s`` (mask + move + pose with no learning: the ceiling);
``line_of_sight_online_actions_per_s`` is the compiled step with line-of-sight fields
(``place_cells.fields``), and ``line_of_sight_cost`` the disc step's rate over it;
``footprint_cost`` is the body robot's (kinematic) line-of-sight step's rate over its
footprint-fields step's, whose walls include the gaps too narrow for the body.
Time is the process's CPU time, as in benchmarks/sim.py.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pcnav.config import Config
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.place_cells import PlaceCells
from pcnav.core.strategies import new_path_matrix
from pcnav.experiment.trial import run_episode
from pcnav.sim.simulator import Simulator
from pcnav.sim.worldgen import generate_world


def online_actions_per_second(world, cfg: Config, n: int, compiled: bool,
                              cells: PlaceCells | None = None) -> tuple[float, dict]:
    """Actions/s of n online actions with learning, and what they learned (for replay)."""
    cells = cells or PlaceCells.for_world(cfg.place_cells, world, cfg.robot)
    learner = ActorCritic(len(cells), cfg.learning)
    path_matrix = new_path_matrix(cells, world, cfg)
    rng = np.random.default_rng(0)
    with Simulator(world, cfg.robot) as sim:
        run_episode(sim, cells, ActorCritic(len(cells), cfg.learning), new_path_matrix(
            cells, world, cfg), world, world.starts[0], 10, rng, compiled=compiled)  # warm-up
        actions, episode = 0, 0
        t0 = time.process_time()
        while actions < n:
            start = world.starts[episode % len(world.starts)]
            actions += run_episode(sim, cells, learner, path_matrix, world, start,
                                   n - actions, rng, compiled=compiled)["actions"]
            episode += 1
        seconds = time.process_time() - t0
    return n / seconds, {"cells": cells, "learner": learner, "path_matrix": path_matrix}


def mask_move_actions_per_second(world, cfg: Config, n: int) -> float:
    """Actions/s of n random free actions: mask, move, pose and goal test, no learning."""
    rng = np.random.default_rng(0)
    with Simulator(world, cfg.robot) as sim:
        sim.reset(world.starts[0])
        t0 = time.process_time()
        for _ in range(n):
            free = np.flatnonzero(sim.action_mask())
            sim.step(int(free[rng.integers(len(free))]))
            sim.pose()
            world.at_goal(sim.true_pose()[:2])
        return n / (time.process_time() - t0)


def online_figures(world, cfg: Config, actions: int, repeats: int) -> dict:
    """The three figures (best of ``repeats``, interleaved) and their ratios."""
    rates = {"online": [], "reference_online": [], "mask_move": [], "line_of_sight_online": [],
             "body_line_of_sight_online": [], "body_footprint_online": []}
    sight = cfg.replace("place_cells", fields="line_of_sight")
    body = sight.replace("robot", shape="body")
    for _ in range(repeats):
        rates["online"].append(online_actions_per_second(world, cfg, actions, True)[0])
        rates["line_of_sight_online"].append(
            online_actions_per_second(world, sight, actions, True)[0])
        rates["body_line_of_sight_online"].append(
            online_actions_per_second(world, body, actions, True)[0])
        rates["body_footprint_online"].append(online_actions_per_second(
            world, body.replace("place_cells", fields="footprint"), actions, True)[0])
        rates["reference_online"].append(
            online_actions_per_second(world, cfg, actions, False)[0])
        rates["mask_move"].append(mask_move_actions_per_second(world, cfg, actions))
    best = {f"{name}_actions_per_s": max(r) for name, r in rates.items()}
    best["speedup_vs_reference"] = (best["online_actions_per_s"]
                                    / best["reference_online_actions_per_s"])
    best["fraction_of_mask_move"] = (best["online_actions_per_s"]
                                     / best["mask_move_actions_per_s"])
    best["line_of_sight_cost"] = (best["online_actions_per_s"]
                                  / best["line_of_sight_online_actions_per_s"])
    best["footprint_cost"] = (best["body_line_of_sight_online_actions_per_s"]
                              / best["body_footprint_online_actions_per_s"])
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    parser.add_argument("--actions", type=int, default=20_000, help="actions per figure")
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure (best kept)")
    args = parser.parse_args()
    cfg = Config()  # the kinematic point robot, the paper's learning
    result = online_figures(generate_world(20, seed=0), cfg, args.actions, args.repeats)
    for key, value in result.items():
        print(f"{key:40s} {value:12,.2f}")
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in result.items()}))


if __name__ == "__main__":
    main()
