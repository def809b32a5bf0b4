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
the stored ones. Every seed derives from ``protocol.seed`` (:func:`unit_seeds`). Then
``compare_rl.csv``, ``compare_rl.md`` and ``compare_rl.png`` (pcnav.studies.compare_rl_report).
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import signal
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcnav.bundled import config_file
from pcnav.config import (
    Config,
    from_dict,
    load_config,
    param,
    parse_override,
    section_from_dict,
    study_section,
)
from pcnav.errors import ConfigError, PcnavError, critical_section
from pcnav.experiment.store import ResultStore
from pcnav.experiment.sweep import run_sweep, validate
from pcnav.experiment.trial import Session, TrialRun
from pcnav.files import atomic_path, tomllib
from pcnav.report.progress import advance, progress_bar

PROTOCOLS = ("pcnav", "same-experience", "random-start", "fixed-start")
"""The units' protocols, in the table's order."""

CRITERIA = (1.0, 0.5)
"""The extra step ratios whose env steps protocol (b) reports; the last one stops a run."""

RL_EXTRA = "the rl extra: pip install torch==2.13.0, then pip install 'pcnav[rl]'"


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


def _init_worker(config: dict, rl: dict) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops its workers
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


# --- the store of units -------------------------------------------------------------------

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


def run_compare_rl(cfg: Config, rl: RLConfig, out_dir: str | Path, *, source: str = "<config>",
                   workers: int = 1, progress: bool = True) -> list[Path]:
    """Run (or resume) the pcnav sweep and every PPO unit, then write the table and figure."""
    try:
        from pcnav.studies import rl_agent  # noqa: F401  (fails early without the extra)
    except ImportError as err:
        raise PcnavError(f"pcnav compare-rl needs {RL_EXTRA} ({err})") from None
    out_dir = Path(out_dir)
    session = validate(cfg, source)
    ident = identity(cfg, rl)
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
                               initargs=(cfg.to_dict(), dataclasses.asdict(rl)))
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
