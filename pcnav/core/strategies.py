"""Replay strategies (config ``[replay] strategy``): one entry point for a trial.

Every strategy spends the same budget: B counts replay events, each one state-action
pair and one TD(0) learning update with the online rule.

- ``path-matrix``: the paper's replay (docs/model.md section 5), :func:`replay`.
- ``none``: no replay event, whatever the budget.
- ``max-connection``: the same sequences, but from cell i always to its strongest
  connection j (argmax c_ij > T; the authors' 2020 deterministic replay).
- ``johnson-redish``: the paper's replay on a path matrix learned with the original
  rule (activation at t+1, no obstacle inhibitor); see :func:`new_path_matrix`.
- ``experience``: the online transitions drawn uniformly from a buffer
  (:mod:`pcnav.core.experience`).
- ``prioritized``: prioritised sweeping over the path matrix's pairs
  (:mod:`pcnav.core.prioritized`).
- ``reverse``: the paper's draws run backward, from cell j to a predecessor i with
  probability exp(c_ij) / sum_k exp(c_kj), learning i -> j (:mod:`pcnav.core.replay`).

Each is declared, with what it needs, in :mod:`pcnav.config.strategies`, and run here
(:data:`RUNS`).

Remedies for robots stuck after replay (see pcnav.studies.stuck): ``[replay] transition =
'one-step'`` makes every path-matrix-based strategy learn from transitions one robot
step long (s' one step from p_i along the action); ``[replay] actor_bound = b > 0``
keeps every actor weight a replay event changes within [-b, b], by clipping it or (path
matrix replay, ``bound_rule = 'shift'``) by lowering its cell's row.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from pcnav.config import STEP_SLACK, STRATEGIES, Config, ReplayConfig, footprint_of
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.experience import ExperienceBuffer, experience_replay
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.prioritized import prioritized_sweeping
from pcnav.core.replay import ReplayStats, replay, replay_tables, transition_step


def inhibitor_clearance(cfg: Config, wall_thickness: float) -> float:
    """How far (m) a path-matrix segment must stay from interior walls: 0 for the
    'centre-line' inhibitor; for 'footprint', the footprint's radius plus half a wall."""
    if cfg.learning.inhibitor == "centre-line":
        return 0.0
    return footprint_of(cfg.robot).radius + wall_thickness / 2.0


def new_path_matrix(cells: PlaceCells, world, cfg: Config) -> PathMatrix:
    """A trial's empty path matrix, with the learning rule and inhibitor the config asks.

    world: anything with ``map_segments()`` (every wall of the robot's map, boundary
    included), ``map_walls()`` (its interior ones) and ``wall_thickness`` (m), as
    :class:`pcnav.sim.world.World`: the inhibitor knows the map, not unmapped walls.
    Steps between updates are at most ``STEP_SLACK`` robot steps.
    """
    max_step = cfg.robot.step * STEP_SLACK
    if STRATEGIES[cfg.replay.strategy].matrix_rule == "johnson-redish":
        return PathMatrix(cells, world.map_segments(), max_step, rule="johnson-redish",
                          inhibitor=False)
    return PathMatrix(cells, world.map_segments(), max_step,
                      clearance=inhibitor_clearance(cfg, world.wall_thickness),
                      obstacles=world.map_walls())


def new_experience_buffer(cfg: ReplayConfig) -> ExperienceBuffer | None:
    """A trial's empty transition buffer if its strategy needs one, else None."""
    return ExperienceBuffer(cfg.buffer_size) if STRATEGIES[cfg.strategy].buffer else None


class Phase(NamedTuple):
    """One replay phase's inputs, as :func:`run_replay` takes them."""

    path_matrix: PathMatrix
    experience: ExperienceBuffer | None
    cells: PlaceCells
    actor_critic: ActorCritic
    goal: np.ndarray
    budget: int
    seed: int
    step: float
    free: np.ndarray | None


def _path_matrix_replay(cfg: ReplayConfig, phase: Phase, reverse: bool = False) -> ReplayStats:
    return replay(phase.path_matrix, phase.cells, phase.actor_critic, phase.goal, phase.budget,
                  cfg, phase.seed, phase.step, free=phase.free if cfg.free_actions else None,
                  reverse=reverse)


def _max_connection(cfg: ReplayConfig, phase: Phase) -> ReplayStats:
    strongest = phase.path_matrix.strongest_only()
    return _path_matrix_replay(cfg, phase._replace(path_matrix=strongest))


def _experience(cfg: ReplayConfig, phase: Phase) -> ReplayStats:
    return experience_replay(phase.experience, phase.actor_critic, phase.budget, phase.seed,
                             cfg.actor_bound)


def _prioritized(cfg: ReplayConfig, phase: Phase) -> ReplayStats:
    tables = replay_tables(phase.path_matrix, phase.cells, phase.goal, cfg.threshold,
                           transition_step(cfg, phase.step))
    return prioritized_sweeping(tables, phase.actor_critic, phase.budget,
                                cfg.priority_threshold, cfg.actor_bound)


RUNS: dict[str, Callable[[ReplayConfig, Phase], ReplayStats]] = {
    "path-matrix": _path_matrix_replay,
    "none": lambda cfg, phase: ReplayStats(),
    "max-connection": _max_connection,
    "johnson-redish": _path_matrix_replay,  # on its own path matrix (new_path_matrix)
    "experience": _experience,
    "prioritized": _prioritized,
    "reverse": lambda cfg, phase: _path_matrix_replay(cfg, phase, reverse=True),
}
"""How each declared strategy (pcnav.config.STRATEGIES) runs one phase."""


def run_replay(cfg: ReplayConfig, path_matrix: PathMatrix, experience: ExperienceBuffer | None,
               cells: PlaceCells, actor_critic: ActorCritic, goal, budget: int, seed: int,
               step: float, free: np.ndarray | None = None) -> ReplayStats:
    """One replay phase of ``budget`` events with ``cfg.strategy``; updates V/Q in place.

    goal: (2,) metres; seed: the phase's explicit seed (>= 0); step: the robot's step
    (m), for one-step transitions. A strategy that needs a buffer needs the trial's.
    """
    if budget < 0:
        raise ValueError(f"replay budget must be >= 0, not {budget}")
    if STRATEGIES[cfg.strategy].buffer and experience is None:
        raise ValueError(f"replay strategy '{cfg.strategy}' needs an experience buffer")
    return RUNS[cfg.strategy](cfg, Phase(path_matrix, experience, cells, actor_critic, goal,
                                         budget, seed, step, free))
