"""results.sqlite: every trial of a sweep, each committed atomically when it finishes.

One file per results folder. Tables:

- ``meta``: the sweep's identity (the config minus the keys that may grow a sweep, see
  :func:`sweep_identity`) and the schema version.
- ``worlds``: each world's name, the file it came from and a fingerprint of its layout,
  so a world of the same name but different walls is never mixed in.
- ``trials``: one row per (world, budget, trial) with its seed, timings and the full
  config it ran under (``Config.to_dict()`` JSON).
- ``episodes``: one row per online episode (the columns of ``EpisodeRecord.row()``)
  with the true and odometry trajectories as ``.npy`` blobs.
- ``replays``: the statistics of each replay phase (JSON).
- ``snapshots``: the arrays of ``TrialResult.snapshot`` (``.npy`` blobs).
- ``checksums``: a SHA-256 of each trial's rows in all the tables above, written in the
  trial's transaction and checked before a stored trial is used (resume, tables,
  figures, any read), so a trial changed outside pcnav is refused, never read.
- ``layouts``: a hash of each world's place-cell layout (centres and radii), so a
  layout file edited between two runs into one folder is refused.

A trial is written in one transaction, so a sweep killed at any moment leaves only
whole trials behind; the parent process is the single writer.
"""

from __future__ import annotations

import hashlib
import io
import json
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pcnav.config import Config
from pcnav.errors import PcnavError
from pcnav.experiment.identity import (
    first_difference,
    layout_fingerprint,
    sweep_identity,
    world_fingerprint,
)
from pcnav.experiment.records import STORED_COLUMNS, EpisodeRecord, TrialResult, pose_errors
from pcnav.report.tables import format_budget

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS worlds (
    name TEXT PRIMARY KEY, path TEXT NOT NULL, fingerprint TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    world TEXT NOT NULL, budget INTEGER NOT NULL, trial INTEGER NOT NULL,
    seed INTEGER NOT NULL, online_seconds REAL NOT NULL, replay_seconds REAL NOT NULL,
    config TEXT NOT NULL, PRIMARY KEY (world, budget, trial));
CREATE TABLE IF NOT EXISTS episodes (
    world TEXT NOT NULL, budget INTEGER NOT NULL, trial INTEGER NOT NULL,
    episode INTEGER NOT NULL, start INTEGER NOT NULL, actions INTEGER NOT NULL,
    optimal_actions INTEGER NOT NULL, extra_step_ratio REAL NOT NULL,
    reached_goal INTEGER NOT NULL, capped INTEGER NOT NULL, contacts INTEGER NOT NULL,
    seconds REAL NOT NULL, true_xy BLOB NOT NULL, odometry_xy BLOB NOT NULL,
    PRIMARY KEY (world, budget, trial, episode));
CREATE TABLE IF NOT EXISTS replays (
    world TEXT NOT NULL, budget INTEGER NOT NULL, trial INTEGER NOT NULL,
    phase INTEGER NOT NULL, stats TEXT NOT NULL, PRIMARY KEY (world, budget, trial, phase));
CREATE TABLE IF NOT EXISTS snapshots (
    world TEXT NOT NULL, budget INTEGER NOT NULL, trial INTEGER NOT NULL,
    name TEXT NOT NULL, array BLOB NOT NULL, PRIMARY KEY (world, budget, trial, name));
CREATE TABLE IF NOT EXISTS checksums (
    world TEXT NOT NULL, budget INTEGER NOT NULL, trial INTEGER NOT NULL,
    sha256 TEXT NOT NULL, PRIMARY KEY (world, budget, trial));
CREATE TABLE IF NOT EXISTS layouts (world TEXT PRIMARY KEY, sha256 TEXT NOT NULL);
"""

_TABLES = ("meta", "worlds", "trials", "episodes", "replays", "snapshots")
"""The tables every store has (checksums and layouts came later: a store may lack them)."""

_TRIAL_ROWS = (
    "SELECT * FROM trials WHERE world = ? AND budget = ? AND trial = ?",
    "SELECT * FROM episodes WHERE world = ? AND budget = ? AND trial = ? ORDER BY episode",
    "SELECT * FROM replays WHERE world = ? AND budget = ? AND trial = ? ORDER BY phase",
    "SELECT * FROM snapshots WHERE world = ? AND budget = ? AND trial = ? ORDER BY name",
)
"""Every row of one trial, in a fixed order: what its checksum covers."""


class ResultsMismatchError(PcnavError):
    """A results folder that holds the results of a different experiment."""


class CorruptTrialError(PcnavError):
    """A stored trial whose rows no longer match the checksum stored with them."""


def _trial_name(key: tuple[str, int, int]) -> str:
    world, budget, trial = key
    return f"{world} RB={format_budget(budget)} trial {trial}"


def _to_blob(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


def _from_blob(blob: bytes) -> np.ndarray:
    return np.load(io.BytesIO(blob), allow_pickle=False)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} as JSON")


def connect(path: Path, schema: str, tables: Sequence[str], *, readonly: bool = False,
            holds: str = "sweep identity") -> sqlite3.Connection:
    """An SQLite results file of pcnav's (this module's, or another store's with its own
    ``schema``), opened with explicit transactions (BEGIN ... COMMIT). Read-only: opened
    as an SQLite URI with mode=ro, so it never creates a file, and it must hold its
    identity (``holds``, for the message); else ``schema`` is created where missing. An
    existing file must pass SQLite's quick check and hold ``tables`` (a file without any
    table is given them). Raises ResultsMismatchError, or PcnavError if it cannot open."""
    if readonly and not path.is_file():
        raise ResultsMismatchError(f"{path}: no such results database")
    existed = path.exists()
    target = f"{path.resolve().as_uri()}?mode=ro" if readonly else path
    try:
        db = sqlite3.connect(target, isolation_level=None, uri=readonly)
    except sqlite3.Error as err:
        raise PcnavError(f"{path}: cannot open ({err})") from None
    try:
        if existed:
            check = db.execute("PRAGMA quick_check(1)").fetchone()[0]
            if check != "ok":
                raise sqlite3.DatabaseError(check)
            found = {name for (name,) in db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            missing = [t for t in tables if t not in found]
            if missing and (found or readonly):
                raise sqlite3.DatabaseError(f"no table {missing[0]}")
        if readonly:
            if meta_value(db, "identity") is None:
                raise sqlite3.DatabaseError(f"no {holds}")
        else:
            db.execute("PRAGMA synchronous = FULL")
            db.executescript(schema)
    except sqlite3.Error as err:
        db.close()
        raise ResultsMismatchError(f"{path}: not a results database, or a damaged one "
                                   f"({err})") from None
    return db


def meta_value(db: sqlite3.Connection, key: str) -> str | None:
    """The value of ``key`` in a store's ``meta`` table (None: none)."""
    row = db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
    return row[0] if row else None


class ResultStore:
    """A results.sqlite file. Open it with :meth:`open`; use as a context manager."""

    def __init__(self, path: str | Path, *, readonly: bool = False):
        self.path = Path(path)
        self._verified: set[tuple[str, int, int]] = set()
        self._db = connect(self.path, _SCHEMA, _TABLES, readonly=readonly)
        if readonly and not self._db.execute("SELECT 1 FROM sqlite_master WHERE name = "
                                             "'checksums'").fetchone():
            self._verified = self.stored_keys()  # stored before checksums: none to check

    @classmethod
    def read(cls, path: str | Path) -> ResultStore:
        """Open an existing store for reading; refuse a path that is not one."""
        return cls(path, readonly=True)

    @classmethod
    def open(cls, path: str | Path, config: dict[str, Any]) -> ResultStore:
        """Open (or create) the store for a sweep of ``config``; refuse a different one.

        A store that holds no trial (left by a run that failed before its first) holds
        nothing to protect: it is stamped afresh with ``config``.
        """
        store = cls(path)
        identity = sweep_identity(config)
        stored = store._meta("identity")
        if stored is None or not store.stored_keys():
            store._db.execute("BEGIN IMMEDIATE")
            store._db.execute("DELETE FROM meta WHERE key IN ('identity', 'schema')")
            store._db.execute("DELETE FROM worlds")
            store._db.execute("DELETE FROM layouts")
            store._db.execute("INSERT INTO meta VALUES ('identity', ?), ('schema', ?)",
                              (json.dumps(identity, sort_keys=True), str(SCHEMA_VERSION)))
            store._db.execute("COMMIT")
        else:
            diff = first_difference(json.loads(stored), identity,
                                     sweep_identity(Config().to_dict()))
            if diff:
                store.close()
                raise ResultsMismatchError(
                    f"{path}: holds results of a different config ({diff}); only "
                    "protocol.worlds, protocol.budgets and protocol.trials may change "
                    "between runs into one folder: choose another --out")
        return store

    def check_world(self, world: Any, path: str, cells: Any = None) -> None:
        """Record the world's fingerprint (and its place-cell layout's), or refuse a
        different world or layout under a stored name."""
        if cells is not None:
            layout = layout_fingerprint(cells)
            row = self._db.execute("SELECT sha256 FROM layouts WHERE world = ?",
                                   (world.name,)).fetchone()
            if row is None:
                self._db.execute("INSERT INTO layouts VALUES (?, ?)", (world.name, layout))
            elif row[0] != layout:
                raise ResultsMismatchError(
                    f"{self.path}: the place cells of world {world.name!r} differ from those "
                    "its stored trials ran with (layout file changed?): choose another --out")
        fingerprint = world_fingerprint(world)
        row = self._db.execute("SELECT path, fingerprint FROM worlds WHERE name = ?",
                               (world.name,)).fetchone()
        if row is None:
            self._db.execute("INSERT INTO worlds VALUES (?, ?, ?)", (world.name, path, fingerprint))
        elif row[1] != fingerprint:
            raise ResultsMismatchError(
                f"{self.path}: world {world.name!r} from {path} differs from the world of the "
                f"same name stored from {row[0]}: choose another --out")

    def _meta(self, key: str) -> str | None:
        return meta_value(self._db, key)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stored_keys(self) -> set[tuple[str, int, int]]:
        """(world name, budget, trial) of every stored trial."""
        return set(self._db.execute("SELECT world, budget, trial FROM trials"))

    def trial_seeds(self) -> dict[tuple[str, int, int], int]:
        """(world name, budget, trial) -> the seed of every stored trial."""
        return {(w, b, t): seed for w, b, t, seed in
                self._db.execute("SELECT world, budget, trial, seed FROM trials")}

    def world_fingerprints(self) -> dict[str, str]:
        """World name -> the fingerprint of its layout (walls, starts, goal, arena)."""
        return dict(self._db.execute("SELECT name, fingerprint FROM worlds"))

    def add_trial(self, result: Any, config: dict[str, Any]) -> None:
        """Store one ``TrialResult`` and the config it ran under, in one transaction."""
        key = (result.world, int(result.budget), int(result.trial))
        db = self._db
        try:
            db.execute("BEGIN IMMEDIATE")
            db.execute("INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?, ?)",
                       (*key, int(result.seed), float(result.online_seconds),
                        float(result.replay_seconds), json.dumps(config, sort_keys=True)))
            for ep in result.episodes:
                row = ep.row()
                db.execute(f"INSERT INTO episodes VALUES ({', '.join('?' * 14)})",
                           (*key, int(row["episode"]), int(row["start"]), int(row["actions"]),
                            int(row["optimal_actions"]), float(row["extra_step_ratio"]),
                            int(bool(row["reached_goal"])), int(bool(row["capped"])),
                            int(row["contacts"]), float(row["seconds"]),
                            _to_blob(ep.true_xy), _to_blob(ep.odometry_xy)))
            for phase, stats in enumerate(result.replays, start=1):
                db.execute("INSERT INTO replays VALUES (?, ?, ?, ?, ?)",
                           (*key, phase, json.dumps(stats, default=_json_default, sort_keys=True)))
            for name, array in sorted(result.snapshot.items()):
                db.execute("INSERT INTO snapshots VALUES (?, ?, ?, ?, ?)",
                           (*key, name, _to_blob(array)))
            db.execute("INSERT INTO checksums VALUES (?, ?, ?, ?)", (*key, self._digest(key)))
            db.execute("COMMIT")
        except BaseException as err:
            if db.in_transaction:
                db.execute("ROLLBACK")
            if isinstance(err, sqlite3.Error):
                raise PcnavError(f"{self.path}: cannot store trial {_trial_name(key)} ({err}); "
                                 "the trials stored before it are kept") from None
            raise
        self._verified.add(key)

    def _digest(self, key: tuple[str, int, int]) -> str:
        """SHA-256 of every row of one trial (see ``_TRIAL_ROWS``)."""
        digest = hashlib.sha256()
        for query in _TRIAL_ROWS:
            for row in self._db.execute(query, key):
                for value in row:
                    data = value if isinstance(value, bytes) else repr(value).encode()
                    digest.update(len(data).to_bytes(8, "little") + data)
        return digest.hexdigest()

    def verify(self, keys: Iterable[tuple[str, int, int]]) -> None:
        """Check the stored trials ``keys`` against their checksums (once per store); a
        trial stored before pcnav kept checksums has none to check. Raises
        CorruptTrialError naming the first trial that does not match."""
        for key in sorted(set(keys) - self._verified):
            row = self._db.execute("SELECT sha256 FROM checksums WHERE world = ? AND "
                                   "budget = ? AND trial = ?", key).fetchone()
            if row is not None and row[0] != self._digest(key):
                raise CorruptTrialError(
                    f"{self.path}: trial {_trial_name(key)} does not match its checksum "
                    "(changed after it was stored): move the folder aside and rerun")
            self._verified.add(key)

    def episode_rows(self, keys: Iterable[tuple[str, int, int]] | None = None) -> list[dict]:
        """Episode rows (the columns of EPISODE_COLUMNS, the pose errors from the
        trajectories), ordered by world, budget, trial,
        episode; only the trials in ``keys`` when given."""
        cursor = self._db.execute(
            f"SELECT {', '.join(STORED_COLUMNS)}, true_xy, odometry_xy FROM episodes "
            "ORDER BY world, budget, trial, episode")
        wanted = self.stored_keys() if keys is None else set(keys)
        self.verify(wanted & self.stored_keys())
        rows = []
        for values in cursor:
            row = dict(zip(STORED_COLUMNS, values[:-2], strict=True))
            if (row["world"], row["budget"], row["trial"]) not in wanted:
                continue
            row["reached_goal"], row["capped"] = bool(row["reached_goal"]), bool(row["capped"])
            row["pose_error"], row["max_pose_error"] = pose_errors(_from_blob(values[-2]),
                                                                   _from_blob(values[-1]))
            rows.append(row)
        return rows

    def episode_records(self, key: tuple[str, int, int] | None = None) -> Iterator[EpisodeRecord]:
        """Every stored episode with its trajectories, ordered by world, budget, trial,
        episode; only those of the trial ``key`` (world, budget, trial) when given."""
        where, args = ("WHERE world = ? AND budget = ? AND trial = ? ", key) if key else ("", ())
        self.verify([key] if key else self.stored_keys())
        for values in self._db.execute(
                f"SELECT {', '.join(STORED_COLUMNS)}, true_xy, odometry_xy FROM episodes "
                f"{where}ORDER BY world, budget, trial, episode", args):
            row = dict(zip(STORED_COLUMNS, values[:-2], strict=True))
            row["reached_goal"], row["capped"] = bool(row["reached_goal"]), bool(row["capped"])
            yield EpisodeRecord(**row, true_xy=_from_blob(values[-2]),
                                odometry_xy=_from_blob(values[-1]))

    def load_trial(self, world: str, budget: int, trial: int) -> TrialResult:
        """One stored trial as a ``TrialResult`` (trajectories and snapshot included)."""
        key = (world, int(budget), int(trial))
        head = self._db.execute(
            "SELECT seed, online_seconds, replay_seconds FROM trials "
            "WHERE world = ? AND budget = ? AND trial = ?", key).fetchone()
        if head is None:
            raise KeyError(key)
        self.verify([key])
        episodes = list(self.episode_records(key))
        replays = [json.loads(s) for (s,) in self._db.execute(
            "SELECT stats FROM replays WHERE world = ? AND budget = ? AND trial = ? "
            "ORDER BY phase", key)]
        snapshot = {name: _from_blob(blob) for name, blob in self._db.execute(
            "SELECT name, array FROM snapshots WHERE world = ? AND budget = ? AND trial = ?",
            key)}
        return TrialResult(world=world, budget=int(budget), trial=int(trial), seed=head[0],
                           episodes=episodes, replays=replays, online_seconds=head[1],
                           replay_seconds=head[2], snapshot=snapshot)

    def trial_config(self, world: str, budget: int, trial: int) -> dict[str, Any]:
        """The config one stored trial ran under."""
        row = self._db.execute("SELECT config FROM trials WHERE world = ? AND budget = ? "
                               "AND trial = ?", (world, int(budget), int(trial))).fetchone()
        if row is None:
            raise KeyError((world, budget, trial))
        self.verify([(world, int(budget), int(trial))])
        return json.loads(row[0])
