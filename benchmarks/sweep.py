"""Sweep throughput: a small sweep with 1 and 2 workers (speedup), and one trial of
the paper's budget split into online and replay seconds.

Usage: python benchmarks/sweep.py [--json] [--trials N] [--budget B]
The last line (with --json) is one JSON object.
"""

from __future__ import annotations

import argparse
import io
import json
import tempfile
import time
from pathlib import Path

from pcnav.config import load_config
from pcnav.experiment.sweep import run_sweep
from pcnav.experiment.trial import Session

TABLE1 = Path(__file__).resolve().parents[1] / "experiments" / "table1.toml"


def time_sweep(overrides: list[str], workers: int) -> float:
    """Wall seconds of a whole sweep (no figures) into a fresh folder."""
    cfg = load_config(TABLE1, overrides)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        run_sweep(cfg, out, source=str(TABLE1), workers=workers, figures=False, progress=False,
                  stdout=io.StringIO())
        return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object last")
    parser.add_argument("--trials", type=int, default=5, help="trials per world and budget")
    parser.add_argument("--budget", type=float, default=16e6, help="budget of the single trial")
    args = parser.parse_args()

    small = [f"protocol.trials={args.trials}", "protocol.budgets=[0, 1000000]"]
    trials = 3 * 2 * args.trials
    one, two = time_sweep(small, 1), time_sweep(small, 2)
    print(f"small sweep ({trials} trials, budgets 0 and 1e6): 1 worker {one:.2f} s, "
          f"2 workers {two:.2f} s, speedup {one / two:.2f}x")

    cfg = load_config(TABLE1)
    session = Session(cfg)
    world = cfg.protocol.worlds[0]
    session.run_trial(world, 1000, 0)  # build the world, cells and compile the kernels
    t0 = time.perf_counter()
    result = session.run_trial(world, int(args.budget), 0)
    wall = time.perf_counter() - t0
    session.close()
    print(f"one trial of {args.budget:.0f} replay events on {result.world}: {wall:.2f} s "
          f"(online {result.online_seconds:.2f} s, replay {result.replay_seconds:.2f} s)")
    if args.json:
        print(json.dumps({
            "small_sweep_trials": trials, "one_worker_s": round(one, 3),
            "two_workers_s": round(two, 3), "speedup": round(one / two, 3),
            "trial_budget": int(args.budget), "trial_s": round(wall, 3),
            "trial_online_s": round(result.online_seconds, 3),
            "trial_replay_s": round(result.replay_seconds, 3)}))


if __name__ == "__main__":
    main()
