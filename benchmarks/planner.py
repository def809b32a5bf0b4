"""Planner: the optimal actions of long detours (issue 25, item 2).

Usage: python benchmarks/planner.py [--json] [--robots point,body]. Three worlds,
planned in the same run with no plan kept (``PCNAV_CACHE=""``, the process's plans
forgotten before each): the baseline M204 (four starts), a serpentine (the paper's
2.2 m x 3.0 m arena, starts and goal; four 1.75 m walls at y = -0.9, -0.3, 0.3, 0.9,
alternately from the east and the west side) and a 9 m x 9 m maze (a perfect maze of
9 x 9 one-metre cells, seed 14, from one corner to the other). For each world and
robot: the minimum actions of every start, the wall time and CPU time of planning
them all, the CPU time's ratio to M204's, and the peak of the memory traced while
planning (numpy's arrays included). Targets: the serpentine <= 10 s, the maze <= 60 s.
The compiled kernels are loaded (and compiled, the first time) before any timing.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tracemalloc

import numpy as np

os.environ["PCNAV_CACHE"] = ""  # plan everything afresh, keep nothing on disk

from pcnav.config import RobotConfig, footprint_of  # noqa: E402
from pcnav.sim import plan_cache  # noqa: E402
from pcnav.sim.planner import min_actions  # noqa: E402
from pcnav.sim.world import World, load_world  # noqa: E402

PAPER = (-1.1, 1.1, -1.5, 1.5)
PAPER_STARTS = ((1.0, -1.4), (-1.0, -1.4), (-1.0, 0.1), (1.0, 0.1))


def serpentine() -> World:
    """Four 1.75 m walls across the paper's arena, alternately from the east and west."""
    walls = [[1.1, y, -0.65, y] if k % 2 == 0 else [-1.1, y, 0.65, y]
             for k, y in enumerate((-0.9, -0.3, 0.3, 0.9))]
    return World("serpentine", PAPER, np.array(walls), np.array(PAPER_STARTS),
                 np.array([0.5, 1.0]), 0.1, 0.01)


def maze(cells: int = 9, seed: int = 14) -> World:
    """A perfect maze (depth-first) of cells x cells one-metre cells, collinear walls
    merged, from the south-west cell's centre to the north-east one's."""
    rng = np.random.default_rng(seed)
    east = np.ones((cells - 1, cells), dtype=bool)  # wall between (i, j) and (i + 1, j)
    north = np.ones((cells, cells - 1), dtype=bool)  # wall between (i, j) and (i, j + 1)
    seen = np.zeros((cells, cells), dtype=bool)
    seen[0, 0] = True
    stack = [(0, 0)]
    while stack:
        i, j = stack[-1]
        free = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < cells and 0 <= j + dj < cells and not seen[i + di, j + dj]]
        if not free:
            stack.pop()
            continue
        a, b = free[rng.integers(len(free))]
        if a != i:
            east[min(a, i), j] = False
        else:
            north[i, min(b, j)] = False
        seen[a, b] = True
        stack.append((a, b))
    x0 = -cells / 2
    walls = []
    for k in range(cells - 1):  # the walls east of column k, north of row k
        c = x0 + k + 1
        for line, vertical in ((east[k], True), (north[:, k], False)):
            runs = np.flatnonzero(np.diff(np.concatenate([[0], line.astype(int), [0]])))
            for a, b in runs.reshape(-1, 2) + x0:
                walls.append([c, a, c, b] if vertical else [a, c, b, c])
    return World(f"maze{cells}", (x0, -x0, x0, -x0), np.array(walls, dtype=float),
                 np.array([[x0 + 0.5, x0 + 0.5]]), np.array([-x0 - 0.5, -x0 - 0.5]), 0.1, 0.01)


def plan(world: World, footprint) -> dict:
    """Minimum actions of every start, wall and CPU seconds, traced peak (MB)."""
    plan_cache._MEMORY.clear()
    tracemalloc.start()
    wall, cpu = time.perf_counter(), time.process_time()
    actions = [min_actions(world, s, footprint) for s in world.starts]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return {"min_actions": actions, "seconds": round(wall, 2), "cpu_seconds": round(cpu, 2),
            "peak_mb": round(peak, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--robots", default="point,body")
    args = parser.parse_args()
    worlds = {"M204": load_world("worlds/M204.toml"), "serpentine": serpentine(), "maze9": maze()}
    plan(worlds["M204"], footprint_of(RobotConfig()))  # load the compiled kernels
    out = {}
    for robot in args.robots.split(","):
        footprint = footprint_of(RobotConfig(shape=robot))
        rows = {name: plan(w, footprint) for name, w in worlds.items()}
        for row in rows.values():
            row["cpu_ratio"] = round(row["cpu_seconds"] / max(rows["M204"]["cpu_seconds"], 1e-3),
                                     1)
        out[robot] = rows
    if args.json:
        print(json.dumps(out))
        return
    for robot, rows in out.items():
        print(f"{robot} robot")
        print(f"  {'world':<11} {'min_actions':<22} {'wall s':>7} {'cpu s':>7} "
              f"{'/ M204':>7} {'peak MB':>8}")
        for name, r in rows.items():
            print(f"  {name:<11} {str(r['min_actions']):<22} {r['seconds']:>7.2f} "
                  f"{r['cpu_seconds']:>7.2f} {r['cpu_ratio']:>7.1f} {r['peak_mb']:>8.1f}")


if __name__ == "__main__":
    main()
