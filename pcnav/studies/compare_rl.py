"""Replay against deep RL: pcnav's learner and MaskablePPO on the same mazes, robot, starts
and scoring (``pcnav compare-rl``; docs/model.md section 9.5).

A compare-rl config is an ordinary experiment config with one replay budget and an
``[rl]`` section (:class:`RLConfig`). Per maze of ``protocol.worlds`` the study runs:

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
A / M - 1 with M the planner's optimal actions (episodes.csv's). Each unit (maze,
protocol, start, seed) is stored whole in ``OUT/units/`` when it ends; rerunning skips
the stored ones. Every seed derives from ``protocol.seed`` (pcnav.studies.compare_rl_units). Then
``compare_rl.csv``, ``compare_rl.md`` and ``compare_rl.png`` (pcnav.studies.compare_rl_report).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from pcnav.config import Config, from_dict
from pcnav.errors import PcnavError
from pcnav.experiment.backend import die_with_parent
from pcnav.experiment.folder import output_folder
from pcnav.experiment.store import ResultStore
from pcnav.experiment.sweep import run_sweep, validate
from pcnav.experiment.trial import Session, TrialRun
from pcnav.report.progress import advance, progress_bar
from pcnav.studies.compare_rl_units import (
    CRITERIA,
    RLConfig,
    Unit,
    identity,
    plan_units,
    store_unit,
    stored_units,
    unit_seeds,
)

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


_worker: dict = {}


def _init_worker(config: dict, rl: dict, parent: int) -> None:
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops its workers
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    _worker["cfg"], _worker["rl"] = from_dict(config, "<worker>"), RLConfig(**rl)
    _worker["session"] = Session(_worker["cfg"])


def run_unit(cfg: Config, rl: RLConfig, session: Session, unit: Unit, world_path: str,
             pcnav_actions: list[int]) -> dict:
    optimal = session.optimal_actions(world_path)
    if unit.protocol == "pcnav":
        return pcnav_unit(session, world_path, cfg.protocol.budgets[0], unit.seed,
                          pcnav_actions)
    return ppo_unit(cfg, rl, world_path, unit, optimal, pcnav_actions)


def _run_in_worker(unit: Unit, world_path: str, pcnav_actions: list[int]) -> tuple[Unit, dict]:
    return unit, run_unit(_worker["cfg"], _worker["rl"], _worker["session"], unit, world_path,
                          pcnav_actions)


def run_compare_rl(cfg: Config, rl: RLConfig, out_dir: str | Path, *, source: str = "<config>",
                   workers: int = 1, progress: bool = True) -> list[Path]:
    """Run (or resume) the pcnav sweep and every PPO unit, then write the table and figure."""
    try:
        from pcnav.studies import rl_agent  # noqa: F401  (fails early without the extra)
    except ImportError as err:
        raise PcnavError(f"pcnav compare-rl needs {RL_EXTRA} ({err})") from None
    out_dir = Path(out_dir)
    session = validate(cfg, source)
    cfg = session.cfg  # the worlds by their files
    ident = identity(cfg, rl)
    with output_folder(out_dir, study=True):  # pcnav's folder, or refused before any work
        if (out_dir / "units").is_dir():
            stored_units(out_dir, ident)  # a folder of another config stops before any work
        run_sweep(cfg, out_dir / "pcnav", source=source, workers=workers, figures=False,
                  progress=progress)
        paths = {session.world(p).name: p for p in cfg.protocol.worlds}
        actions = pcnav_actions(out_dir)
        units = plan_units(cfg, rl, {m: len(session.world(p).starts) for m, p in paths.items()})
        (out_dir / "units").mkdir(exist_ok=True)
        done = stored_units(out_dir, ident)
        todo = [u for u in units if u.name not in done]
        print(f"{len(todo)} of {len(units)} compare-rl units to run; results in {out_dir}",
              flush=True)
        jobs = [(u, paths[u.maze], actions[u.maze, u.seed]) for u in todo]
        try:
            with progress_bar(len(units), "unit", initial=len(units) - len(todo),
                              enabled=progress) as bar:
                for unit, result in _results(cfg, rl, session, jobs, workers):
                    store_unit(out_dir, unit, ident, result)
                    advance(bar)
        finally:
            session.close()
        from pcnav.studies.compare_rl_report import write_compare_rl

        return write_compare_rl(out_dir, cfg, rl)


def _results(cfg: Config, rl: RLConfig, session: Session, jobs: list, workers: int):
    """(unit, result) of every job as it ends: in this process, or on ``workers`` processes."""
    if workers == 1 or len(jobs) < 2:
        for job in jobs:
            yield job[0], run_unit(cfg, rl, session, *job)
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               initargs=(cfg.to_dict(), dataclasses.asdict(rl), os.getpid()))
    try:
        for future in as_completed([pool.submit(_run_in_worker, *job) for job in jobs]):
            yield future.result()
    except BaseException:  # stopped: end the units in flight; they rerun on resume
        for process in list((pool._processes or {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def pcnav_actions(out_dir: Path) -> dict[tuple[str, int], list[int]]:
    """(maze, trial) -> pcnav's actions per episode, from the sweep's store."""
    with ResultStore.read(out_dir / "pcnav" / "results.sqlite") as store:
        rows = store.episode_rows()
    actions: dict[tuple[str, int], list[int]] = {}
    for row in rows:
        actions.setdefault((row["world"], row["trial"]), []).append(int(row["actions"]))
    return actions
