"""A results folder from Python: ``pcnav.open_results(folder)``.

::

    import pandas as pd
    import pcnav

    with pcnav.open_results("results/table1") as results:
        episodes = pd.DataFrame(results.episodes())   # one row per episode (episodes.csv)
        ep = results.trajectory("M204", 16_000_000, trial=12, episode=3)
        ep.true_xy, ep.odometry_xy                     # (actions + 1, 2) arrays, metres
        cfg = results.config("M204", 16_000_000, 12)   # the Config the trial ran under

Opening refuses a path that is not a results folder of ``pcnav run`` (one line,
:class:`ResultsError`), and never writes to the folder. ``write_trajectories_csv`` is
``pcnav export``: every trajectory as one tidy CSV. ``open_stored_trial`` reads one
trial with the session it ran in rebuilt (``pcnav animate``, ``stuck``, ``plot``).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pcnav.config import Config, from_dict
from pcnav.errors import PcnavError
from pcnav.experiment.records import EpisodeRecord, TrialResult
from pcnav.experiment.store import ResultsMismatchError, ResultStore
from pcnav.experiment.trial import Session
from pcnav.files import atomic_path
from pcnav.report.tables import format_budget

TRAJECTORY_COLUMNS = ("world", "budget", "trial", "episode", "step",
                      "x_true", "y_true", "x_odom", "y_odom")
"""The columns of trajectories.csv: one row per position, step 0 (the start) to actions."""


class ResultsError(PcnavError):
    """A path that is not a results folder, or an episode it does not hold."""


class Results:
    """A results folder opened for reading (see the module docstring). Use as a context
    manager, or call :meth:`close`."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ResultsError(f"{self.folder}: no such results folder")
        database = self.folder / "results.sqlite"
        if not database.is_file():
            raise ResultsError(f"{self.folder}: not a results folder (no results.sqlite; "
                               "'pcnav run' writes one)")
        try:
            self._store = ResultStore.read(database)
        except ResultsMismatchError as err:
            raise ResultsError(str(err)) from None

    def close(self) -> None:
        self._store.close()

    def __enter__(self) -> Results:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def trials(self) -> list[tuple[str, int, int]]:
        """(world, budget, trial) of every stored trial, sorted."""
        return sorted(self._store.stored_keys())

    def episodes(self) -> list[dict]:
        """Every episode as a record with the columns of episodes.csv (world, budget,
        trial, episode, start, actions, optimal_actions, extra_step_ratio, reached_goal,
        capped, contacts, seconds), ordered by world, budget, trial, episode."""
        return self._store.episode_rows()

    def trajectory(self, world: str, budget: int, trial: int, episode: int) -> EpisodeRecord:
        """One episode with its trajectories: ``true_xy`` and ``odometry_xy`` are
        (actions + 1, 2) arrays (m), position 0 the start (odometry equals the true
        position for a kinematic robot)."""
        key = (world, int(budget), int(trial))
        for record in self._store.episode_records(key):
            if record.episode == episode:
                return record
        raise ResultsError(f"{self.folder}: no episode {episode} of {world} "
                           f"RB={format_budget(int(budget))} trial {trial}")

    def trajectories(self) -> Iterator[EpisodeRecord]:
        """Every episode with its trajectories, in the order of :meth:`episodes`."""
        return self._store.episode_records()

    def config(self, world: str, budget: int, trial: int) -> Config:
        """The config one stored trial ran under."""
        try:
            data = self._store.trial_config(world, budget, trial)
        except KeyError:
            raise ResultsError(f"{self.folder}: no trial {trial} of {world} "
                               f"RB={format_budget(int(budget))}") from None
        return from_dict(data, f"{self.folder} trial config")


class StoredTrialError(PcnavError):
    """A results folder, world, budget or trial that is not stored, or whose world file
    is gone."""


@dataclass
class StoredTrial:
    """A trial read back from a results folder, with the session it ran in rebuilt from
    its own stored config (same worlds, place cells and simulator settings)."""

    result: TrialResult
    config: Config
    session: Session
    world_path: str

    @property
    def world(self):
        return self.session.world(self.world_path)

    @property
    def cells(self):
        return self.session.cells(self.world_path)


def _choose(label: str, flag: str, wanted, available: list):
    if wanted is None:
        if len(available) != 1:
            raise StoredTrialError(f"the results hold {len(available)} {label}s "
                                   f"({', '.join(map(str, available))}): choose one with {flag}")
        return available[0]
    if wanted not in available:
        raise StoredTrialError(f"{flag} {wanted}: no such {label} in the results "
                               f"(stored: {', '.join(map(str, available))})")
    return wanted


def open_stored_trial(folder: str | Path, trial: int, world: str | None = None,
                      budget: int | None = None) -> StoredTrial:
    """Read one trial of ``folder/results.sqlite`` (written by ``pcnav run``) and rebuild
    its session from the config it ran under.

    ``world``/``budget`` may be omitted when the folder holds only one. Raises
    StoredTrialError (one line) for a missing folder or store, an unknown world, budget
    or trial, or a world file that is not there any more.
    """
    folder = Path(folder)
    store_path = folder / "results.sqlite"
    if not folder.is_dir():
        raise StoredTrialError(f"{folder}: no such results folder")
    if not store_path.is_file():
        raise StoredTrialError(f"{folder}: no results.sqlite (run 'pcnav run' into it first)")
    with ResultStore.read(store_path) as store:
        keys = store.stored_keys()
        if not keys:
            raise StoredTrialError(f"{store_path}: holds no trials yet")
        name = _choose("world", "--world", world, sorted({w for w, _, _ in keys}))
        rb = _choose("budget", "--budget", budget, sorted({b for w, b, _ in keys if w == name}))
        trials = sorted(t for w, b, t in keys if (w, b) == (name, rb))
        if trial not in trials:
            raise StoredTrialError(f"--trial {trial}: no such trial of {name} "
                                   f"RB={format_budget(rb)} (stored: {trials[0]}-{trials[-1]})")
        result = store.load_trial(name, rb, trial)
        cfg = from_dict(store.trial_config(name, rb, trial), f"{store_path} trial config")
    session = Session(cfg)
    for path in cfg.protocol.worlds:
        if Path(path).is_file() and session.world(path).name == name:
            return StoredTrial(result, cfg, session, path)
    raise StoredTrialError(f"world {name}: none of the trial's world files is there any more "
                           f"({', '.join(cfg.protocol.worlds)})")


def open_results(folder: str | Path) -> Results:
    """Open the results folder ``folder`` (written by ``pcnav run``) for reading."""
    return Results(folder)


def write_trajectories_csv(results: Results, path: str | Path) -> tuple[Path, int]:
    """Write every trajectory of ``results`` to ``path`` (the columns of
    TRAJECTORY_COLUMNS; floats in full precision), whole or not at all; returns the
    path and the number of episodes written."""
    path = Path(path)
    episodes = 0
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(TRAJECTORY_COLUMNS)
        for ep in results.trajectories():
            head = (ep.world, ep.budget, ep.trial, ep.episode)
            for step, (true, odom) in enumerate(zip(ep.true_xy.tolist(), ep.odometry_xy.tolist(),
                                                    strict=True)):
                writer.writerow((*head, step, *map(repr, true), *map(repr, odom)))
            episodes += 1
    return path, episodes
