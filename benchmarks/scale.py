"""Scale: how the online loop, replay and memory grow with the world, at equal density.

Usage: python benchmarks/scale.py [--json] [--scale S] [--walls W] [--actions N]
[--budget B]. Two worlds from ``generate_world`` (seed 0), measured in the same run:
the paper's 2.2 m x 3.0 m arena with 20 walls and 20 x 28 = 560 place cells, and an
arena S times larger in each direction (default 4: 8.8 m x 12 m) with W walls (default
20 S^2 = 320, the same clutter) and (19 S + 1) x (27 S + 1) cells on the same grid
spacing (8,393 for S = 4). For each: the path matrix's construction (once per trial),
the online loop with learning (kinematic point robot, compiled learner step, N
actions; mask + move alone as its ceiling), a replay phase of B events on the path
matrix those actions learned (its tables included; also timed alone), the bytes of
the learner's and path matrix's arrays and of the replay kernel's packed tables
(V and Q aside); the process's peak RSS last. Ratios: small /
large (1 = flat).
CPU time of the process, as the other benchmarks.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np
from online import mask_move_actions_per_second, online_actions_per_second

from pcnav.config import Config, WorldConfig
from pcnav.core.place_cells import PlaceCells
from pcnav.core.replay import replay, replay_tables
from pcnav.core.replay_kernel import packed_tables
from pcnav.core.strategies import new_path_matrix
from pcnav.sim.worldgen import generate_world


def scaled(scale: int, walls: int) -> tuple[Config, object]:
    """The config (place-cell grid on the paper's spacing) and world, ``scale`` times larger."""
    base = WorldConfig()
    world_cfg = WorldConfig(arena=tuple(scale * v for v in base.arena),
                            starts=tuple((scale * x, scale * y) for x, y in base.starts),
                            goal=(scale * base.goal[0], scale * base.goal[1]))
    cfg = Config().replace("place_cells", columns=19 * scale + 1, rows=27 * scale + 1)
    return cfg, generate_world(walls, seed=0, cfg=world_cfg, name=f"scale{scale}")


def measure(cfg: Config, world, actions: int, budget: int) -> dict:
    cells = PlaceCells.for_world(cfg.place_cells, world)
    t0 = time.process_time()
    new_path_matrix(cells, world, cfg)
    path_matrix_seconds = time.process_time() - t0
    online, learned = online_actions_per_second(world, cfg, actions, True, cells)
    learner, path_matrix = learned["learner"], learned["path_matrix"]
    t0 = time.process_time()
    tables = replay_tables(path_matrix, cells, world.goal, cfg.replay.threshold)
    tables_seconds = time.process_time() - t0
    packed = packed_tables(tables, np.ones((len(cells), 8), dtype=bool))
    t0 = time.process_time()
    stats = replay(path_matrix, cells, learner, world.goal, budget, cfg.replay, 1,
                   cfg.robot.step)
    replay_seconds = time.process_time() - t0
    arrays = [learner.V, learner.Q, path_matrix.values, path_matrix.indices,
              path_matrix.indptr, path_matrix.inhibitor, path_matrix.rows, path_matrix._keys]
    return {"place_cells": len(cells), "walls": len(world.walls),
            "path_matrix_candidates": len(path_matrix.values),
            "path_matrix_seconds": path_matrix_seconds,
            "online_actions_per_s": online,
            "mask_move_actions_per_s": mask_move_actions_per_second(world, cfg, actions),
            "replay_events_per_s": stats.events / replay_seconds,
            "replay_tables_seconds": tables_seconds,
            "replay_mean_sequence_length": stats.mean_sequence_length,
            "learner_and_path_matrix_mb": sum(a.nbytes for a in arrays) / 2**20,
            "replay_kernel_tables_mb": sum(a.nbytes for a in packed[:-1]) / 2**20}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    parser.add_argument("--scale", type=int, default=4, help="arena side, times the paper's")
    parser.add_argument("--walls", type=int, default=None, help="walls (default 20 scale^2)")
    parser.add_argument("--actions", type=int, default=20_000, help="online actions")
    parser.add_argument("--budget", type=int, default=16_000_000, help="replay events")
    args = parser.parse_args()
    walls = 20 * args.scale ** 2 if args.walls is None else args.walls
    small_cfg, small_world = scaled(1, 20)
    large_cfg, large_world = scaled(args.scale, walls)
    small = measure(small_cfg, small_world, args.actions, args.budget)
    large = measure(large_cfg, large_world, args.actions, args.budget)
    result = {f"small_{k}": v for k, v in small.items()}
    result.update({f"large_{k}": v for k, v in large.items()})
    for key in ("online_actions_per_s", "mask_move_actions_per_s", "replay_events_per_s"):
        result[f"{key.removesuffix('_per_s')}_ratio"] = small[key] / large[key]
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    for key, value in result.items():
        print(f"{key:44s} {value:14,.2f}")
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in result.items()}))


if __name__ == "__main__":
    main()
