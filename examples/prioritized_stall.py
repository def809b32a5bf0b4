"""Why prioritised sweeping stops improving with budget (docs/studies/budget-curve.md).

Runs episode 1 of a few M204 trials of the budget curve, then prioritised-sweeping
phases of growing budgets from the same learner, and prints which place cells the
replay updated and how large the actor weights grew. Runs from any folder:

    .venv/bin/python examples/prioritized_stall.py
"""

import copy

import numpy as np

from pcnav.config import load_config, world_file
from pcnav.core.prioritized import prioritized_sweeping
from pcnav.core.replay import replay_tables
from pcnav.experiment.trial import Session, TrialRun

cfg = load_config("budget_curve").replace(
    "replay", strategy="prioritized", strategies=[])
session = Session(cfg)
world_path = str(world_file("M204").resolve())
for trial in range(3):
    run = TrialRun(session, world_path, budget=1_000_000, trial=trial)
    run.episode(0)
    tables = replay_tables(run.path_matrix, run.cells, run.world.goal, cfg.replay.threshold)
    to_goal = np.linalg.norm(run.cells.centres - run.world.goal, axis=1)  # (N,) m
    for budget in (10**3, 10**4, 10**5, 10**6):
        learner = copy.deepcopy(run.learner)
        prioritized_sweeping(tables, learner, budget, cfg.replay.priority_threshold)
        updated = np.flatnonzero((learner.Q != run.learner.Q).any(axis=1))
        print(f"trial {trial}, {budget:>9,} events: {len(updated)} cells updated "
              f"(median {np.median(to_goal[updated]):.2f} m from the goal), "
              f"max |Q| {np.abs(learner.Q).max():,.0f}")
