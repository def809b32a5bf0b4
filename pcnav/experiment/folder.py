"""The results folder of a sweep: checked before anything is written into it, held by
one sweep at a time, and cleared of what a killed sweep left half-written."""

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


def check_out_dir(out_dir: Path) -> None:
    """Refuse, before anything is written, an --out that cannot become a results folder
    pcnav writes into: it or a folder above it is a file, or the nearest existing
    folder (or a stored results.sqlite) cannot be written."""
    path = Path(os.path.abspath(out_dir))
    for existing in (path, *path.parents):
        if existing.exists():
            break
    if not existing.is_dir():
        raise PcnavError(f"--out {out_dir}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PcnavError(f"--out {out_dir}: {existing} is not writable")
    database = path / "results.sqlite"
    if database.exists() and not os.access(database, os.R_OK | os.W_OK):
        raise PcnavError(f"--out {out_dir}: {database} is not writable")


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
