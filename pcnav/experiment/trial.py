"""Episodes and trials: where the learning core meets the simulator (docs/model.md section 6).

An online episode reads the pose, the action mask, asks the learner for an action,
executes it and learns online (TD and path matrix) until the goal or the cap. A
trial is four episodes from starts 1-4 in order, each capped at its start's cap
(:meth:`Session.caps`), with a replay phase of budget B (the world's,
:meth:`Session.budgets`) after episodes 1, 2 and 3, and a fresh learner. Each trial's
random stream derives from (experiment seed, world name, budget, trial index) only, so
any trial can be rerun alone, in any process, and gives the same result.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import asdict

import numpy as np

from pcnav.config import Config, episode_cap, footprint_of, world_budget, world_patience
from pcnav.core.actor_critic import ActorCritic, Familiarity
from pcnav.core.experience import ExperienceBuffer
from pcnav.core.online import CompiledStep, ReferenceStep
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.replay import ReplayStats
from pcnav.core.strategies import new_experience_buffer, new_path_matrix, run_replay
from pcnav.experiment.records import EpisodeRecord, TrialResult
from pcnav.sim.planner import Lattice, optimal_path
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import World, load_world


def trial_seed(experiment_seed: int, world_name: str, budget: int,
               trial: int) -> np.random.SeedSequence:
    """The seed sequence of one trial, from the experiment seed and the trial's identity."""
    return np.random.SeedSequence([experiment_seed, zlib.crc32(world_name.encode()), budget, trial])


def noise_rng(seed_seq: np.random.SeedSequence) -> np.random.Generator:
    """The generator of a trial's simulator noise (wheel slip, encoder noise): the trial
    sequence's first child, so the learner's stream (``default_rng(seed_seq)``) is
    untouched and a noiseless robot runs exactly as without it."""
    return np.random.default_rng(np.random.SeedSequence(
        seed_seq.entropy, spawn_key=(*seed_seq.spawn_key, 0)))


def scan_rng(seed_seq: np.random.SeedSequence) -> np.random.Generator:
    """The generator of a trial's range-scanner noise: the trial sequence's second child,
    so neither the learner's stream nor the wheels' noise sees whether the robot scans."""
    return np.random.default_rng(np.random.SeedSequence(
        seed_seq.entropy, spawn_key=(*seed_seq.spawn_key, 1)))


EXPLORATION = ("actions", "cells_seen", "contacts")
"""What a trial's snapshot keeps of its exploration walk (``exploration``, in this order)."""


def explore_rng(seed_seq: np.random.SeedSequence) -> np.random.Generator:
    """The generator of a trial's exploration walk (protocol.explore_patience): the trial
    sequence's third child, so the learner's stream is the same with or without a walk."""
    return np.random.default_rng(np.random.SeedSequence(
        seed_seq.entropy, spawn_key=(*seed_seq.spawn_key, 2)))


def extra_step_ratio(actions: int, optimal_actions: int) -> float:
    """A / M - 1: 0 for an optimal episode."""
    return actions / optimal_actions - 1.0


class Session:
    """Everything a worker process needs to run trials of one config.

    Worlds, place cells, optimal actions and simulators are built once and reused
    across trials (one PyBullet client per world); nothing random is kept here.
    """

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.footprint = footprint_of(cfg.robot)
        self._worlds: dict[str, World] = {}
        self._cells: dict[str, PlaceCells] = {}
        self._optimal: dict[str, list[np.ndarray]] = {}
        self._simulators: dict[str, Simulator] = {}
        self._free: dict[str, np.ndarray] = {}

    def world(self, path: str) -> World:
        if path not in self._worlds:
            self._worlds[path] = load_world(path, defaults=self.cfg.world,
                                            footprint=self.footprint, step=self.cfg.robot.step)
        return self._worlds[path]

    def cells(self, path: str) -> PlaceCells:
        if path not in self._cells:
            self._cells[path] = PlaceCells.for_world(self.cfg.place_cells, self.world(path),
                                                      self.cfg.robot)
        return self._cells[path]

    def optimal_paths(self, path: str) -> list[np.ndarray]:
        """One shortest action sequence from each start, (M + 1, 2) positions (m): the
        planner, same rule as the mask."""
        if path not in self._optimal:
            world = self.world(path)
            self._optimal[path] = [optimal_path(world, xy, self.footprint, self.cfg.robot.step)
                                   for xy in world.starts]
        return self._optimal[path]

    def optimal_actions(self, path: str) -> list[int]:
        """Minimum actions M from each start."""
        return [len(p) - 1 for p in self.optimal_paths(path)]

    def caps(self, path: str) -> list[int]:
        """The most actions an episode from each start may take (pcnav.config.episode_cap:
        protocol.max_actions, or with protocol.cap_per_optimum > 0 a multiple of the
        start's optimum, at least max_actions; only then is the world planned)."""
        protocol = self.cfg.protocol
        if protocol.cap_per_optimum <= 0.0:
            return [protocol.max_actions] * len(self.world(path).starts)
        return [episode_cap(protocol, m) for m in self.optimal_actions(path)]

    def budgets(self, path: str) -> list[int]:
        """protocol.budgets as this world replays them, in order (pcnav.config.world_budget:
        as listed, or with protocol.budget_scale = 'place_cells' scaled by the world's
        place cells / 560): the budgets its trials are planned, seeded and stored with."""
        cells = len(self.cells(path)) if self.cfg.protocol.budget_scale != "fixed" else 0
        return [world_budget(self.cfg.protocol, b, cells) for b in self.cfg.protocol.budgets]

    def free_actions(self, path: str) -> np.ndarray:
        """(N, 8) bool: the actions free at each place cell's centre, by the mask's rule."""
        if path not in self._free:
            lattice = Lattice(self.world(path), self.footprint, self.cfg.robot.step)
            self._free[path] = lattice.masks(self.cells(path).centres)
        return self._free[path]

    def simulator(self, path: str) -> Simulator:
        if path not in self._simulators:
            self._simulators[path] = Simulator(self.world(path), self.cfg.robot,
                                               scanner=self.cfg.scanner,
                                               scan_match=self.cfg.scan_match)
        return self._simulators[path]

    def close(self) -> None:
        for sim in self._simulators.values():
            sim.close()
        self._simulators.clear()

    def run_trial(self, world_path: str, budget: int, trial: int) -> TrialResult:
        """Run one trial of ``budget`` replay events (the world's, :meth:`budgets`) on the
        world at ``world_path``."""
        run = TrialRun(self, world_path, budget, trial)
        world, learner = run.world, run.learner
        optimal = self.optimal_actions(world_path)
        episodes, replays, snapshot = [], [], {}
        value_per_episode, greedy_per_episode = [], []
        t0 = time.perf_counter()
        run.explore()
        online_seconds, replay_seconds = time.perf_counter() - t0, 0.0
        for k in range(len(world.starts)):
            value_per_episode.append(learner.V.copy())
            greedy_per_episode.append(learner.greedy_actions())
            t0 = time.perf_counter()
            record = run.episode(k)
            seconds = time.perf_counter() - t0
            online_seconds += seconds
            episodes.append(EpisodeRecord(
                world=world.name, budget=budget, trial=trial, episode=k + 1, start=k + 1,
                optimal_actions=optimal[k],
                extra_step_ratio=extra_step_ratio(record["actions"], optimal[k]),
                seconds=seconds, **record))
            if k < len(world.starts) - 1:
                stats = run.replay()
                replay_seconds += stats.seconds
                replays.append(asdict(stats))
            if k == 0:
                strongest, strength = run.path_matrix.strongest_connections()
                snapshot = {"value": learner.V.copy(), "greedy": learner.greedy_actions(),
                            "strongest": strongest, "strength": strength}
        if run.exploration is not None:
            snapshot["exploration"] = np.array([run.exploration[key] for key in EXPLORATION])
        snapshot["value_per_episode"] = np.stack(value_per_episode)
        snapshot["greedy_per_episode"] = np.stack(greedy_per_episode)
        return TrialResult(world=world.name, budget=budget, trial=trial,
                           seed=int(run.seed_seq.generate_state(1)[0]), episodes=episodes,
                           replays=replays, online_seconds=online_seconds,
                           replay_seconds=replay_seconds, snapshot=snapshot)


class TrialRun:
    """One trial, phase by phase: a fresh learner, path matrix and (for experience
    replay) transition buffer, and the trial's random streams (:func:`trial_seed`).

    Call :meth:`episode` for episodes 0, 1, ... in order with :meth:`replay` between
    them; every rerun of the same calls gives the same trial, draw for draw. With
    ``protocol.explore_patience`` > 0, episode 0 is preceded by the exploration walk
    (:meth:`explore`, once).
    """

    def __init__(self, session: Session, world_path: str, budget: int, trial: int):
        """budget: the world's (:meth:`Session.budgets`), as its trials are stored."""
        self.cfg = session.cfg
        self.world = session.world(world_path)
        self.cells = session.cells(world_path)
        self.sim = session.simulator(world_path)
        if self.sim.world is not self.world:  # another trial changed its scene
            self.sim.load_world(self.world)
        self.budget = budget
        self.caps = session.caps(world_path)
        self.seed_seq = trial_seed(self.cfg.protocol.seed, self.world.name, budget, trial)
        self.rng = np.random.default_rng(self.seed_seq)
        self.sim_rng = noise_rng(self.seed_seq)
        self.scan_rng = scan_rng(self.seed_seq)
        self.learner = ActorCritic(len(self.cells.centres), self.cfg.learning)
        self.path_matrix = new_path_matrix(self.cells, self.world, self.cfg)
        self.experience = new_experience_buffer(self.cfg.replay)
        self.familiar = False  # the policy uses Familiarity once replay has taught the actor
        self.free = session.free_actions(world_path) if self.cfg.replay.free_actions else None
        self.explored, self.exploration = False, None

    def explore(self) -> None:
        """The exploration walk before episode 1 (once; nothing with explore_patience 0):
        from start 1, the goal ignored, with its own random stream; V and Q stay 0 (no
        reward yet), the path matrix and experience buffer learn. ``exploration`` then
        holds its actions, the place cells that fired and its wall contacts."""
        patience = world_patience(self.cfg.protocol, len(self.cells))
        if self.explored or patience == 0:
            self.explored = True
            return
        cap = 100 * len(self.cells)
        record = run_episode(self.sim, self.cells, self.learner, self.path_matrix, self.world,
                             self.world.starts[0], cap, explore_rng(self.seed_seq),
                             self.experience, sim_rng=self.sim_rng, scan_rng=self.scan_rng,
                             patience=patience)
        self.explored = True
        self.exploration = {key: int(record[key]) for key in EXPLORATION}

    def episode(self, k: int) -> dict:
        """Online episode k (0-based) from start k + 1, capped at the start's cap
        (:meth:`Session.caps`); returns :func:`run_episode`'s fields."""
        self.explore()
        return run_episode(self.sim, self.cells, self.learner, self.path_matrix, self.world,
                           self.world.starts[k], self.caps[k], self.rng,
                           self.experience, sim_rng=self.sim_rng, scan_rng=self.scan_rng,
                           familiarity=Familiarity(len(self.cells)) if self.familiar else None)

    def change_world(self, world: World, caps: list[int]) -> None:
        """Swap the simulator's walls for ``world``'s between two episodes (the change
        protocol, pcnav.experiment.change): the learner, place cells, path matrix and random
        streams carry over; later episodes start from ``world``'s starts, capped at ``caps``."""
        self.sim.load_world(world)
        self.world, self.caps = world, caps

    def replay(self) -> ReplayStats:
        """One replay phase of the trial's budget (its seed drawn from the trial's stream)."""
        stats = run_replay(self.cfg.replay, self.path_matrix, self.experience, self.cells,
                           self.learner, self.world.goal, self.budget,
                           seed=int(self.rng.integers(2**63)), step=self.cfg.robot.step,
                           free=self.free)
        self.familiar = self.cfg.learning.familiarity and (self.familiar or stats.events > 0)
        return stats


def run_episode(sim: Simulator, cells: PlaceCells, learner: ActorCritic, path_matrix: PathMatrix,
                world: World, start_xy: np.ndarray, max_actions: int,
                rng: np.random.Generator, experience: ExperienceBuffer | None = None, *,
                sim_rng: np.random.Generator | None = None,
                scan_rng: np.random.Generator | None = None,
                familiarity: Familiarity | None = None, compiled: bool = True,
                patience: int = 0) -> dict:
    """One online episode; learns in place. Returns the episode's fields for EpisodeRecord.

    Every transition is also appended to ``experience`` when given (experience replay).
    familiarity: the episode's fresh :class:`Familiarity`, when the policy uses it.
    sim_rng, scan_rng: the simulator's noise generators of the wheels and of the range
    scanner (see ``Simulator.reset``; None: keep its own).
    compiled: the learner's step in numba (:class:`CompiledStep`) rather than numpy
    (:class:`ReferenceStep`); the same actions.
    patience > 0: the exploration walk (:meth:`TrialRun.explore`): the goal is ignored,
    and the walk ends once ``patience`` actions pass in which no place cell fires for the
    first time; its fields add ``cells_seen``.

    The learner sees the pose the robot reports (odometry in dynamic mode, corrected by
    its localizer if any); the goal is reached when the TRUE position is within the
    goal radius.
    """
    learner_step = (CompiledStep if compiled else ReferenceStep)(cells, learner, path_matrix,
                                                                 familiarity)
    sim.reset(start_xy, heading=0.0, rng=sim_rng, scan_rng=scan_rng)
    pose = sim.pose()
    true_xy, odometry_xy = [sim.true_pose()[:2]], [pose[:2]]
    learner_step.start(pose[:2])
    previous, contacts, reached = None, 0, False
    actions = quiet = 0
    explore = patience > 0
    if explore:
        seen = np.zeros(len(cells), dtype=bool)
        seen[cells.activations(pose[:2])[0]] = True  # the start's cells have fired
    while actions < max_actions and not reached and not (explore and quiet >= patience):
        action = learner_step.act(rng, sim.action_mask(), previous)
        contacts += sim.step(action)
        actions += 1
        pose = sim.pose()
        true_pose = sim.true_pose()
        reached = not explore and world.at_goal(true_pose[:2])
        learner_step.learn(action, pose[:2], reached)
        if experience is not None:
            idx, p, next_idx, next_p = learner_step.transition
            experience.append(idx, p, action, float(reached), next_idx, next_p, reached)
        if explore:
            fired = learner_step.transition[2]
            quiet = 0 if not seen[fired].all() else quiet + 1
            seen[fired] = True
        previous = action
        true_xy.append(true_pose[:2])
        odometry_xy.append(pose[:2])
    record = {"actions": actions, "reached_goal": reached, "capped": not reached,
              "contacts": contacts, "true_xy": np.array(true_xy),
              "odometry_xy": np.array(odometry_xy)}
    return record | {"cells_seen": int(seen.sum())} if explore else record
