"""Worlds that change after learning (``pcnav change``; docs/model.md section 6.3,
docs/studies/change.md): detours and shortcuts, replay strategy by strategy.

A change config is an ordinary experiment config whose ``protocol.worlds`` are the
worlds A a trial learns in, with a ``[change]`` section (pcnav.studies.change_config:
the worlds B they become, or walls to add or remove; the episodes before and after the
change; the variants), read together in one reading of the file and checked whole
before anything is written. Every unit is one change trial
(pcnav.experiment.change.run_change_trial) of a pair, a variant (replay strategy,
learning.familiarity, O_ij kept or recomputed at the change), a budget and a trial
index, seeded like any trial (pcnav.experiment.trial.trial_seed of A's name, the budget
and the index: every variant of one index shares its first episode). The units run on
the sweeps' backend (local workers or Dask) and are stored whole in
``OUT/units.sqlite`` as they end (pcnav.experiment.units): rerunning runs only the
missing ones, and any split of the work gives the same results. Then, from the store
(pcnav.studies.change_report): ``change.csv`` (one row per episode after the change),
``change.md`` and ``figures/change.png``.

The study keeps the study contract (:data:`CHANGE`, pcnav.studies.contract); it has no
variant sweeps of its own, only its units.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field

from pcnav.config import Config, from_dict
from pcnav.experiment.backend import Job
from pcnav.experiment.change import cycled, run_change_trial
from pcnav.experiment.trial import Session
from pcnav.experiment.units import UnitPlan, UnitResult
from pcnav.sim.change_pairs import changed_world
from pcnav.sim.world import World
from pcnav.studies.change_config import (
    IDENTITY_DEFAULTS,
    ChangeConfig,
    ChangeStudy,
    ChangeUnit,
    identity,
    load_study,
    plan_units,
    variant_config,
)
from pcnav.studies.change_report import COLUMNS, change_figure, change_markdown, change_rows
from pcnav.studies.contract import Study, StudyFolder, StudyUnits


@dataclass(frozen=True)
class UnitRun:
    """One unit as a worker runs it."""

    unit: ChangeUnit

    @property
    def name(self) -> str:
        return self.unit.name


@dataclass
class ChangeWorker:
    """A worker's state: the config, its [change] section, each pair's worlds (name ->
    ``{"world": A's file, "after": B's file or None}``), the config's Session and one per
    variant sharing its worlds, place cells, plans and simulators."""

    cfg: Config
    section: ChangeConfig
    pairs: dict[str, dict]
    session: Session
    sessions: dict = field(default_factory=dict)
    worlds: dict[str, World] = field(default_factory=dict)

    def variant_session(self, unit: ChangeUnit) -> Session:
        """The Session of a unit's variant: the config's, with replay.strategy and
        learning.familiarity set (neither changes a world, its cells, plans or scene)."""
        key = (unit.strategy, unit.familiarity)
        if key not in self.sessions:
            session = copy.copy(self.session)
            session.cfg = variant_config(self.cfg, unit.variant)
            self.sessions[key] = session
        return self.sessions[key]

    def world_b(self, change: str) -> World:
        """The world after the change ``change``: its file's, or A with the config's walls."""
        if change not in self.worlds:
            pair = self.pairs[change]
            if pair["after"] is not None:
                self.worlds[change] = self.session.world(pair["after"])
            else:
                a = self.session.world(pair["world"])
                self.worlds[change] = changed_world(a, self.section.add_walls,
                                                    self.section.remove_walls, change)
        return self.worlds[change]


def _new_worker(payload: dict) -> ChangeWorker:
    cfg = from_dict(payload["config"], "<worker>")
    return ChangeWorker(cfg, ChangeConfig(**payload["change"]), payload["pairs"], Session(cfg))


def run_unit(worker: ChangeWorker, spec: UnitRun) -> UnitResult:
    """Run one change trial."""
    unit, section = spec.unit, worker.section
    result = run_change_trial(
        worker.variant_session(unit), worker.pairs[unit.change]["world"],
        worker.world_b(unit.change), unit.budget, unit.trial,
        before=cycled(section.starts_before, section.before),
        after=cycled(section.starts_after, section.after), inhibitor=unit.inhibitor)
    return UnitResult(unit.name, dataclasses.asdict(unit), result)


def unit_identity(folder: StudyFolder) -> tuple[dict, dict]:
    return identity(folder.cfg, folder.section), IDENTITY_DEFAULTS


def plan(folder: StudyFolder, session: Session) -> UnitPlan:
    """Every unit of the study, on the worlds ``session`` (the config's, validated) loaded."""
    study: ChangeStudy = folder.section
    cfg = session.cfg
    pairs = {p.name: {"world": p.world_path, "after": p.world_b_path} for p in study.pairs}
    specs = [UnitRun(u) for u in plan_units(cfg, study)]
    job = Job(_new_worker, run_unit, {"config": cfg.to_dict(), "pairs": pairs,
                                      "change": dataclasses.asdict(study.section)})
    return UnitPlan(specs, job, ChangeWorker(cfg, study.section, pairs, session))


CHANGE = Study(
    "change", "changes", COLUMNS, variants_of=lambda cfg: [], configure=lambda cfg, v: cfg,
    rows=change_rows, markdown=change_markdown, figure=change_figure, load=load_study,
    units=StudyUnits(unit_identity, plan, what="change"), figure_folder="figures")
"""The change study, as the study contract has it: no variant sweeps, only its units."""
