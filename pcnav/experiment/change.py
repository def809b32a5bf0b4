"""The change protocol (docs/model.md section 6.3): a trial whose world changes after
learning.

A change trial is an ordinary trial (:class:`pcnav.experiment.trial.TrialRun`: a fresh
learner, path matrix and buffer, the trial's random streams from
:func:`pcnav.experiment.trial.trial_seed` of world A's name, the budget and the trial
index) whose episodes run from ``before`` starts of world A, then from ``after`` starts
of world B, with a replay phase of the budget after every episode but the last. Between
the last episode on A and the first on B the simulator's walls become B's
(:meth:`TrialRun.change_world`): the mask sees them at once (its sensors are physical),
while the learner, its place cells and its path matrix carry over; with ``recompute``
the path matrix's obstacle inhibitor O_ij is computed again from B and the stored pairs
it blocks are zeroed (pcnav.core.change.adopt_walls; ``keep``, the paper's, leaves A's).
The change comes before that episode's replay phase, so every phase after it replays
what the variant stores.

Each episode's extra step ratio is A / M - 1 with M its start's optimum in the world it
runs in (B's after the change, pcnav.sim.planner), and ``stale_connections`` counts, as
the episode begins, the stored connections above the replay threshold whose centre
segment crosses a wall of B that A lacks (pcnav.core.change.stale_connections).
"""

from __future__ import annotations

import time
from itertools import cycle, islice

import numpy as np

from pcnav.config import STRATEGIES, episode_cap
from pcnav.core.change import adopt_walls, stale_connections
from pcnav.core.strategies import inhibitor_clearance
from pcnav.experiment.trial import Session, TrialRun, extra_step_ratio
from pcnav.sim.change_pairs import new_walls
from pcnav.sim.planner import Lattice, optimal_path
from pcnav.sim.world import World

INHIBITOR_RULES = ("keep", "recompute")
"""What happens to the path matrix's O_ij at the change: A's kept (the paper's, computed
once per world), or recomputed from B with the pairs it blocks zeroed."""


def cycled(starts: list[int], episodes: int) -> list[int]:
    """``episodes`` starts (1-based) taking ``starts`` in turn: [2, 3, 4], 8 ->
    [2, 3, 4, 2, 3, 4, 2, 3]."""
    return list(islice(cycle(starts), episodes))


def optimal_actions(session: Session, world: World) -> list[int]:
    """M from each start of ``world`` for the session's robot (pcnav.sim.planner; each plan
    made once, pcnav.sim.plan_cache)."""
    step = session.cfg.robot.step
    return [len(optimal_path(world, xy, session.footprint, step)) - 1 for xy in world.starts]


def caps(session: Session, optimal: list[int]) -> list[int]:
    """Each start's cap, as Session.caps gives a world's: protocol.max_actions, or with
    protocol.cap_per_optimum > 0 a multiple of the start's optimum."""
    protocol = session.cfg.protocol
    if protocol.cap_per_optimum <= 0.0:
        return [protocol.max_actions] * len(optimal)
    return [episode_cap(protocol, m) for m in optimal]


def run_change_trial(session: Session, world_path: str, world_b: World, budget: int,
                     trial: int, *, before: list[int], after: list[int],
                     inhibitor: str = "keep") -> dict:
    """One change trial of the session's config: episodes from the starts ``before`` of
    the world at ``world_path`` (A), then from ``after`` of ``world_b``, ``inhibitor`` one
    of INHIBITOR_RULES. Returns a JSON-able dict: ``episodes`` (one dict per episode:
    episode, world, start, since_change (0 before it), actions, optimal_actions,
    extra_step_ratio, capped, contacts, stale_connections, seconds), ``stale_at_change``
    (after the last episode on A, before any recompute), ``zeroed`` (strengths the
    recompute set to 0; 0 with ``keep``), ``replay_events`` per phase, and the trial's
    online and replay seconds."""
    if inhibitor not in INHIBITOR_RULES:
        raise ValueError(f"inhibitor must be one of {INHIBITOR_RULES}, not {inhibitor!r}")
    cfg = session.cfg
    run = TrialRun(session, world_path, budget, trial)
    world_a, cells, matrix = run.world, run.cells, run.path_matrix
    walls = new_walls(world_a, world_b)
    optimal = {world_a.name: session.optimal_actions(world_path)}
    optimal_b = optimal[world_b.name] = optimal_actions(session, world_b)
    plan = [(start, 0) for start in before] + [(start, k + 1) for k, start in enumerate(after)]
    episodes, events = [], []
    stale_at_change = zeroed = 0
    online = replay = 0.0
    for e, (start, since) in enumerate(plan):
        if since == 1:
            stale_at_change = stale_connections(matrix, cells, walls, cfg.replay.threshold)
            run.change_world(world_b, caps(session, optimal_b))
            if inhibitor == "recompute":
                zeroed = _recompute(run, session, world_b, walls)
        stale = stale_connections(matrix, cells, walls, cfg.replay.threshold)
        t0 = time.perf_counter()
        record = run.episode(start - 1)
        seconds = time.perf_counter() - t0
        online += seconds
        m = optimal[run.world.name][start - 1]
        episodes.append({
            "episode": e + 1, "world": run.world.name, "start": start, "since_change": since,
            "actions": record["actions"], "optimal_actions": m,
            "extra_step_ratio": extra_step_ratio(record["actions"], m),
            "capped": bool(record["capped"]), "contacts": int(record["contacts"]),
            "stale_connections": stale, "seconds": seconds})
        if e < len(plan) - 1:
            stats = run.replay()
            replay += stats.seconds
            events.append(int(stats.events))
    return {"episodes": episodes, "stale_at_change": stale_at_change, "zeroed": zeroed,
            "replay_events": events, "online_seconds": online, "replay_seconds": replay}


def _recompute(run: TrialRun, session: Session, world_b: World, walls: np.ndarray) -> int:
    """The ``recompute`` variant at the change: O_ij from B's map (its strengths across
    B's walls zeroed) and, with replay.free_actions, the free actions at the cell centres
    by B's walls. Returns how many strengths were zeroed."""
    cfg = session.cfg
    zeroed = adopt_walls(run.path_matrix, run.cells, world_b.map_segments(), world_b.map_walls(),
                         inhibitor_clearance(cfg, world_b.wall_thickness), walls,
                         inhibited=STRATEGIES[cfg.replay.strategy].matrix_rule == "paper")
    if run.free is not None:
        run.free = Lattice(world_b, session.footprint, cfg.robot.step).masks(run.cells.centres)
    return zeroed
