"""Replay events per second for every replay strategy, on the same episode.

A naive first episode (the momentum policy, online TD and path-matrix learning,
0.08 m steps, valid moves of the point robot) walks from start 2 to the goal in a
cluttered 2.2 m x 3.0 m arena with 20 random 0.25 m walls, filling at once the
paper's path matrix, a Johnson-Redish path matrix and an experience buffer. Each
strategy (and the paper's with ``replay.follow_policy``) then replays from a copy of
the learner after a warm-up call (numba compilation excluded); the best of --repeats
runs is kept. Ratios are against 'path-matrix' in the same run, so the comparison
holds at equal compute as well as at equal events.

    .venv/bin/python benchmarks/replay_strategies.py [--json] [--budget B]

With --json the last line is one JSON object: per strategy events, seconds,
events_per_s and ratio (events/s over path-matrix's).
"""

from __future__ import annotations

import argparse
import copy
import json
import time

import numpy as np
from replay import cluttered_walls

from pcnav.config import STRATEGIES, Config, footprint_of
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.experience import ExperienceBuffer
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.strategies import run_replay
from pcnav.geometry import HEADINGS, action_mask, free_distances


def first_episode(cfg: Config, seed: int, max_steps: int):
    """Cells, the learner, both path matrices and the buffer after one naive episode."""
    rng = np.random.default_rng(seed)
    walls = cluttered_walls(rng, cfg.world.arena, 20, cfg.world.wall_length)
    cells = PlaceCells.uniform(cfg.place_cells, cfg.world.arena)
    matrices = {"paper": PathMatrix(cells, walls, cfg.robot.step),
                "johnson-redish": PathMatrix(cells, walls, cfg.robot.step,
                                             rule="johnson-redish", inhibitor=False)}
    buffer = ExperienceBuffer(cfg.replay.buffer_size)
    learner = ActorCritic(len(cells), cfg.learning)
    footprint, goal = footprint_of(cfg.robot), np.array(cfg.world.goal)
    xy = np.array(cfg.world.starts[1], dtype=float)
    idx, raw, p = cells.activations(xy)
    previous, steps, reached = None, 0, False
    while steps < max_steps and not reached:
        mask = action_mask(free_distances(xy, walls, footprint, 1.0), cfg.robot.step,
                           footprint.clearance)
        action = learner.act(rng, idx, p, mask, previous)
        xy = xy + cfg.robot.step * np.array([np.cos(HEADINGS[action]), np.sin(HEADINGS[action])])
        reached = bool(np.hypot(*(xy - goal)) < cfg.world.goal_radius)
        n_idx, n_raw, n_p = cells.activations(xy)
        learner.update(idx, p, action, float(reached), n_idx, n_p, reached, mask=mask)
        for matrix in matrices.values():
            matrix.update(idx, raw, n_idx, n_raw)
        buffer.append(idx, p, action, float(reached), n_idx, n_p, reached)
        idx, raw, p, previous, steps = n_idx, n_raw, n_p, action, steps + 1
    return cells, learner, matrices, buffer, steps, reached


FOLLOW = "path-matrix, follow_policy"
"""The paper's replay with draws that follow the actor (replay.follow_policy)."""


def timed(strategy: str, cfg: Config, cells, learner, matrices, buffer, budget: int):
    if strategy == FOLLOW:
        replay_cfg = cfg.replace("replay", follow_policy=True).replay
    else:
        replay_cfg = cfg.replace("replay", strategy=strategy).replay
    matrix = matrices["johnson-redish" if strategy == "johnson-redish" else "paper"]
    ac = copy.deepcopy(learner)
    start = time.perf_counter()
    stats = run_replay(replay_cfg, matrix, buffer, cells, ac, np.array(cfg.world.goal), budget,
                       seed=1, step=cfg.robot.step)
    return stats, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object last")
    parser.add_argument("--budget", type=float, default=4e6, help="replay events per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per strategy (best kept)")
    parser.add_argument("--max-steps", type=int, default=20_000, help="cap of the episode")
    args = parser.parse_args()

    cfg = Config()
    cells, learner, matrices, buffer, steps, reached = first_episode(cfg, 0, args.max_steps)
    print(f"first episode: {steps} steps ({'reached the goal' if reached else 'capped'}); "
          f"{int((matrices['paper'].values > cfg.replay.threshold).sum())} replayable "
          f"connections; {len(buffer)} transitions in the buffer")
    results = {}
    for strategy in (*STRATEGIES, FOLLOW):
        timed(strategy, cfg, cells, learner, matrices, buffer, 1000)  # warm-up / compile
        stats, seconds = min((timed(strategy, cfg, cells, learner, matrices, buffer,
                                    int(args.budget)) for _ in range(args.repeats)),
                             key=lambda r: r[1])
        results[strategy] = {"events": stats.events, "seconds": seconds,
                             "events_per_s": stats.events / seconds if stats.events else 0.0,
                             "converged": stats.converged}
    base = results["path-matrix"]["events_per_s"]
    print(f"{'strategy':<28}{'events':>12}{'seconds':>10}{'events/s':>14}{'ratio':>8}")
    for strategy, r in results.items():
        r["ratio"] = r["events_per_s"] / base
        note = " (converged: queue empty)" if r["converged"] else ""
        print(f"{strategy:<28}{r['events']:>12,}{r['seconds']:>10.3f}{r['events_per_s']:>14,.0f}"
              f"{r['ratio']:>8.2f}{note}")
    if args.json:
        print(json.dumps({"budget": int(args.budget), "episode_steps": steps,
                          "strategies": results}))


if __name__ == "__main__":
    main()
