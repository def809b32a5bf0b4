"""Walker's alias tables of every row of a replay phase in one compiled call.

:func:`alias_tables` is :func:`alias_table_reference` (Vose's construction on Python
lists) applied to each row, the same operations in the same order, so the tables are
bit for bit the same; a phase over thousands of cells no longer pays a Python loop per
row.
"""

from __future__ import annotations

import numba
import numpy as np

from pcnav.core.arithmetic import pairwise_sum


@numba.njit(cache=True)
def alias_tables(row_ptr, weights, rows):
    """keep (L,) and alias (L,) int64 (absolute positions) for the rows ``rows`` of the
    CSR weights (row_ptr (N + 1,), weights (L,)); other positions keep themselves."""
    keep = np.ones(len(weights))
    alias = np.arange(len(weights))
    small = np.empty(len(weights), dtype=np.int64)
    large = np.empty(len(weights), dtype=np.int64)
    for i in rows:
        lo, hi = row_ptr[i], row_ptr[i + 1]
        n = hi - lo
        w = weights[lo:hi]
        scale = n / pairwise_sum(w, n)
        scaled = np.empty(n)
        for k in range(n):
            scaled[k] = w[k] * scale
        n_small = n_large = 0
        for k in range(n):
            if scaled[k] < 1.0:
                small[n_small] = k
                n_small += 1
            else:
                large[n_large] = k
                n_large += 1
        while n_small > 0 and n_large > 0:
            n_small -= 1
            k, big = small[n_small], large[n_large - 1]
            keep[lo + k], alias[lo + k] = scaled[k], lo + big
            scaled[big] -= 1.0 - scaled[k]
            if scaled[big] < 1.0:
                n_large -= 1
                small[n_small] = large[n_large]
                n_small += 1
    return keep, alias


def alias_table_reference(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Walker's alias table (Vose's construction) for drawing k with probability
    weights[k] / sum(weights): draw a slot k uniformly, keep it with probability
    keep[k], else take alias[k]. Returns keep (L,) and alias (L,) int64."""
    n = len(weights)
    scaled = weights * (n / weights.sum())
    keep = np.ones(n)
    alias = np.arange(n, dtype=np.int64)
    small = [k for k in range(n) if scaled[k] < 1.0]
    large = [k for k in range(n) if scaled[k] >= 1.0]
    while small and large:
        k, big = small.pop(), large[-1]
        keep[k], alias[k] = scaled[k], big
        scaled[big] -= 1.0 - scaled[k]
        if scaled[big] < 1.0:
            small.append(large.pop())
    return keep, alias  # slots left in either list keep themselves (rounding leftovers)
