"""The pcnav command line: experiments, worlds, animations and the studies beyond them.

Every command ends in one of three ways (the error boundary of :func:`main`):

- done: its exit status (0; 1 when ``pcnav run`` finds the path-matrix property fails);
- any exception: one line ``pcnav: error: <file or field>: <reason>`` on stderr and exit
  status 2 (``pcnav --debug`` re-raises exceptions that are not bad input, with their
  traceback);
- SIGINT, SIGTERM or SIGHUP (its terminal closed): the command stops (a sweep's workers
  with it), keeps what is whole, says so in one line and exits 128 + the signal number
  (130, 143, 129). Whatever else ends it (SIGKILL, SIGQUIT), its local workers end too
  (pcnav.experiment.backend).

A reader that leaves early (``pcnav run ... | head -1``) does not stop a command: what
it would have printed goes nowhere and the command finishes.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sqlite3
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from pcnav import __version__
from pcnav.cli.options import described
from pcnav.errors import Interrupted, PcnavError, on_signal

COMMANDS = (
    "pcnav.cli.run",
    "pcnav.cli.world",
    "pcnav.cli.animate",
    "pcnav.cli.config",
    "pcnav.cli.stuck",
    "pcnav.cli.budget_curve",
    "pcnav.cli.noise_sweep",
    "pcnav.cli.generalization",
    "pcnav.cli.compare_rl",
    "pcnav.cli.change",
    "pcnav.cli.compare",
    "pcnav.cli.listing",
    "pcnav.cli.plot",
    "pcnav.cli.export",
)
"""Modules that each add one sub-command through ``register(subparsers)``."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pcnav", **described(__doc__))
    parser.add_argument("--version", action="version", version=f"pcnav {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error instead of one line")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def error_line(err: BaseException) -> str:
    """The one-line message of an exception that escaped a command."""
    if isinstance(err, PcnavError):
        text = str(err)
    elif isinstance(err, OSError) and err.filename is not None:
        text = f"{err.filename}: {err.strerror or err}"
    elif isinstance(err, sqlite3.Error):
        text = f"results database: {err}"
    elif isinstance(err, RecursionError):
        text = "input nested too deeply to read"
    elif isinstance(err, MemoryError):
        text = "out of memory"
    else:
        text = f"internal error: {type(err).__name__}: {err} (pcnav --debug shows where)"
    return "pcnav: error: " + " ".join(text.split())


class PipeSafeStream:
    """A text stream (stdout) that outlives its reader: once the pipe breaks, what is
    written goes to /dev/null, so the command runs on and its files are still written."""

    def __init__(self, stream: Any):
        self._stream = stream

    def _reader_left(self) -> None:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, self._stream.fileno())  # also for the interpreter's last flush
        finally:
            os.close(devnull)

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._reader_left()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._reader_left()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def command_environment() -> Iterator[None]:
    """While a command runs: SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (see
    :func:`pcnav.errors.on_signal`), and stdout survives a reader that leaves. Both are
    restored afterwards."""
    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    if threading.current_thread() is not threading.main_thread():
        signals = ()  # only the main thread may handle signals
    saved = {s: signal.signal(s, on_signal) for s in signals}
    stdout, sys.stdout = sys.stdout, PipeSafeStream(sys.stdout)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stdout = stdout
        for s, handler in saved.items():
            signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with command_environment():
            return int(args.func(args) or 0)
    except Interrupted as stop:
        name = signal.Signals(stop.signum).name
        print(f"pcnav: stopped by {name}; what was finished is kept (rerunning a sweep "
              "resumes it)", file=sys.stderr)
        return 128 + stop.signum
    except Exception as err:
        if args.debug and not isinstance(err, PcnavError):
            raise
        print(error_line(err), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
