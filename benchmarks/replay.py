"""Replay speed: the numba kernel against the plain-Python reference of the same events.

The path matrix comes from a random-walk episode (0.08 m steps, only valid moves
for the point robot, the exploration-momentum policy with zero weights) in a
cluttered 2.2 m x 3.0 m arena with 20 random 0.25 m walls. The kernel runs the
paper's budget (16e6 events) after a warm-up call (numba compilation excluded);
the reference runs a smaller budget of the same event stream. Times are CPU time of
the process, as the other benchmarks (the kernel runs on one core).

    .venv/bin/python benchmarks/replay.py [--json]

With --json the last line is one JSON object with events_per_s,
reference_events_per_s, speedup and seconds_per_16e6 (plus details).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pcnav.config import Config, footprint_of
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.replay import replay, replay_reference
from pcnav.geometry import HEADINGS, action_mask, free_distances


def cluttered_walls(rng: np.random.Generator, arena, n_walls: int, length: float) -> np.ndarray:
    """(4 + n, 4) the boundary and n walls with uniform random centres and orientations."""
    x0, x1, y0, y1 = arena
    boundary = [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]
    centres = rng.uniform([x0, y0], [x1, y1], (n_walls, 2))
    theta = rng.uniform(0, np.pi, n_walls)
    half = 0.5 * length * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return np.vstack([boundary, np.hstack([centres - half, centres + half])])


def random_walk_path_matrix(cfg: Config, steps: int, seed: int):
    """Place cells, a path matrix built online along a random walk, and the walls."""
    rng = np.random.default_rng(seed)
    walls = cluttered_walls(rng, cfg.world.arena, 20, cfg.world.wall_length)
    cells = PlaceCells.uniform(cfg.place_cells, cfg.world.arena)
    matrix = PathMatrix(cells, walls, max_step=cfg.robot.step)
    walker = ActorCritic(len(cells), cfg.learning)
    footprint = footprint_of(cfg.robot)
    xy = np.array(cfg.world.starts[1], dtype=float)
    state, previous = cells.activations(xy), None
    for _ in range(steps):
        free = free_distances(xy, walls, footprint, 1.0)
        mask = action_mask(free, cfg.robot.step, footprint.clearance)
        action = walker.act(rng, state[0], state[2], mask, previous)
        xy = xy + cfg.robot.step * np.array([np.cos(HEADINGS[action]), np.sin(HEADINGS[action])])
        after = cells.activations(xy)
        matrix.update(state[0], state[1], after[0], after[1])
        state, previous = after, action
    return cells, matrix


def timed(fn, cells, matrix, cfg: Config, budget: int, learning=None):
    ac = ActorCritic(len(cells), learning or cfg.learning)
    start = time.process_time()
    stats = fn(matrix, cells, ac, np.array(cfg.world.goal), budget, cfg.replay, 1)
    return stats, time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object last")
    parser.add_argument("--budget", type=int, default=16_000_000, help="kernel events")
    parser.add_argument("--reference-budget", type=int, default=200_000,
                        help="plain-Python reference events")
    parser.add_argument("--steps", type=int, default=4000, help="random-walk steps")
    parser.add_argument("--repeats", type=int, default=3, help="kernel runs (best is kept)")
    args = parser.parse_args()

    cfg = Config()
    cells, matrix = random_walk_path_matrix(cfg, args.steps, seed=0)
    strong = int((matrix.values > cfg.replay.threshold).sum())
    timed(replay, cells, matrix, cfg, 1000)  # warm-up: compile (or load the numba cache)
    kernel = min((timed(replay, cells, matrix, cfg, args.budget)
                  for _ in range(args.repeats)), key=lambda r: r[1])
    reference = timed(replay_reference, cells, matrix, cfg, args.reference_budget)
    pg_learning = cfg.replace("learning", actor_rule="policy-gradient").learning
    gradient = timed(replay, cells, matrix, cfg, args.budget, pg_learning)

    rate = {name: stats.events / seconds for name, (stats, seconds) in
            (("kernel", kernel), ("reference", reference), ("gradient", gradient))}
    result = {
        "events_per_s": rate["kernel"],
        "reference_events_per_s": rate["reference"],
        "speedup": rate["kernel"] / rate["reference"],
        "seconds_per_16e6": 16e6 / rate["kernel"],
        "policy_gradient_events_per_s": rate["gradient"],
        "walk_steps": args.steps,
        "replayable_connections": strong,
        "mean_sequence_length": kernel[0].mean_sequence_length,
        "ends": kernel[0].ends,
    }
    print(f"path matrix: {args.steps}-step random walk, 20 walls, "
          f"{strong} connections above T = {cfg.replay.threshold}")
    print(f"{'implementation':<28}{'events':>12}{'seconds':>10}{'events/s':>14}")
    for label, (stats, seconds) in (("numba kernel (td)", kernel),
                                    ("plain-Python reference", reference),
                                    ("numba kernel (policy-grad.)", gradient)):
        print(f"{label:<28}{stats.events:>12,}{seconds:>10.3f}{stats.events / seconds:>14,.0f}")
    print(f"speedup {result['speedup']:.0f}x; 16e6 events in {result['seconds_per_16e6']:.3f} s "
          f"(targets: <= 1 s and >= 200x); mean sequence {result['mean_sequence_length']:.1f} "
          f"events; ends {kernel[0].ends}")
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
