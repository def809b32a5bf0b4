"""The results folder of a sweep: pcnav's own (made by it, or carrying its marker),
checked before anything is written into it, held by one sweep at a time, and cleared
of what a killed sweep left half-written.

The contract: pcnav writes only into a folder it created, an empty one, or one that
is already its own (it holds :data:`MARKER`, or a ``results.sqlite`` of an earlier
pcnav: a run's in the folder itself, a study's in its variants' folders one level
down); it never overwrites or deletes a file it did not write.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from pcnav.errors import PcnavError
from pcnav.files import atomic_path, remove_stale_temporaries

LOCK = ".pcnav.lock"
"""The lock file a sweep holds (an OS lock: released when its process dies, however)."""

OWNER = ".pcnav.owner"
"""Who holds the lock: process id, host and start time, for the message of a refusal."""

MARKER = ".pcnav-folder"
"""The file that makes a folder pcnav's: written when pcnav first writes into it."""

_OWN_FILES = (MARKER, LOCK, OWNER)


def is_pcnav_folder(folder: Path, study: bool = False) -> bool:
    """Whether ``folder`` is pcnav's: it holds MARKER, or a results.sqlite that an earlier
    pcnav wrote (in a ``study`` folder: in one of its subfolders, a variant's)."""
    if (folder / MARKER).is_file() or (folder / "results.sqlite").is_file():
        return True
    return study and any((sub / "results.sqlite").is_file()
                         for sub in folder.iterdir() if sub.is_dir())


def _foreign(folder: Path) -> list[str]:
    """The entries of ``folder`` that are not pcnav's own lock, owner or marker files."""
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith(".pcnav"))


def check_out_dir(out_dir: Path, flag: str = "--out", study: bool = False) -> None:
    """Refuse, before anything is written, an --out that cannot become a results folder
    pcnav writes into: it or a folder above it is a file, the nearest existing folder
    (or a stored results.sqlite) cannot be written, or it is a folder holding files
    that pcnav did not write (see the module docstring; ``study``: a study's folder,
    whose variants are its subfolders)."""
    path = Path(os.path.abspath(out_dir))
    for existing in (path, *path.parents):
        if existing.exists():
            break
    if not existing.is_dir():
        raise PcnavError(f"{flag} {out_dir}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PcnavError(f"{flag} {out_dir}: {existing} is not writable")
    if existing == path:
        try:
            foreign = [] if is_pcnav_folder(path, study) else _foreign(path)
        except OSError as err:
            raise PcnavError(f"{flag} {out_dir}: cannot read ({err.strerror})") from None
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise PcnavError(f"{flag} {out_dir}: a folder pcnav did not make, holding {shown}: "
                             "pcnav writes only into a new or empty folder or one of its own")
    database = path / "results.sqlite"
    if database.exists() and not os.access(database, os.R_OK | os.W_OK):
        raise PcnavError(f"{flag} {out_dir}: {database} is not writable")


@contextmanager
def output_folder(out_dir: str | Path, flag: str = "--out", study: bool = False
                  ) -> Iterator[Path]:
    """``out_dir`` made pcnav's for the block: checked (:func:`check_out_dir`), created
    with any missing parents and stamped with MARKER. If the block fails, what this made
    and nothing else was written beside is removed again: a refusal leaves no trace."""
    path = Path(out_dir)
    check_out_dir(path, flag, study)
    made = [p for p in (path, *path.parents) if not p.exists()]
    stamped = not (path / MARKER).exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
        if stamped:
            (path / MARKER).write_text("pcnav writes into this folder; it wrote the files of "
                                       "the names it uses here, and only those\n",
                                       encoding="utf-8")
    except OSError as err:
        _undo(path, made, stamped)
        raise PcnavError(f"{flag} {out_dir}: cannot write ({err.strerror})") from None
    try:
        yield path
    except BaseException:
        _undo(path, made, stamped)
        raise


def _undo(path: Path, made: list[Path], stamped: bool) -> None:
    """Remove the marker :func:`output_folder` wrote and the folders it made, if nothing
    but pcnav's own files was written into them (another sweep's lock is left alone)."""
    if not stamped or any(p.name not in _OWN_FILES for p in path.iterdir()):
        return
    for name in _OWN_FILES if path in made else (MARKER,):
        (path / name).unlink(missing_ok=True)
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            return


@contextmanager
def results_folder_lock(out_dir: Path) -> Iterator[None]:
    """Hold ``out_dir`` (which exists) for one sweep: a second sweep into it is refused at
    once, naming the process that holds it. Clears stale temporaries on entry."""
    lock = FileLock(out_dir / LOCK, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        try:
            owner = (out_dir / OWNER).read_text(encoding="utf-8").strip()
        except OSError:
            owner = "another process"
        raise PcnavError(f"--out {out_dir}: another pcnav sweep is writing into it ({owner}): "
                         "wait for it to end, or choose another --out") from None
    try:
        with atomic_path(out_dir / OWNER) as tmp:
            tmp.write_text(f"pid {os.getpid()} on {socket.gethostname()}, since "
                           f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}\n", encoding="utf-8")
        for folder in (out_dir, out_dir / "figures"):
            remove_stale_temporaries(folder)
        yield
    finally:
        (out_dir / OWNER).unlink(missing_ok=True)
        lock.release()
