"""The study ``pcnav compare-rl`` (pcnav.studies.compare_rl) is made of: its ``[rl]``
section, read with the experiment config in one reading of the file (:func:`load_study`),
its units (a maze, a protocol, a start and a seed), their seeds, and the identity a
stored unit must have been run under (:func:`identity`; the units are stored in
``OUT/units.sqlite``, pcnav.experiment.units). Its runs (pcnav.studies.compare_rl) and
its table and figure (pcnav.studies.compare_rl_report) both read it.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcnav.config import Config, config_file, param, study_section
from pcnav.config.loading import load_study_config
from pcnav.errors import ConfigError

PROTOCOLS = ("pcnav", "same-experience", "random-start", "fixed-start")
"""The units' protocols, in the table's order."""

CRITERIA = (1.0, 0.5)
"""The extra step ratios whose env steps protocol (b) reports; the last one stops a run."""

@study_section("rl", "pcnav compare-rl")
@dataclass(frozen=True)
class RLConfig:
    """The ``[rl]`` section of a compare-rl config: MaskablePPO's side of the study."""

    seeds: int = param(5, "PPO seeds per protocol and start; seed s pairs with pcnav's "
                       "trial s", min=1)
    steps: int = param(131_072, "S: a protocol (b) run stops after this many env steps", min=1)
    eval_every: int = param(8192, "E: protocol (b) scores after every E env steps (a "
                            "multiple of n_envs x n_steps)", min=1)
    eval_episodes: int = param(5, "episodes scored from a start at each evaluation", min=1)
    n_envs: int = param(2, "environments PPO collects its rollouts from", min=1)
    n_steps: int = param(2048, "PPO's rollout steps per environment (SB3's default); "
                         "protocol (a) shortens it to spend its budget whole", min=2)
    fixed_starts: list[int] = param([], "starts k protocol (b) also trains from, each run "
                                    "scored from its own start (the random-start run is "
                                    "scored from every start 2-4)", min=2)


@dataclass(frozen=True, order=True)
class Unit:
    """One stored result: a maze, a protocol, a start (0: none) and a seed (pcnav: trial)."""

    maze: str
    protocol: str
    start: int
    seed: int

    @property
    def name(self) -> str:
        return f"{self.maze}_{self.protocol}_{self.start}_{self.seed}"


def load_study(path: str | Path, overrides: list = ()) -> tuple[Config, RLConfig]:
    """The experiment config and its ``[rl]`` section from one reading of the file;
    ``overrides`` as load_config's, those of ``rl`` keys (``--set rl.key=value``, or a
    flag's ``("rl", key, value, flag)``) setting [rl], checked like any config section;
    then what compare-rl needs of the two together."""
    cfg, rl = load_study_config(path, overrides, "rl")
    source = config_file(path)
    budgets = cfg.protocol.budgets
    if len(budgets) != 1 or budgets[0] <= 0:
        raise ConfigError(f"{source}: protocol.budgets: compare-rl pairs PPO with one replay "
                          f"budget above 0, not {budgets}")
    if rl.seeds > cfg.protocol.trials:
        raise ConfigError(f"{source}: rl.seeds: {rl.seeds} seeds pair with pcnav's trials, "
                          f"more than protocol.trials = {cfg.protocol.trials}")
    if rl.eval_every % (rl.n_envs * rl.n_steps) or rl.eval_every > rl.steps:
        raise ConfigError(f"{source}: rl.eval_every: {rl.eval_every} must be a multiple of "
                          f"rl.n_envs x rl.n_steps = {rl.n_envs * rl.n_steps} and <= rl.steps")
    return cfg, rl


def identity(cfg: Config, rl: RLConfig) -> dict:
    """What a stored unit must have been run with to be reused (not the counts of seeds,
    trials and worlds, nor which protocols run)."""
    config = cfg.to_dict()
    for key in ("trials", "worlds"):
        config["protocol"].pop(key)
    rl_dict = {k: v for k, v in dataclasses.asdict(rl).items()
               if k not in ("seeds", "fixed_starts")}
    return {"config": config, "rl": rl_dict}


IDENTITY_DEFAULTS = identity(Config(), RLConfig())
"""The identity of the defaults: a key a store lacks (stored before pcnav had it) matches
when this run holds its default."""


def unit_seeds(cfg: Config, unit: Unit) -> np.random.SeedSequence:
    """The unit's seed sequence: the experiment seed and the unit's identity."""
    return np.random.SeedSequence(cfg.protocol.seed, spawn_key=(
        zlib.crc32(unit.maze.encode()), PROTOCOLS.index(unit.protocol), unit.start, unit.seed))


def plan_units(cfg: Config, rl: RLConfig, mazes: dict[str, int]) -> list[Unit]:
    """Every unit of the study; ``mazes``: name -> number of starts."""
    units = []
    for maze, n_starts in mazes.items():
        scored = range(2, n_starts + 1)
        units += [Unit(maze, "pcnav", 0, t) for t in range(cfg.protocol.trials)]
        for s in range(rl.seeds):
            units += [Unit(maze, "same-experience", k, s) for k in scored]
            units.append(Unit(maze, "random-start", 0, s))
            units += [Unit(maze, "fixed-start", k, s) for k in rl.fixed_starts if k in scored]
    return units
