"""User-facing errors: one line naming the file (or field) and the reason.

The command line prints ``pcnav: error: <message>`` and exits with status 2 for any
``PcnavError``; it reports any other exception the same way, as an internal error
(``pcnav --debug`` shows its traceback).
"""

from collections.abc import Iterator
from contextlib import contextmanager


class PcnavError(Exception):
    """Bad input from the user (a file, a field, a flag)."""


class ConfigError(PcnavError):
    """An experiment config that cannot be used."""


class WorldError(PcnavError):
    """A world file that cannot be loaded, or a world that is not valid."""


class Interrupted(BaseException):  # noqa: N818  (like KeyboardInterrupt, not an error)
    """SIGINT, SIGTERM or SIGHUP reached the command: it stops, keeping what is whole.

    A BaseException, so that no ``except Exception`` swallows it on the way up."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _Signals:
    """Whether a critical section is running, and the signal that arrived during it."""

    depth = 0
    pending: int | None = None


def on_signal(signum: int, frame: object) -> None:
    """The command line's handler of SIGINT, SIGTERM and SIGHUP: raise :class:`Interrupted` at
    once, or, inside a :func:`critical_section`, as the section ends."""
    if _Signals.depth:
        _Signals.pending = _Signals.pending or signum
    else:
        raise Interrupted(signum)


@contextmanager
def critical_section() -> Iterator[None]:
    """Code a signal must not cut in two (a trial's transaction; waiting on futures,
    whose locks an exception raised inside would leave held): a SIGINT, SIGTERM or SIGHUP that
    arrives meanwhile raises :class:`Interrupted` when the block ends."""
    _Signals.depth += 1
    try:
        yield
    finally:
        _Signals.depth -= 1
        if not _Signals.depth and _Signals.pending is not None:
            signum, _Signals.pending = _Signals.pending, None
            raise Interrupted(signum)
