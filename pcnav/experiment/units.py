"""A study's units that are not trials (compare-rl's PPO runs, its reruns of pcnav's
trials for their CPU time): run on the sweeps' backend, stored in ``units.sqlite``.

A unit is a spec with a ``name`` that a :class:`~pcnav.experiment.backend.Job` turns
into a :class:`UnitResult` (JSON: what the unit is, and its result). The parent process
is the single writer; each unit is one transaction with its checksum, so a run killed
at any moment (SIGKILL included) leaves only whole units, and rerunning runs only those
not stored. ``units.sqlite`` holds, like results.sqlite, the identity of what its units
were run under (a ``meta`` table) and refuses units of a different one. Tables:

- ``meta``: the identity (JSON) and the schema version;
- ``units``: one row per unit: its name, what it is (JSON), its result (JSON) and a
  SHA-256 of the three, checked before a stored unit is read.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from collections.abc import Sequence
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pcnav.config import Config
from pcnav.errors import PcnavError, critical_section
from pcnav.experiment.backend import Backend, Job
from pcnav.experiment.folder import output_folder, results_folder_lock
from pcnav.experiment.identity import first_difference
from pcnav.experiment.store import (
    CorruptTrialError,
    ResultsMismatchError,
    connect,
    meta_value,
)
from pcnav.report.progress import advance, progress_bar

UNITS_FILE = "units.sqlite"
"""A study folder's store of units, beside its variants' folders."""

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS units (
    name TEXT PRIMARY KEY, unit TEXT NOT NULL, result TEXT NOT NULL, sha256 TEXT NOT NULL);
"""

_TABLES = ("meta", "units")


@dataclass(frozen=True)
class UnitResult:
    """One unit's result, as a job returns it and the store keeps it: its ``name`` (the
    store's key), what the unit is and its result (both JSON-able dicts)."""

    name: str
    unit: dict
    result: dict


@dataclass(frozen=True)
class UnitPlan:
    """What :func:`run_units` runs: every unit's spec (each with a ``name``), the job that
    runs one, and the state a spec runs on in this process (None: the job's own)."""

    specs: Sequence[Any]
    job: Job
    local: Any = None


def _digest(name: str, unit: str, result: str) -> str:
    digest = hashlib.sha256()
    for text in (name, unit, result):
        data = text.encode()
        digest.update(len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()


class UnitStore:
    """A units.sqlite file. Open it with :meth:`open` or :meth:`read`; a context manager."""

    def __init__(self, path: str | Path, *, readonly: bool = False):
        self.path = Path(path)
        self._db = connect(self.path, _SCHEMA, _TABLES, readonly=readonly,
                           holds="study identity")

    @classmethod
    def read(cls, path: str | Path, identity: dict | None = None,
             defaults: dict | None = None) -> UnitStore:
        """Open an existing store for reading; with ``identity``, refuse one of another."""
        store = cls(path, readonly=True)
        if identity is not None:
            store._check(identity, defaults)
        return store

    @classmethod
    def open(cls, path: str | Path, identity: dict, defaults: dict | None = None) -> UnitStore:
        """Open (or create) the store for units run under ``identity``; refuse one that
        holds units of a different identity (a key it lacks matches at its ``defaults``
        value). A store that holds no unit is stamped afresh."""
        store = cls(path)
        if meta_value(store._db, "identity") is None or not store.names():
            db = store._db
            db.execute("BEGIN IMMEDIATE")
            db.execute("DELETE FROM meta")
            db.execute("INSERT INTO meta VALUES ('identity', ?), ('schema', ?)",
                       (json.dumps(identity, sort_keys=True), str(SCHEMA_VERSION)))
            db.execute("COMMIT")
        else:
            store._check(identity, defaults)
        return store

    @classmethod
    def check(cls, path: str | Path, identity: dict, defaults: dict | None = None) -> None:
        """Refuse, before any work, a store at ``path`` of another identity (none there:
        nothing to refuse)."""
        if Path(path).exists():
            cls.read(path, identity, defaults).close()

    def _check(self, identity: dict, defaults: dict | None) -> None:
        stored = json.loads(meta_value(self._db, "identity"))
        diff = first_difference(stored, json.loads(json.dumps(identity)), defaults or {})
        if diff and self.names():
            self.close()
            raise ResultsMismatchError(
                f"{self.path}: holds units run under another config ({diff}): choose "
                "another --out, or move the folder aside")

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> UnitStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def names(self) -> set[str]:
        """The name of every stored unit."""
        return {name for (name,) in self._db.execute("SELECT name FROM units")}

    def add(self, result: UnitResult) -> None:
        """Store one unit's result, in one transaction."""
        unit = json.dumps(result.unit, sort_keys=True)
        data = json.dumps(result.result, sort_keys=True)
        db = self._db
        try:
            db.execute("BEGIN IMMEDIATE")
            db.execute("INSERT INTO units VALUES (?, ?, ?, ?)",
                       (result.name, unit, data, _digest(result.name, unit, data)))
            db.execute("COMMIT")
        except BaseException as err:
            if db.in_transaction:
                db.execute("ROLLBACK")
            if isinstance(err, sqlite3.Error):
                raise PcnavError(f"{self.path}: cannot store unit {result.name} ({err}); "
                                 "the units stored before it are kept") from None
            raise

    def results(self) -> list[UnitResult]:
        """Every stored unit, by name, each checked against its checksum."""
        found = []
        for name, unit, data, sha256 in self._db.execute(
                "SELECT name, unit, result, sha256 FROM units ORDER BY name"):
            if sha256 != _digest(name, unit, data):
                raise CorruptTrialError(
                    f"{self.path}: unit {name} does not match its checksum (changed after "
                    "it was stored): move the folder aside and rerun")
            found.append(UnitResult(name, json.loads(unit), json.loads(data)))
        return found


def run_units(plan: UnitPlan, out_dir: str | Path, identity: dict, defaults: dict | None,
              *, cfg: Config | None = None, workers: int | None = None,
              scheduler: str | None = None, progress: bool = True, what: str = "") -> int:
    """Run every unit of ``plan`` not yet stored in ``out_dir/units.sqlite`` on the
    shared backend (``workers`` local processes, or the Dask ``scheduler``), storing
    each as it ends; ``out_dir`` is held (its lock) meanwhile. Returns how many ran."""
    out_dir = Path(out_dir)
    backend = Backend(cfg, plan.local, workers, scheduler, job=plan.job)
    try:
        with output_folder(out_dir, study=True), results_folder_lock(out_dir), \
                UnitStore.open(out_dir / UNITS_FILE, identity, defaults) as store:
            stored = store.names()
            todo = [s for s in plan.specs if s.name not in stored]
            print(f"{len(todo)} of {len(plan.specs)} {what + ' ' if what else ''}units to run "
                  f"on {backend.describe()}; results in {out_dir}", flush=True)
            with progress_bar(len(plan.specs), "unit", initial=len(plan.specs) - len(todo),
                              enabled=progress) as bar, closing(backend.run(todo)) as results:
                for result in results:
                    with critical_section():  # a unit is stored whole, or not at all
                        store.add(result)
                    advance(bar)
    finally:
        backend.close()
    return len(todo)
