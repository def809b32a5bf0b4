"""Progress bars (tqdm, on stderr) whose final 100 % line is drawn once."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: int, unit: str, *, initial: int = 0, enabled: bool = True) -> tqdm:
    """A progress bar on stderr; advance it with :func:`advance`."""
    return tqdm(total=total, initial=initial, unit=unit, file=sys.stderr, disable=not enabled,
                dynamic_ncols=True)


def advance(bar: tqdm) -> None:
    """One more unit done. The last one is left to the bar's close(), which draws the
    final line anyway: drawn here too, it would appear twice."""
    if bar.total is not None and bar.n + 1 >= bar.total:
        bar.n += 1
    else:
        bar.update(1)
