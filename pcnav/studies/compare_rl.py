"""Replay against deep RL: pcnav's learner and MaskablePPO on the same mazes, robot, starts
and scoring (``pcnav compare-rl``; docs/model.md section 9.5).

A compare-rl config is an ordinary experiment config with one replay budget and an
``[rl]`` section (:class:`RLConfig`), read together in one reading of the file. Per maze
of ``protocol.worlds`` the study runs:

- ``pcnav``: the paper's protocol, one ordinary resumable sweep into ``OUT/pcnav/``;
  each of its trials is then rerun phase by phase (checked against the store) for its
  CPU time (``time.process_time``) online and in replay;
- ``same-experience``: for start k = 2, 3, 4 and seed s, PPO trained on exactly as many
  env steps from starts 1..k-1, in order, as pcnav's trial s spent in its episodes
  1..k-1 (PPO is on-policy: it collects its own transitions under that budget), then
  scored from start k;
- ``random-start`` (and ``fixed-start``, from each start k of ``rl.fixed_starts``): PPO
  trained from random starts, scored from every start 2-4 (from start k) every
  ``rl.eval_every`` env steps up to ``rl.steps``; stopped once the median extra step
  ratio is <= 0.5 at every start it is scored from.

Scoring: ``rl.eval_episodes`` episodes from the start, actions drawn from the policy (as
pcnav's learner draws its own), capped at ``protocol.max_actions``; extra step ratio
A / M - 1 with M the planner's optimal actions (episodes.csv's). The study keeps the
study contract (:data:`COMPARE_RL`, pcnav.studies.contract): each unit (maze, protocol,
start, seed; the reruns included) runs on the sweeps' backend and is stored whole in
``OUT/units.sqlite`` when it ends (pcnav.experiment.units); rerunning skips the stored
ones. Every seed derives from ``protocol.seed`` (pcnav.studies.compare_rl_units). Then
``compare_rl.csv``, ``compare_rl.md`` and ``compare_rl.png``
(pcnav.studies.compare_rl_report).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from pcnav.config import Config, from_dict
from pcnav.errors import PcnavError
from pcnav.experiment.backend import Job
from pcnav.experiment.store import ResultStore
from pcnav.experiment.trial import Session, TrialRun
from pcnav.experiment.units import UnitPlan, UnitResult
from pcnav.studies.compare_rl_report import COLUMNS, compare_markdown, compare_rows, plot_compare_rl
from pcnav.studies.compare_rl_units import (
    CRITERIA,
    IDENTITY_DEFAULTS,
    RLConfig,
    Unit,
    identity,
    load_study,
    plan_units,
    unit_seeds,
)
from pcnav.studies.contract import Study, StudyFolder, StudyUnits

RL_EXTRA = "the rl extra: pip install torch==2.13.0, then pip install 'pcnav[rl]'"


# --- the units ---------------------------------------------------------------------------

def pcnav_unit(session: Session, world_path: str, budget: int, trial: int,
               stored_actions: list[int]) -> dict:
    """Rerun pcnav's trial phase by phase: its CPU time online and in replay (s)."""
    run = TrialRun(session, world_path, budget, trial)
    result = {"actions": [], "online_cpu": [], "replay_cpu": [], "replay_events": []}
    for k in range(len(run.world.starts)):
        t0 = time.process_time()
        record = run.episode(k)
        result["online_cpu"].append(time.process_time() - t0)
        if record["actions"] != stored_actions[k]:
            raise PcnavError(f"{run.world.name} trial {trial} episode {k + 1}: the rerun took "
                             f"{record['actions']} actions, the store {stored_actions[k]}")
        result["actions"].append(record["actions"])
        if k < len(run.world.starts) - 1:
            t0 = time.process_time()
            stats = run.replay()
            result["replay_cpu"].append(time.process_time() - t0)
            result["replay_events"].append(stats.events)
    return result


def ppo_unit(cfg: Config, rl: RLConfig, world_path: str, unit: Unit, optimal: list[int],
             pcnav_actions: list[int] | None = None) -> dict:
    """Train and score one PPO unit (protocol (a): ``pcnav_actions`` are the paired
    trial's actions per episode)."""
    from pcnav.studies import rl_agent

    seeds = unit_seeds(cfg, unit)
    model_seeds, score_seed = seeds.spawn(2)
    rng = np.random.default_rng(score_seed)
    envs = [rl_agent.make_env(world_path, cfg) for _ in range(rl.eval_episodes)]
    model = None

    def scored(model, start: int) -> list[float]:
        actions = rl_agent.score(rl_agent.ppo_probabilities(model), envs, start, rng)
        return rl_agent.extra_step_ratios(actions, optimal[start - 1])

    try:
        if unit.protocol == "same-experience":
            segments = [(j + 1, pcnav_actions[j]) for j in range(unit.start - 1)]
            budget = sum(steps for _, steps in segments)
            model = rl_agent.new_ppo(world_path, cfg, rl.n_envs, rl_agent.rollout_length(
                budget, rl.n_envs, rl.n_steps), model_seeds, segments)
            model.learn_more(budget)
            return {"budget": budget, **rl_agent.learning_cost(model),
                    "ratios": scored(model, unit.start)}
        starts = [unit.start] if unit.start else list(range(2, len(optimal) + 1))
        segments = [(unit.start, 1)] if unit.start else None
        model = rl_agent.new_ppo(world_path, cfg, rl.n_envs, rl.n_steps, model_seeds, segments)
        curve = []
        while model.num_timesteps < rl.steps:
            model.learn_more(min(rl.eval_every, rl.steps - model.num_timesteps))
            t0 = time.process_time()
            ratios = {str(k): scored(model, k) for k in starts}
            curve.append({**rl_agent.learning_cost(model), "ratios": ratios,
                          "score_cpu": time.process_time() - t0})
            if all(np.median(r) <= CRITERIA[-1] for r in ratios.values()):
                break
        return {"curve": curve}
    finally:
        for env in envs:
            env.close()
        if model is not None:
            model.env.close()


@dataclass(frozen=True)
class UnitRun:
    """One unit as a worker runs it: the unit, its maze's file and the paired pcnav
    trial's actions per episode."""

    unit: Unit
    world_path: str
    pcnav_actions: tuple[int, ...]

    @property
    def name(self) -> str:
        return self.unit.name


@dataclass
class UnitWorker:
    """A worker's state: the config, the [rl] section and a Session of the config."""

    cfg: Config
    rl: RLConfig
    session: Session


def _new_worker(payload: dict) -> UnitWorker:
    cfg = from_dict(payload["config"], "<worker>")
    return UnitWorker(cfg, RLConfig(**payload["rl"]), Session(cfg))


def run_unit(worker: UnitWorker, spec: UnitRun) -> UnitResult:
    """Run one unit (pcnav's rerun, or a PPO unit)."""
    unit, cfg, session = spec.unit, worker.cfg, worker.session
    actions = list(spec.pcnav_actions)
    if unit.protocol == "pcnav":
        result = pcnav_unit(session, spec.world_path, cfg.protocol.budgets[0], unit.seed, actions)
    else:
        result = ppo_unit(cfg, worker.rl, spec.world_path, unit,
                          session.optimal_actions(spec.world_path), actions)
    return UnitResult(unit.name, dataclasses.asdict(unit), result)


def require_rl_extra() -> None:
    """Fail before any work when the rl extra is not installed."""
    try:
        from pcnav.studies import rl_agent  # noqa: F401
    except ImportError as err:
        raise PcnavError(f"pcnav compare-rl needs {RL_EXTRA} ({err})") from None


def unit_identity(folder: StudyFolder) -> tuple[dict, dict]:
    return identity(folder.cfg, folder.section), IDENTITY_DEFAULTS


def plan(folder: StudyFolder, session: Session) -> UnitPlan:
    """Every unit of the study, each paired with pcnav's stored trial of its seed."""
    cfg, rl = session.cfg, folder.section
    paths = {session.world(p).name: p for p in cfg.protocol.worlds}
    actions = pcnav_actions(folder)
    units = plan_units(cfg, rl, {m: len(session.world(p).starts) for m, p in paths.items()})
    specs = [UnitRun(u, paths[u.maze], tuple(actions[u.maze, u.seed])) for u in units]
    job = Job(_new_worker, run_unit, {"config": cfg.to_dict(), "rl": dataclasses.asdict(rl)})
    return UnitPlan(specs, job, UnitWorker(cfg, rl, session))


def pcnav_actions(folder: StudyFolder) -> dict[tuple[str, int], list[int]]:
    """(maze, trial) -> pcnav's actions per episode, from the sweep's store."""
    with ResultStore.read(folder.path / "pcnav" / "results.sqlite") as store:
        rows = store.episode_rows()
    actions: dict[tuple[str, int], list[int]] = {}
    for row in rows:
        actions.setdefault((row["world"], row["trial"]), []).append(int(row["actions"]))
    return actions


COMPARE_RL = Study(
    "compare_rl", "sweeps", COLUMNS, variants_of=lambda cfg: ["pcnav"],
    configure=lambda cfg, variant: cfg, rows=compare_rows, markdown=compare_markdown,
    plot=plot_compare_rl, panel=(4.6, 4.4), load=load_study,
    units=StudyUnits(unit_identity, plan, require_rl_extra, "compare-rl"), panels="maze",
    shared_axes=True, figure_legend=True)
"""compare-rl, as the study contract has it: one variant (pcnav's sweep) and its units."""
