"""The compiled alias tables of a replay phase against the per-row reference."""

import numpy as np

from pcnav.core.alias import alias_table_reference, alias_tables


def test_alias_tables_equal_the_reference_row_by_row():
    rng = np.random.default_rng(0)
    lengths = rng.integers(0, 40, 300)
    lengths[:3] = [1, 8, 200]
    row_ptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    weights = np.exp(rng.uniform(-6.0, 0.0, row_ptr[-1]))
    rows = np.flatnonzero(lengths > 0)
    keep, alias = alias_tables(row_ptr, weights, rows)
    for i in rows:
        lo, hi = row_ptr[i], row_ptr[i + 1]
        ref_keep, ref_alias = alias_table_reference(weights[lo:hi])
        assert np.array_equal(keep[lo:hi], ref_keep)
        assert np.array_equal(alias[lo:hi], ref_alias + lo)
    assert (keep < 1.0).sum() > 1000
