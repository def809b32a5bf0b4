"""Sweeps: every trial of a config (worlds x budgets x trials), run locally or on Dask.

The parent process plans the trials, skips those already in ``results.sqlite``, hands
the rest to workers (:mod:`pcnav.experiment.backend`: a process pool of ``workers``
processes, each with its own ``Session`` and so its own PyBullet clients; or a Dask
cluster) and stores each
``TrialResult`` as it comes back: the parent is the single writer, and every trial is
one transaction. A trial's result depends only on the config and the trial's
identity (:func:`pcnav.experiment.trial.trial_seed`), never on the worker that ran it
or the order of completion, so any split of the work gives the same results.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Sequence
from contextlib import closing
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import IO, Any

import numpy as np
from scipy.spatial import cKDTree

from pcnav.config import PAPER_PLACE_CELLS, Config, cap_text, footprint_sight, world_file
from pcnav.config.rules import INT64_MAX
from pcnav.core.place_cells import uncovered_spot, uniform_shape
from pcnav.errors import ConfigError, critical_section
from pcnav.experiment.backend import Backend, TrialSpec
from pcnav.experiment.folder import check_out_dir, output_folder, results_folder_lock
from pcnav.experiment.records import write_episodes_csv, write_run_config
from pcnav.experiment.store import ResultStore
from pcnav.experiment.trial import Session
from pcnav.files import check_input_file
from pcnav.report.progress import advance, progress_bar, redraw_interval
from pcnav.report.tables import format_budget, summary_line, table_name, write_table1
from pcnav.sim.localization import check_scanner_range


def validate(cfg: Config, source: str = "<config>") -> Session:
    """Check what the config file cannot check alone; returns a Session with every world
    loaded (and its place cells and optimal actions computed). The session's config
    names every world by its file: a bundled world's name (``M104``, or the default
    ``worlds/M104.toml`` run outside the repository) by the bundled file.

    Raises ConfigError / WorldError naming ``source`` or the world file: an empty world
    or budget list, a repeated budget or world name, a world file that is missing or
    does not load, a place-cell file that is not a regular file of bounded size, place
    cells that cover no part of the arena, an episode cap (protocol.max_actions, or
    protocol.cap_per_optimum's) below a start's optimum, budgets that a world's place
    cells scale (protocol.budget_scale) to the same number of events or past 64 bits, a
    scanner that cannot see a wall from somewhere in a world.
    """
    protocol = cfg.protocol
    if not protocol.worlds:
        raise ConfigError(f"{source}: protocol.worlds: must list at least one world")
    if not protocol.budgets:
        raise ConfigError(f"{source}: protocol.budgets: must list at least one budget")
    if len(set(protocol.budgets)) != len(protocol.budgets):
        raise ConfigError(f"{source}: protocol.budgets: repeated budget in {protocol.budgets}")
    planned = len(protocol.worlds) * len(protocol.budgets) * protocol.trials
    if planned > MAX_TRIALS:
        raise ConfigError(f"{source}: protocol.trials: {protocol.trials:g} trials per world and "
                          f"budget make {planned:.3g} trials, more than a sweep plans "
                          f"({MAX_TRIALS:,})")
    worlds = []
    for i, path in enumerate(protocol.worlds):
        if not world_file(path).is_file():
            raise ConfigError(f"{source}: protocol.worlds[{i}]: {path}: no such file, nor a "
                              "bundled world (pcnav list)")
        worlds.append(str(world_file(path).resolve()) if not Path(path).is_file() else path)
    cfg = replace(cfg, protocol=replace(protocol, worlds=worlds))
    session = Session(cfg)
    names: dict[str, str] = {}
    for path in worlds:
        world = session.world(path)
        if world.name in names:
            raise ConfigError(f"{source}: protocol.worlds: {names[world.name]} and {path} "
                              f"are both named {world.name!r}")
        names[world.name] = path
        _check_cells(cfg, world, source, partial(session.cells, path))
        if cfg.robot.localization == "scan_match":
            check_scanner_range(world, cfg.scanner, f"{source}: ")
        _check_caps(cfg, session, path, source)
        _check_budgets(cfg, session, path, source)
    return session


def _check_caps(cfg: Config, session: Session, path: str, source: str) -> None:
    """Every start's cap (Session.caps) is at least its optimum."""
    protocol, world = cfg.protocol, session.world(path)
    short = [(m, k, cap) for k, (m, cap) in enumerate(zip(session.optimal_actions(path),
                                                           session.caps(path), strict=True))
             if cap < m]
    if not short:
        return
    optimum, k, cap = max(short)
    if protocol.cap_per_optimum <= 0.0:
        raise ConfigError(f"{source}: protocol.max_actions: {protocol.max_actions} is "
                          f"below the {optimum} actions of {world.name}'s farthest start "
                          "(every episode from it would be capped)")
    raise ConfigError(f"{source}: protocol.max_actions, protocol.cap_per_optimum: the cap of "
                      f"{cap} actions ({cap_text(protocol)}) is below the {optimum} actions "
                      f"of {world.name}'s start {k + 1} (every episode from it would be capped)")


def _check_budgets(cfg: Config, session: Session, path: str, source: str) -> None:
    """The world's budgets (Session.budgets) are distinct and fit in 64 bits."""
    protocol = cfg.protocol
    if protocol.budget_scale == "fixed":
        return
    budgets, world = session.budgets(path), session.world(path)
    scaled = (f"{len(session.cells(path)):,} place cells (protocol.budget_scale = "
              f"'place_cells': x {len(session.cells(path))}/{PAPER_PLACE_CELLS})")
    for listed, budget in zip(protocol.budgets, budgets, strict=True):
        if budget > INT64_MAX:
            raise ConfigError(f"{source}: protocol.budgets, protocol.budget_scale: "
                              f"{format_budget(listed)} makes {float(budget):g} events on "
                              f"{world.name}'s {scaled}, more than 64 bits hold (at most "
                              "2**63 - 1)")
    if len(set(budgets)) != len(budgets):
        same = [format_budget(b) for b, e in zip(protocol.budgets, budgets, strict=True)
                if budgets.count(e) > 1]
        raise ConfigError(f"{source}: protocol.budgets, protocol.budget_scale: "
                          f"{' and '.join(same)} make the same number of events on "
                          f"{world.name}'s {scaled}")


def _check_cells(cfg: Config, world: Any, source: str, cells: Any) -> None:
    """The world's place-cell file (if any) is a regular file of bounded size, some
    cell's field reaches into the arena, the path matrix is of bounded size, and every
    free point of the world lies in some field (pcnav.core.place_cells.uncovered_spot).
    cells(): the world's PlaceCells."""
    layout = cfg.place_cells.layout
    key = f"{source}: place_cells.layout"
    if layout == "uniform" and world.place_cells:
        layout, key = world.place_cells, f"{world.source}: place_cells"
    elif layout != "uniform" and world.source and not Path(layout).is_absolute():
        layout = str(Path(world.source).parent / layout)
    if layout != "uniform":
        check_input_file(layout, key)
    cells = cells()  # the session's PlaceCells, read only after the file's check
    xmin, xmax, ymin, ymax = world.arena
    gap = np.maximum(np.maximum(xmin - cells.centres[:, 0], cells.centres[:, 0] - xmax), 0) ** 2 \
        + np.maximum(np.maximum(ymin - cells.centres[:, 1], cells.centres[:, 1] - ymax), 0) ** 2
    if not np.any(gap < cells.radii ** 2):
        arena = ", ".join(f"{v:g}" for v in world.arena)
        raise ConfigError(f"{key}: {layout}: no place cell's field reaches into the arena "
                          f"[{arena}] of {world.name}")
    tree = cKDTree(cells.centres)  # the path matrix's candidate pairs, counted, not listed
    reach = 2.0 * cells.radii.max() + cfg.robot.step
    pairs = (int(tree.count_neighbors(tree, reach)) - len(cells)) // 2
    columns, rows = uniform_shape(cfg.place_cells, world.arena)
    where = f"{key}: {layout}" if layout != "uniform" else (
        f"{source}: place_cells.columns x rows ({columns} x {rows})")
    if pairs > MAX_CELL_PAIRS:
        raise ConfigError(f"{where}: {len(cells):,} place cells make {pairs:,} pairs of cells "
                          f"within reach of each other, more than a path matrix holds "
                          f"({MAX_CELL_PAIRS:,})")
    spot = uncovered_spot(cells, world, footprint_sight(cfg.place_cells, cfg.robot))
    if spot is not None:
        (x, y), depth = spot
        grid = "" if layout != "uniform" else (
            f", {(xmax - xmin) / max(columns - 1, 1):.3g} m x "
            f"{(ymax - ymin) / max(rows - 1, 1):.3g} m "
            f"apart with fields of {cfg.place_cells.radius:g} m (columns = rows = 0 keep "
            "place_cells.spacing at any arena size)")
        raise ConfigError(f"{where}: the place cells leave free space of {world.name} that no "
                          f"field reaches above its border activation (place_cells.alpha): "
                          f"the largest spot is at ({x:.3f}, {y:.3f}), " + (
                              f"{depth * 1000:.1f} mm beyond every field" if depth > 0 else
                              "where every field lies behind a wall") + grid)


MAX_CELL_PAIRS = 2_000_000
"""The most pairs of place cells within reach of each other (two radii and a step) that
a sweep's path matrix may hold: some 225 times the paper's 560-cell grid (8,862 pairs),
and well inside memory."""

MAX_TRIALS = 10_000_000
"""The most trials one sweep plans (its list of trials is held in memory)."""

REPLAY_EVENTS_PER_SECOND = 25e6
"""The path-matrix replay kernel's rate on one core (benchmarks/replay.py), for the
estimate of :func:`warn_if_long`; the other strategies are slower."""

ONLINE_SECONDS_PER_TRIAL = {"kinematic": 0.05, "dynamic": 10.0}
"""About the least a trial's four online episodes take, by robot.motion (s)."""


def warn_if_long(cfg: Config, workers: int, specs: Sequence[TrialSpec] | None = None) -> float:
    """Print a warning on stderr when the whole sweep would take more than an hour of
    computing even if every trial were fast; returns that estimate (s). specs: the
    planned trials (:func:`plan`, with each world's budgets); None: every world x listed
    budget x trial."""
    p = cfg.protocol
    budgets = ([s.budget for s in specs] if specs is not None
               else [b for _ in p.worlds for b in p.budgets for _ in range(p.trials)])
    if not budgets:
        return 0.0
    seconds = (len(budgets) * ONLINE_SECONDS_PER_TRIAL[cfg.robot.motion]
               + 3 * sum(budgets) / REPLAY_EVENTS_PER_SECOND) / workers
    if seconds > 3600:
        print(f"pcnav: warning: {len(budgets):.3g} trials, up to "
              f"{3 * max(budgets):.3g} replay events each: at least "
              f"{_duration(seconds)} on {workers} worker(s); Ctrl-C stops, rerunning resumes",
              file=sys.stderr)
    return seconds


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("hours", 3600)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.0f} s"


def plan(cfg: Config, session: Session) -> list[TrialSpec]:
    """Every trial of the config, in order: world (config order), budget (the world's,
    Session.budgets, in the order of protocol.budgets), trial index."""
    return [TrialSpec(session.world(path).name, int(budget), trial, path)
            for path in cfg.protocol.worlds
            for budget in session.budgets(path)
            for trial in range(cfg.protocol.trials)]


def budget_note(cfg: Config) -> str:
    """What a table's RB is when the budgets follow each world (protocol.budget_scale),
    after the note's 'RB = replay events between two episodes'; else ''."""
    if cfg.protocol.budget_scale == "fixed":
        return ""
    listed = ", ".join(format_budget(b) for b in cfg.protocol.budgets)
    return (f", each world's own (protocol.budget_scale = 'place_cells': a listed budget x "
            f"the world's place cells / {PAPER_PLACE_CELLS}; listed: {listed})")


# --- the sweep -------------------------------------------------------------------------

@dataclass
class SweepOutputs:
    """Where a sweep's outputs are, and how many trials it ran now (the rest were stored)."""

    out_dir: Path
    database: Path
    episodes_csv: Path
    table_md: Path
    table_csv: Path
    figures: list[Path]
    ran: int
    stored: int


def run_sweep(cfg: Config, out_dir: str | Path, *, source: str = "<config>",
              workers: int | None = None, scheduler: str | None = None,
              figures: bool = True, progress: bool = True,
              stdout: IO[str] | None = None) -> SweepOutputs:
    """Run every trial of ``cfg`` not yet stored in ``out_dir``, then write the outputs.

    Nothing is written before the config, every world and the results folder (if it
    exists) have been checked. Prints one summary line per finished world x budget to
    ``stdout``; the progress bar goes to stderr.
    """
    stdout = stdout or sys.stdout
    out_dir = Path(out_dir)
    session = validate(cfg, source)
    cfg = session.cfg  # the worlds by their files
    check_out_dir(out_dir)
    specs = plan(cfg, session)
    warn_if_long(cfg, workers or (os.cpu_count() or 1), specs)
    backend = Backend(cfg, session, workers, scheduler)
    try:
        with output_folder(out_dir), results_folder_lock(out_dir), \
                ResultStore.open(out_dir / "results.sqlite", cfg.to_dict()) as store:
            for path in cfg.protocol.worlds:
                store.check_world(session.world(path), path, session.cells(path))
            write_run_config(cfg, out_dir)
            stored = store.stored_keys()
            store.verify(stored & {s.key for s in specs})
            todo = [s for s in specs if s.key not in stored]
            left: dict[tuple[str, int], int] = {}
            for spec in todo:
                left[spec.world, spec.budget] = left.get((spec.world, spec.budget), 0) + 1
            for world, budget in dict.fromkeys((s.world, s.budget) for s in specs):
                if (world, budget) not in left:
                    print(_group_line(store, specs, world, budget, session) + " (stored)",
                          file=stdout)
            print(f"{len(todo)} of {len(specs)} trials to run on {backend.describe()}; "
                  f"results in {out_dir}", file=stdout, flush=True)
            config = cfg.to_dict()
            with progress_bar(len(specs), "trial", initial=len(specs) - len(todo),
                              enabled=progress) as bar, \
                    _TrialsInFlight(bar, backend.workers, len(todo),
                                    interval=redraw_interval()) as in_flight:
                with closing(backend.run(todo)) as results:
                    for result in results:
                        with critical_section():  # a trial is stored whole, or not at all
                            store.add_trial(result, config)
                            group = (result.world, result.budget)
                            left[group] -= 1
                            if left[group] == 0:
                                bar.write(_group_line(store, specs, *group, session), file=stdout)
                            in_flight.finished()
            rows = store.episode_rows(s.key for s in specs)
            names = [session.world(p).name for p in cfg.protocol.worlds]
            episodes_csv = write_episodes_csv(rows, out_dir / "episodes.csv")
            experiment = Path(source).stem if Path(source).is_file() else out_dir.name
            table_md, table_csv = write_table1(rows, out_dir, names,
                                               table_name(names, experiment),
                                               cap=cfg.protocol.max_actions,
                                               per_optimum=cfg.protocol.cap_per_optimum,
                                               budget_note=budget_note(cfg))
            pngs = []
            if figures:
                from pcnav.report.figures import write_figures  # matplotlib only when asked for
                pngs = write_figures(store, session, specs, out_dir / "figures")
    finally:
        backend.close()
        session.close()
    outputs = SweepOutputs(out_dir, out_dir / "results.sqlite", episodes_csv, table_md,
                           table_csv, pngs, ran=len(todo), stored=len(specs) - len(todo))
    print(f"results: {outputs.database}\nconfig: {out_dir / 'config.toml'}\n"
          f"episodes: {episodes_csv}\n"
          f"tables: {table_md}, {table_csv}", file=stdout)
    if pngs:
        print(f"figures: {out_dir / 'figures'} ({len(pngs)} PNG)", file=stdout)
    return outputs


class _TrialsInFlight:
    """Keeps a sweep's progress bar moving between finished trials: it shows how many
    trials are running and is redrawn every ``interval`` s (elapsed time; off a terminal
    less often, pcnav.report.progress.redraw_interval)."""

    def __init__(self, bar: Any, workers: int, todo: int, interval: float = 1.0):
        self.bar, self.workers, self.left, self.interval = bar, workers, todo, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, daemon=True)

    def __enter__(self) -> _TrialsInFlight:
        self._show()
        if not self.bar.disable and self.left:
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def _show(self, refresh: bool = True) -> None:
        running = min(self.workers, self.left)
        self.bar.set_postfix_str(f"{running} running" if running else "", refresh=refresh)

    def _tick(self) -> None:
        while not self._stop.wait(self.interval):
            self.bar.refresh()

    def finished(self) -> None:
        """One more trial is done."""
        self.left -= 1
        if not self.left:
            self._stop.set()
        self._show(refresh=False)
        advance(self.bar)


def _group_line(store: ResultStore, specs: Sequence[TrialSpec], world: str, budget: int,
                session: Session) -> str:
    """The summary line of a world x budget; with budgets that follow the world, the
    listed budget it comes from."""
    mine = [s for s in specs if (s.world, s.budget) == (world, budget)]
    line = summary_line(world, budget, store.episode_rows(s.key for s in mine))
    protocol = session.cfg.protocol
    if protocol.budget_scale == "fixed":
        return line
    path = mine[0].world_path
    listed = protocol.budgets[session.budgets(path).index(budget)]
    return (f"{line} (RB {format_budget(listed)} x {len(session.cells(path))}/"
            f"{PAPER_PLACE_CELLS} place cells)")


def run_variants(variants: dict[str, Config], out_dir: str | Path, *, source: str = "<config>",
                 workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True) -> None:
    """Run (or resume) one ordinary sweep per variant of a config, each into
    ``out_dir/<name>/`` with the identity checks of ``pcnav run`` (the budget curve's
    strategies, the noise sweep's levels), on ``workers`` or the Dask ``scheduler``."""
    with output_folder(out_dir, study=True):
        for name, cfg in variants.items():
            print(f"--- {name}", flush=True)
            run_sweep(cfg, Path(out_dir) / name, source=source, workers=workers,
                      scheduler=scheduler, figures=False, progress=progress)
