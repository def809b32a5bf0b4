"""Progress bars (tqdm, on stderr) whose final 100 % line is drawn once. Off a terminal
(stderr to a log file or a pipe), where every redraw is one more line of the log, a bar
is redrawn at most every :data:`LOG_INTERVAL` seconds."""

from __future__ import annotations

import sys

from tqdm import tqdm

LOG_INTERVAL = 30.0
"""Seconds between two redraws of a bar off a terminal."""


def on_terminal() -> bool:
    """Whether stderr, where the bars go, is a terminal."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced by an object without it, or closed
        return False


def redraw_interval(terminal: float = 1.0) -> float:
    """How often a bar that shows elapsed time is redrawn: every ``terminal`` seconds on
    a terminal, every :data:`LOG_INTERVAL` seconds off one."""
    return terminal if on_terminal() else LOG_INTERVAL


def progress_bar(total: int, unit: str, *, initial: int = 0, enabled: bool = True) -> tqdm:
    """A progress bar on stderr; advance it with :func:`advance`."""
    return tqdm(total=total, initial=initial, unit=unit, file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, mininterval=redraw_interval(0.1))


def advance(bar: tqdm) -> None:
    """One more unit done. The last one is left to the bar's close(), which draws the
    final line anyway: drawn here too, it would appear twice."""
    if bar.total is not None and bar.n + 1 >= bar.total:
        bar.n += 1
    else:
        bar.update(1)
