"""``pcnav/MazeNav-v0``: the paper's navigation task as a Gymnasium environment.

The robot of :class:`pcnav.sim.simulator.Simulator` (one PyBullet client per
environment, kinematic or dynamic motion as ``robot.motion`` says) in a maze; the
agent picks one of the 8 allocentric actions (action j: turn to heading j pi/4, drive
0.08 m, stop) until it reaches the goal region or the step cap.

- Actions: ``Discrete(8)``, an integer 0-7 (a bool is refused). ``info["action_mask"]``
  is the (8,) int8 mask of the actions that are free (1) or would hit a wall (0), the
  same ray-cast rule the learner of ``pcnav run`` uses; :meth:`MazeNavEnv.action_masks`
  returns the same mask (the method sb3-contrib's MaskablePPO calls). An action the
  mask forbids is not executed: the robot stays where it is, the step counts toward the
  cap, and ``info["blocked"]`` is True.
- Observation: the pose the robot reports, (x, y, heading) as a float32 Box (m, m,
  rad in [-pi, pi]; odometry in dynamic mode, clipped to the arena). With
  ``place_cells=True`` it is a Dict instead: ``"pose"`` that Box and ``"place_cells"``
  the (N,) float32 normalised activations P of the place cells at that pose (docs/model.md
  section 2; zeros for inactive cells). A Dict keeps the two parts self-describing;
  ``gymnasium.wrappers.FlattenObservation`` turns it into one (3 + N,) Box.
- Reward 1 on reaching the goal (the TRUE position within the goal radius), else 0.
  ``terminated`` at the goal; ``truncated`` after ``max_actions`` actions
  (``protocol.max_actions``, 4000, by default; ``gym.make`` also wraps the environment
  in a TimeLimit of 4000 steps, ``max_episode_steps=N`` to change it). Stepping an
  episode that has ended (by the TimeLimit of ``gym.make`` too: see
  :class:`EpisodeGuard`), or before the first reset, raises :class:`EnvError`: call
  ``reset()``. After ``close()``, ``reset``, ``step`` and ``render`` raise it too.
- ``reset(seed=..., options={"start": k, "world": path})``: start k (1-based, the
  world's starts in order; default: one drawn from ``self.np_random``), heading 0;
  ``"world"`` swaps in another world file for this and later episodes (same arena,
  so the observation space holds; the place cells stay those of the first world).
  Each world keeps its own simulator, so switching back and forth costs nothing.
- ``render_mode="rgb_array"``: :meth:`render` returns the top view, (H, W, 3) uint8.

Every random draw comes from the generator made at reset (``self.np_random``), the
robot's odometry noise ([robot] wheel_slip, encoder_noise) included: each reset of a
noisy robot seeds its noise generator from it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pcnav.config import Config, RobotConfig, footprint_of, load_config, world_file
from pcnav.core.place_cells import PlaceCells
from pcnav.errors import PcnavError
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import World, load_world
from pcnav.sim.worldgen import generate_world


class EnvError(PcnavError, ValueError):
    """A world, start or option the environment cannot use."""


class MazeNavEnv(gym.Env):
    """The maze navigation task (see the module docstring for the full contract).

    world: a world file (pcnav TOML or the authors' XML) or a bundled world's name
    (``"M104"``), a ``World``, or None for the open arena of ``config.world`` (the
    paper's M000); config: a ``pcnav.config.Config``, a TOML config file, or None (every
    default); robot: replaces ``config.robot`` (e.g.
    ``RobotConfig(motion="dynamic", shape="body")``); place_cells: add the place-cell
    activations to the observation; max_actions: the step cap (None:
    ``config.protocol.max_actions``); render_mode: None or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, world: str | Path | World | None = None,
                 config: Config | str | Path | None = None, *, robot: RobotConfig | None = None,
                 place_cells: bool = False, max_actions: int | None = None,
                 render_mode: str | None = None):
        if config is not None and not isinstance(config, Config | str | Path):
            raise EnvError(f"config {config!r}: must be a pcnav.config.Config, a config "
                           "file or None")
        cfg = config if isinstance(config, Config) else load_config(config)
        if robot is not None:
            if not isinstance(robot, RobotConfig):
                raise EnvError(f"robot {robot!r}: must be a pcnav.config.RobotConfig, e.g. "
                               "RobotConfig(shape='body')")
            cfg = dataclasses.replace(cfg, robot=robot)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise EnvError(f"render_mode {render_mode!r}: must be None or 'rgb_array'")
        self.cfg = cfg
        self.render_mode = render_mode
        if max_actions is None:
            max_actions = cfg.protocol.max_actions
        if isinstance(max_actions, bool) or not isinstance(max_actions, int | np.integer) \
                or max_actions < 1:
            raise EnvError(f"max_actions {max_actions!r}: must be a whole number >= 1")
        self.max_actions = int(max_actions)
        self._footprint = footprint_of(cfg.robot)
        self.world = self._load(world)
        self.cells = self._place_cells(self.world)
        self._with_cells = bool(place_cells)
        self._sim: Simulator | None = Simulator(self.world, cfg.robot, scanner=cfg.scanner,
                                                  scan_match=cfg.scan_match)
        self._simulators: dict[int, Simulator] = {id(self.world): self._sim}
        self._view = None
        self._closed = False
        self._ended = True  # no episode yet: step() needs a reset() first

        x0, x1, y0, y1 = self.world.arena
        pose = spaces.Box(low=np.array([x0, y0, -np.pi], dtype=np.float32),
                          high=np.array([x1, y1, np.pi], dtype=np.float32), dtype=np.float32)
        self._pose_space = pose
        self.observation_space = pose if not place_cells else spaces.Dict(
            {"pose": pose,
             "place_cells": spaces.Box(0.0, 1.0, shape=(len(self.cells),), dtype=np.float32)})
        self.action_space = spaces.Discrete(8)
        self._worlds: dict[str, World] = {}
        self._start = 1
        self._actions = 0
        self._trail: list[np.ndarray] = []

    # ------------------------------------------------------------------ worlds
    def _load(self, world: str | Path | World | None) -> World:
        if isinstance(world, World):
            return world
        robot = self.cfg.robot
        if world is None:
            return generate_world(0, seed=0, cfg=self.cfg.world, footprint=self._footprint,
                                  step=robot.step, name="M000")
        if not isinstance(world, str | Path):
            raise EnvError(f"world {world!r}: must be a world file, a bundled world's name "
                           "(e.g. 'M104'), a World or None")
        return load_world(world_file(world), defaults=self.cfg.world,
                          footprint=self._footprint, step=robot.step)

    def _place_cells(self, world: World) -> PlaceCells:
        """The config's layout; a world that names its own layout uses that (as pcnav run)."""
        return PlaceCells.for_world(self.cfg.place_cells, world, self.cfg.robot)

    def _switch_world(self, path: str | Path) -> None:
        key = str(path)
        if key not in self._worlds:
            world = self._load(path)
            if tuple(world.arena) != tuple(self.world.arena):
                raise EnvError(f"options['world'] {path}: arena {tuple(world.arena)} differs "
                               f"from this environment's {tuple(self.world.arena)}")
            self._worlds[key] = world
        if self._worlds[key] is not self.world:
            # One simulator per world: reloading walls into one PyBullet client leaks
            # memory (~16 kB per swap), and a world switch should not rebuild anything.
            self.world = self._worlds[key]
            if id(self.world) not in self._simulators:
                self._simulators[id(self.world)] = Simulator(
                    self.world, self.cfg.robot, scanner=self.cfg.scanner,
                    scan_match=self.cfg.scan_match)
            self._sim = self._simulators[id(self.world)]
            self._view = None

    # ------------------------------------------------------------------ the API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open("reset")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                                 or seed < 0):
            raise EnvError(f"seed {seed!r}: must be a whole number >= 0 or None")
        if options is not None and not isinstance(options, dict):
            raise EnvError(f"options {options!r}: must be a dict or None")
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"start", "world"})
        if unknown:
            raise EnvError(f"options[{unknown[0]!r}]: unknown option (known: start, world)")
        if options.get("world") is not None:
            self._switch_world(options["world"])
        n_starts = len(self.world.starts)
        start = options.get("start")
        if start is None:
            start = int(self.np_random.integers(n_starts)) + 1
        elif isinstance(start, bool) or not isinstance(start, int | np.integer) \
                or not 1 <= start <= n_starts:
            raise EnvError(f"options['start'] {start!r}: must be an integer in 1..{n_starts}")
        self._start = int(start)
        # Odometry and scanner noise draw from generators seeded from np_random; drawn
        # only when the robot is noisy or scans, so a plain environment's stream is as it
        # always was.
        noise_rng = (np.random.default_rng(int(self.np_random.integers(2**63)))
                     if self._sim.noisy else None)
        scan_rng = (np.random.default_rng(int(self.np_random.integers(2**63)))
                    if self._sim.scanner is not None else None)
        self._sim.reset(self.world.starts[self._start - 1], heading=0.0, rng=noise_rng,
                        scan_rng=scan_rng)
        self._actions = 0
        self._ended = False
        self._trail = [self._sim.true_pose()[:2]]
        return self._observation(), self._info()

    def step(self, action):
        self._check_open("step")
        if self._ended:
            raise EnvError("MazeNavEnv: step() with no episode running (before the first "
                           "reset, or after terminated or truncated): call reset()")
        if isinstance(action, bool | np.bool_) or not self.action_space.contains(action):
            raise EnvError(f"action {action!r}: must be an integer in 0..7")
        action = int(action)
        free = self._sim.action_mask()
        blocked = not free[action]
        contacts = 0 if blocked else self._sim.step(action)
        self._actions += 1
        true_pose = self._sim.true_pose()
        if not blocked:
            self._trail.append(true_pose[:2])
        reached = self.world.at_goal(true_pose[:2])
        truncated = not reached and self._actions >= self.max_actions
        self._ended = reached or truncated
        info = self._info()
        info.update(contacts=int(contacts), blocked=blocked)
        return self._observation(), float(reached), reached, truncated, info

    def action_masks(self) -> np.ndarray:
        """(8,) int8: the actions free now, as ``info["action_mask"]`` (MaskablePPO's
        protocol)."""
        self._check_open("action_masks")
        return self._sim.action_mask().astype(np.int8)

    def render(self):
        self._check_open("render")
        if self.render_mode != "rgb_array":
            return None
        from pcnav.report.animation import TopView, robot_drawn_radius

        if self._view is None:
            self._view = TopView(self.world, robot_drawn_radius(self.cfg.robot))
            self._view.freeze_layout()
        self._view.show(np.array(self._trail), self._sim.true_pose()[2],
                        title=f"{self.world.name}: start {self._start}, action {self._actions}")
        return self._view.rgb()

    def close(self):
        for sim in self._simulators.values():
            sim.close()
        self._simulators.clear()
        self._sim = None
        self._view = None
        self._closed = True

    # ------------------------------------------------------------------ helpers
    def _check_open(self, method: str) -> None:
        if self._closed:
            raise EnvError(f"MazeNavEnv: {method}() after close()")

    def _observation(self):
        pose = self._sim.pose()
        low, high = self._pose_space.low, self._pose_space.high
        obs = np.clip(pose.astype(np.float32), low, high)
        if not self._with_cells:
            return obs
        activations = np.zeros(len(self.cells), dtype=np.float32)
        idx, _, p = self.cells.activations(pose[:2])
        activations[idx] = p
        return {"pose": obs, "place_cells": activations}

    def _info(self) -> dict:
        return {"action_mask": self.action_masks(),
                "true_pose": self._sim.true_pose().copy(), "start": self._start,
                "actions": self._actions}


class EpisodeGuard(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The outermost wrapper of ``gym.make("pcnav/MazeNav-v0")``: once an episode has
    ended (terminated, or truncated by the environment or by a TimeLimit of another
    ``max_episode_steps``), step() raises :class:`EnvError` until reset()."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        self._ended = True

    def reset(self, **kwargs):
        result = self.env.reset(**kwargs)
        self._ended = False
        return result

    def step(self, action):
        if self._ended:
            raise EnvError("MazeNavEnv: step() with no episode running (before the first "
                           "reset, or after terminated or truncated): call reset()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._ended = bool(terminated or truncated)
        return obs, reward, terminated, truncated, info
