"""What ``pcnav change`` (pcnav.studies.change) is made of: its ``[change]`` section, read
with the experiment config in one reading of the file and checked whole before anything
is written (:func:`load_study`), its change pairs (world A of ``protocol.worlds`` and
the world B it becomes), its variants (replay strategy, familiarity, O_ij at the
change), its units (a pair, a variant, a budget, a trial) and the identity a stored unit
must have been run under (:func:`identity`; units are stored in ``OUT/units.sqlite``,
pcnav.experiment.units).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pcnav.config import (
    STRATEGIES,
    Config,
    ReplayStrategy,
    config_file,
    episode_cap,
    footprint_of,
    param,
    study_section,
    world_budget,
    world_file,
)
from pcnav.config.loading import load_study_config
from pcnav.core.place_cells import PlaceCells
from pcnav.errors import ConfigError, PcnavError
from pcnav.experiment.identity import world_fingerprint
from pcnav.sim.change_pairs import changed_world, check_pair
from pcnav.sim.planner import min_actions
from pcnav.sim.world import World, load_world, validate

Wall = tuple[float, float, float, float]


@study_section("change", "pcnav change")
@dataclass(frozen=True)
class ChangeConfig:
    """The ``[change]`` section of a change config: worlds that change after learning."""

    worlds: list[str] = param([], "world B of each world A of protocol.worlds, in order: a "
                              "world file (relative to the config file; a --set value may be "
                              "relative to the working folder) or a bundled world, "
                              "A with walls added or removed (the same arena, goal and wall "
                              "thickness); empty: each world A with add_walls added and "
                              "remove_walls removed, named '<A>-changed'")
    add_walls: list[Wall] = param([], "walls x1, y1, x2, y2 (m) added at the change (without "
                                  "change.worlds)", min=-1e6, max=1e6)
    remove_walls: list[Wall] = param([], "walls x1, y1, x2, y2 (m) removed at the change, "
                                     "each a wall of A within 1 mm, either way round "
                                     "(without change.worlds)", min=-1e6, max=1e6)
    before: int = param(4, "online episodes on world A, before the change", min=0)
    after: int = param(8, "online episodes on world B, after the change", min=0)
    starts_before: list[int] = param([1, 2, 3, 4], "A's starts of the episodes before the "
                                     "change, taken in turn", min=1)
    starts_after: list[int] = param([2, 3, 4], "B's starts of the episodes after the change, "
                                    "taken in turn", min=1)
    strategies: list[ReplayStrategy] = param(
        [], "replay strategies compared (empty: every one); 'none' (no replay) runs at "
        "budget 0, the others at every budget of protocol.budgets above 0")
    familiarity: list[bool] = param([False, True], "learning.familiarity of the variants "
                                    "(not varied for 'none', which never replays)")
    inhibitor: list[Literal["keep", "recompute"]] = param(
        ["keep", "recompute"], "the path matrix's O_ij at the change: 'keep' A's (the "
        "paper's: computed once per world), or 'recompute' it from B and zero the stored "
        "pairs it blocks (not varied for 'none' and 'experience', which replay no path "
        "matrix)")


@dataclass(frozen=True)
class ChangePair:
    """One change: world A (its file) and world B (a file, or A's walls changed by the
    config's), named by B; ``fingerprint`` hashes both layouts (it is part of every unit's
    name, so a world edited under the same name is run again); ``budgets``: A's budgets
    (its place cells', protocol.budget_scale), in the order of protocol.budgets."""

    name: str
    world_path: str
    world_b_path: str | None
    fingerprint: str
    budgets: tuple[int, ...]
    a: World = dataclasses.field(repr=False, compare=False)
    b: World = dataclasses.field(repr=False, compare=False)


@dataclass(frozen=True)
class ChangeStudy:
    """A change config's own part, as the study's runs and tables read it: its [change]
    section and its pairs."""

    section: ChangeConfig
    pairs: tuple[ChangePair, ...]


@dataclass(frozen=True, order=True)
class Variant:
    """A replay strategy, learning.familiarity and the O_ij rule at the change."""

    strategy: str
    familiarity: bool
    inhibitor: str

    @property
    def label(self) -> str:
        return (f"{self.strategy}" + (" + familiarity" if self.familiarity else "")
                + (", O_ij recomputed" if self.inhibitor == "recompute" else ""))


@dataclass(frozen=True)
class ChangeUnit:
    """One stored result: a change (and its pair's fingerprint), a variant, the world's
    budget and the trial index."""

    change: str
    fingerprint: str
    strategy: str
    familiarity: bool
    inhibitor: str
    budget: int
    trial: int

    @property
    def name(self) -> str:
        return (f"{self.change}-{self.fingerprint}_{self.strategy}_"
                f"{'familiarity' if self.familiarity else 'plain'}_{self.inhibitor}_"
                f"{self.budget}_{self.trial}")

    @property
    def variant(self) -> Variant:
        return Variant(self.strategy, self.familiarity, self.inhibitor)


PATH_MATRIX_FREE = ("none", "experience")
"""Strategies that replay no path matrix: O_ij at the change changes only what is counted."""


def variants(section: ChangeConfig) -> list[Variant]:
    """Every variant the section asks for, in order: each strategy (config order; empty:
    every strategy), each familiarity, each O_ij rule, without the repeats that change
    nothing ('none' at the first familiarity and rule listed, 'experience' at the first
    rule)."""
    found: dict[Variant, None] = {}
    for strategy in section.strategies or list(STRATEGIES):
        for familiarity in section.familiarity:
            for inhibitor in section.inhibitor:
                found[Variant(
                    strategy, section.familiarity[0] if strategy == "none" else familiarity,
                    section.inhibitor[0] if strategy in PATH_MATRIX_FREE else inhibitor)] = None
    return list(found)


def variant_config(cfg: Config, variant: Variant) -> Config:
    """The config a variant's trials run with."""
    return cfg.replace("replay", strategy=variant.strategy, strategies=[]).replace(
        "learning", familiarity=variant.familiarity)


def plan_units(cfg: Config, study: ChangeStudy) -> list[ChangeUnit]:
    """Every unit, in order: pair, variant, budget ('none': 0 only; the others: each budget
    above 0), trial."""
    units = []
    for pair in study.pairs:
        for v in variants(study.section):
            budgets = [0] if v.strategy == "none" else [b for b in pair.budgets if b > 0]
            units += [ChangeUnit(pair.name, pair.fingerprint, v.strategy, v.familiarity,
                                 v.inhibitor, b, t)
                      for b in budgets for t in range(cfg.protocol.trials)]
    return units


def identity(cfg: Config, study: ChangeStudy) -> dict:
    """What a stored unit must have been run with to be reused: the config but the keys a
    unit's name holds or that only grow the study (worlds, budgets, trials, the variants),
    and the episodes before and after the change."""
    config = cfg.to_dict()
    for section, key in (("protocol", "trials"), ("protocol", "worlds"), ("protocol", "budgets"),
                         ("replay", "strategy"), ("replay", "strategies"),
                         ("learning", "familiarity")):
        config[section].pop(key)
    keys = ("before", "after", "starts_before", "starts_after")
    return {"config": config,
            "change": {k: getattr(study.section, k) for k in keys}}


IDENTITY_DEFAULTS = identity(Config(), ChangeStudy(ChangeConfig(), ()))
"""The identity of the defaults: a key a store lacks matches when this run holds its default."""


def load_study(path: str | Path, overrides: list = ()) -> tuple[Config, ChangeStudy]:
    """The experiment config and its [change] section from one reading of the file,
    ``overrides`` as load_config's (``--set change.key=value`` sets [change]); then every
    pair loaded and checked (:func:`check_pairs`): bad input is refused here, before
    anything is written."""
    cfg, section = load_study_config(path, overrides, "change")
    source = str(config_file(path))
    pairs = tuple(check_pairs(cfg, section, source))
    if section.worlds:  # by their files, as protocol.worlds: the same from any folder
        section = dataclasses.replace(section, worlds=[p.world_b_path for p in pairs])
    return cfg, ChangeStudy(section, pairs)


def _schedule_checks(cfg: Config, section: ChangeConfig, source: str) -> None:
    total = section.before + section.after
    if section.before < 1:
        raise ConfigError(f"{source}: change.before: the change after episode "
                          f"{section.before} lies outside the trial's {total} episodes (at "
                          "least one episode before it, on A, and one after it, on B)")
    if section.after < 1:
        raise ConfigError(f"{source}: change.after: the change after episode "
                          f"{section.before} lies outside the trial's {total} episodes (at "
                          "least one episode after it, on B)")
    for key in ("starts_before", "starts_after", "familiarity", "inhibitor"):
        values = getattr(section, key)
        if not values:
            raise ConfigError(f"{source}: change.{key}: must list at least one value")
    if cfg.protocol.kind != "trials":
        raise ConfigError(f"{source}: protocol.kind: a change study runs trials, not "
                          f"{cfg.protocol.kind!r}")
    if not cfg.protocol.worlds:
        raise ConfigError(f"{source}: protocol.worlds: must list at least one world A")
    if section.worlds and len(section.worlds) != len(cfg.protocol.worlds):
        raise ConfigError(f"{source}: change.worlds: {len(section.worlds)} worlds after the "
                          f"change for {len(cfg.protocol.worlds)} of protocol.worlds (one "
                          "each, in order)")
    if section.worlds and (section.add_walls or section.remove_walls):
        raise ConfigError(f"{source}: change.add_walls, change.remove_walls: B is either a "
                          "world of change.worlds or A with these walls, not both")
    if not section.worlds and not (section.add_walls or section.remove_walls):
        raise ConfigError(f"{source}: change.worlds: no change: list the worlds after it, or "
                          "walls in change.add_walls or change.remove_walls")
    replaying = [v.strategy for v in variants(section) if v.strategy != "none"]
    if replaying and not any(b > 0 for b in cfg.protocol.budgets):
        raise ConfigError(f"{source}: protocol.budgets: {replaying[0]} replays at the budgets "
                          f"above 0, and {cfg.protocol.budgets} has none")
    for v in variants(section):
        try:
            variant_config(cfg, v)
        except ConfigError as err:
            raise ConfigError(f"{source}: change.strategies, change.familiarity: the variant "
                              f"{v.label}: {str(err).removeprefix('<replace>: ')}") from None


def check_pairs(cfg: Config, section: ChangeConfig, source: str) -> list[ChangePair]:
    """Every change pair of the config, each A and B loaded and validated for the
    config's robot (every start reaches the goal), refusing with a one-line ConfigError or
    WorldError: a change outside the trial (before or after 0), B in which a start cannot
    reach the goal, a pair with different arenas (or goals, or wall thickness) or no
    change, starts a world lacks, a cap below a start's optimum in B, repeated names."""
    _schedule_checks(cfg, section, source)
    footprint, step = footprint_of(cfg.robot), cfg.robot.step
    pairs: list[ChangePair] = []
    beside = Path(source).parent
    for i, path in enumerate(cfg.protocol.worlds):
        found = _file(path, None, f"{source}: protocol.worlds[{i}]")
        path = path if Path(path).is_file() else str(found.resolve())  # as validate names it
        a = load_world(found, defaults=cfg.world, footprint=footprint, step=step)
        where = f"{source}: change.worlds[{i}]" if section.worlds else (
            f"{source}: change.add_walls, change.remove_walls")
        b_path, made = None, "" if section.worlds else f"{a.name} with them: "
        try:
            if section.worlds:
                b_path = str(_file(section.worlds[i], beside, where).resolve())
                b = load_world(b_path, defaults=cfg.world, footprint=footprint, step=step)
            else:
                b = changed_world(a, section.add_walls, section.remove_walls, f"{a.name}-changed")
                validate(b, footprint, step, max_nodes=cfg.world.planner_nodes)
            check_pair(a, b)
        except ConfigError:
            raise
        except PcnavError as err:
            raise ConfigError(f"{where}: {made}{err}") from None
        _check_starts(cfg, section, a, b, where, source)
        names = {p.name for p in pairs} | {p.a.name for p in pairs}
        if b.name == a.name or b.name in names:
            raise ConfigError(f"{where}: the world after the change is named {b.name!r}, as "
                              "another world of the study: a change is known by its B's name")
        cells = 0 if cfg.protocol.budget_scale == "fixed" else len(
            PlaceCells.for_world(cfg.place_cells, a))
        digest = hashlib.sha256((world_fingerprint(a) + world_fingerprint(b)).encode())
        pairs.append(ChangePair(b.name, path, b_path, digest.hexdigest()[:8],
                                tuple(world_budget(cfg.protocol, x, cells)
                                      for x in cfg.protocol.budgets), a, b))
    return pairs


def _file(name: str, beside: Path | None, where: str) -> Path:
    """The world file ``name`` names: beside the config file, else (a --set value) in the
    working folder, else a bundled world."""
    path = world_file(name, beside)
    if not path.is_file() and beside is not None:
        path = world_file(name)
    if not path.is_file():
        raise ConfigError(f"{where}: {name}: no such file, nor a bundled world (pcnav list)")
    return path


def _check_starts(cfg: Config, section: ChangeConfig, a: World, b: World, where: str,
                  source: str) -> None:
    """The starts the schedule uses exist, and B's caps hold their optima."""
    for key, world in (("starts_before", a), ("starts_after", b)):
        bad = [k for k in getattr(section, key) if k > len(world.starts)]
        if bad:
            raise ConfigError(f"{source}: change.{key}: start {bad[0]}, but {world.name} has "
                              f"{len(world.starts)} starts")
    protocol = cfg.protocol
    for k in sorted(set(section.starts_after)):
        m = min_actions(b, b.starts[k - 1], footprint_of(cfg.robot), cfg.robot.step)
        cap = episode_cap(protocol, m) if protocol.cap_per_optimum > 0 else protocol.max_actions
        if cap < m:
            raise ConfigError(f"{where}: protocol.max_actions: the cap of {cap} actions is "
                              f"below the {m} actions of {b.name}'s start {k} (every episode "
                              "from it would be capped)")
