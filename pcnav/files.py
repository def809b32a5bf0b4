"""Writing output files whole or not at all; reading input files of bounded size;
``tomllib`` on every Python pcnav runs on.

Every temporary pcnav makes beside an output is named ``.pcnav-tmp-<pid>-<name>.…``
(:data:`TEMPORARY_PREFIX`): nothing else is ever taken for one, and one is removed
only once the process that made it has ended.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pcnav.errors import PcnavError

if sys.version_info >= (3, 11):
    import tomllib  # noqa: F401  (imported from here by config and world loading)
else:  # Python 3.10: the same parser, as a package
    import tomli as tomllib  # noqa: F401

TEMPORARY_PREFIX = ".pcnav-tmp-"
"""The prefix of every temporary pcnav writes (followed by its process id and the
name of the file it stands for)."""

_TEMPORARY = re.compile(rf"^{re.escape(TEMPORARY_PREFIX)}(\d+)-(.+)\.[a-z0-9_]{{8}}(\.[^.]*)?$")
"""``.pcnav-tmp-<pid>-<name>.<8 random chars><suffix>``, as :func:`atomic_path` names them."""


def _reason(err: OSError) -> str:
    return err.strerror or type(err).__name__


def temporary_name(name: str) -> str:
    """The prefix of a temporary standing for the file or folder ``name`` (this process)."""
    return f"{TEMPORARY_PREFIX}{os.getpid()}-{name}."


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to, renamed onto ``path`` when the block
    ends without error and removed otherwise, so a reader never sees half a file.

    The file gets the permissions an ordinary new file would (0666 less the umask),
    not the owner-only ones of a temporary file. An error of the file system names
    ``path``, never the temporary (PcnavError); a folder at ``path`` is refused before
    anything is written. Temporaries of ``path`` left by a killed pcnav are removed.
    """
    path = Path(path)
    if path.is_dir():
        raise PcnavError(f"{path}: is a folder, not a file")
    folder = path.resolve().parent
    remove_stale_temporaries(folder, path.name)
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=temporary_name(path.name),
                                   suffix=path.suffix)
    except OSError as err:
        raise PcnavError(f"{path}: cannot write ({_reason(err)})") from None
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError) and tmp in (err.filename, err.filename2):
            raise PcnavError(f"{path}: cannot write ({_reason(err)})") from None
        raise


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_temporaries(folder: str | Path, name: str | None = None) -> list[Path]:
    """Delete the temporaries (of ``name`` only, when given) that a pcnav process killed
    inside :func:`atomic_path` left in ``folder``: files named with TEMPORARY_PREFIX
    whose process has ended. Returns the paths removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    stale = []
    for path in folder.iterdir():
        match = _TEMPORARY.match(path.name)
        if (match and (name is None or match[2] == name) and int(match[1]) != os.getpid()
                and not _alive(int(match[1])) and path.is_file()):
            stale.append(path)
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


MAX_INPUT_BYTES = 1 << 20
"""The largest input file pcnav reads beside a config or world (a place-cell layout):
1 MiB, some 40,000 cells of x,y,r, beyond any layout the path matrix could hold."""


def check_input_file(path: str | Path, key: str, limit: int = MAX_INPUT_BYTES) -> Path:
    """Refuse, before opening it, an input file that is missing, not a regular file (a
    FIFO, a device such as /dev/zero, a folder) or larger than ``limit`` bytes; the
    message names ``key`` (the config or world key that names the file) and the file."""
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise PcnavError(f"{key}: {path}: no such file") from None
    except OSError as err:
        raise PcnavError(f"{key}: {path}: cannot read ({_reason(err)})") from None
    if not stat.S_ISREG(info.st_mode):
        raise PcnavError(f"{key}: {path}: not a regular file")
    if info.st_size > limit:
        raise PcnavError(f"{key}: {path}: {info.st_size:,} bytes, more than the "
                         f"{limit:,} an input file may have")
    return path
