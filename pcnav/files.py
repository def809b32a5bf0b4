"""Writing output files whole or not at all; ``tomllib`` on every Python pcnav runs on."""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib  # noqa: F401  (imported from here by config and world loading)
else:  # Python 3.10: the same parser, as a package
    import tomli as tomllib  # noqa: F401


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to, renamed onto ``path`` when the block
    ends without error and removed otherwise, so a reader never sees half a file.

    The file gets the permissions an ordinary new file would (0666 less the umask),
    not the owner-only ones of a temporary file.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.resolve().parent, prefix=f".{path.stem}.",
                               suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


_TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.(png|gif|csv|md)$")
"""The name of a temporary of :func:`atomic_path` (``.<stem>.<8 random chars><suffix>``)
for the kinds of file pcnav writes into a results folder."""


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporaries a process killed inside :func:`atomic_path` left in
    ``folder`` (its own files only; call it while no other writer uses the folder).
    Returns the paths removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    stale = [p for p in folder.iterdir() if _TEMPORARY.match(p.name) and p.is_file()]
    for path in stale:
        path.unlink(missing_ok=True)
    return stale
