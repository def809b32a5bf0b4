"""Long event loops in chunks: a numba kernel cannot be interrupted while it runs, so a
replay phase calls its kernel on successive chunks of its budget, carrying the kernel's
state (PRNG state, queue, counters) from one chunk to the next, and a signal (SIGINT,
SIGTERM) stops it between two chunks, a fraction of a second after it arrives. The
events, and so V and Q, are those of one call over the whole budget, bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterator


def chunks(budget: int, size: int) -> Iterator[int]:
    """The lengths of successive chunks of ``budget`` events, each at most ``size``."""
    done = 0
    while done < budget:
        n = min(size, budget - done)
        yield n
        done += n
