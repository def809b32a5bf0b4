"""The study ``pcnav compare-rl`` (pcnav.studies.compare_rl) is made of: its ``[rl]``
section, read with the experiment config (:func:`load_study`), its units (a maze, a
protocol, a start and a seed), their seeds, and the store of their results, one file per
unit in ``OUT/units/``. Its runs (pcnav.studies.compare_rl) and its table and figure
(pcnav.studies.compare_rl_report) both read it.
"""

from __future__ import annotations

import dataclasses
import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcnav.config import (
    Config,
    config_file,
    load_config,
    param,
    parse_override,
    section_from_dict,
    study_section,
)
from pcnav.errors import ConfigError, PcnavError, critical_section
from pcnav.files import atomic_path, tomllib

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


def load_study(path: str | Path, overrides: list = (),
               rl_overrides: dict | None = None) -> tuple[Config, RLConfig]:
    """The experiment config (with ``overrides``, as load_config) and its ``[rl]`` section
    (with the overrides' ``--set rl.key=value`` texts, then ``rl_overrides``: key -> value),
    checked like any config section."""
    rl_sets = [o for o in overrides if isinstance(o, str) and parse_override(o)[0] == "rl"]
    cfg = load_config(path, [o for o in overrides if o not in rl_sets], study="rl")
    source = config_file(path)
    section = tomllib.loads(source.read_text(encoding="utf-8")).get("rl", {})
    if isinstance(section, dict):
        section = {**section, **{key: value for _, key, value in map(parse_override, rl_sets)},
                   **(rl_overrides or {})}
    try:
        rl = section_from_dict(RLConfig, section, "rl")
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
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


def stored_units(out_dir: Path, ident: dict) -> dict[str, dict]:
    """Unit name -> stored result; a unit stored under another config is an error."""
    found = {}
    for path in sorted((out_dir / "units").glob("*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        if data["identity"] != ident:
            raise PcnavError(f"{path}: stored under another config or [rl] section: use "
                             "another --out, or move the folder aside")
        found[path.stem] = data
    return found


def store_unit(out_dir: Path, unit: Unit, ident: dict, result: dict) -> None:
    data = {"unit": dataclasses.asdict(unit), "identity": ident, "result": result}
    with critical_section(), atomic_path(out_dir / "units" / f"{unit.name}.json") as tmp:
        tmp.write_text(json.dumps(data), encoding="utf-8")
