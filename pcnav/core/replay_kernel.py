"""The path-matrix replay kernel: the replay tables packed for it, and its event loop.

:func:`kernel_events` performs the events of :func:`pcnav.core.replay.replay`, the same
events with bit-identical V and Q as the plain-Python reference there. What makes it
fast is the layout (:func:`packed_tables`) and the arithmetic on it:

- one record per cell (its alias slots, their number, its activation row) and one per
  alias slot (the keep threshold and both outcomes: target, action, goal and free
  flags, next-state row), so that a draw reads two records;
- the centre activations padded to the longest row with weight 0 on one extra entry
  of V held at 0, so that every sum over a row has the same length: a sum that starts
  at +0.0 is never -0.0, and adding +0.0 to it changes no bit;
- unsigned indices (no negative-index wraparound) and the PRNG state in registers;
- the draw without its fraction: x = u n_i as in the reference, slot k = int(x), and
  x - k < keep exactly when x is below the slot's threshold (:func:`keep_thresholds`).
  As u <= 1 - 2^-53, u n_i rounds below n_i: the reference's clamp to slot n_i - 1
  never acts.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from pcnav.core.kernels import TWO_M53, learn, xoshiro_step

END_RULES = ("goal", "loop", "dead_end", "length", "budget")
"""How a sequence can end, in the order of ReplayStats.ends."""
GOAL, LOOP, DEAD_END, LENGTH, BUDGET = range(len(END_RULES))

_LOW32 = np.uint64(0xFFFFFFFF)
_ACTION_SHIFT, _GOAL_BIT, _FREE_BIT = np.uint64(32), np.uint64(1 << 35), np.uint64(1 << 36)


class PackedTables(NamedTuple):
    """The replay tables (:class:`pcnav.core.replay.ReplayTables`) as the kernel reads them.

    cell (4 N,) uint64, four words per cell i: its first alias slot, the bits of its
    number of slots n_i as a float64, and its activation row [start, start + length) in
    act_idx / act_p. slot (4 P,) uint64, four words per slot m (the pairs' order): the
    bits of its keep threshold (a float64); the outcome kept and the outcome aliased,
    each target j | action << 32 | goal(j) << 35 | free(i, action) << 36; the two
    outcomes' next-state rows, kept | aliased << 32. act_idx (N width,) uint64, act_p
    (N width,): the centre activations, row i at [i width, (i + 1) width), padded with
    index N and weight 0.
    """

    cell: np.ndarray
    slot: np.ndarray
    act_idx: np.ndarray
    act_p: np.ndarray
    width: int


def packed_tables(tables, free: np.ndarray) -> PackedTables:
    """The kernel's layout of ``tables`` (ReplayTables); free (N, 8) bool, the actions
    an event may teach the actor at each cell's centre."""
    n = len(tables.row_ptr) - 1
    counts = np.diff(tables.row_ptr)
    rows = np.repeat(np.arange(n), counts)
    outcome = (tables.targets.astype(np.uint64)
               | tables.actions.astype(np.uint64) << _ACTION_SHIFT
               | np.where(tables.goal_cell[tables.targets], _GOAL_BIT, np.uint64(0))
               | np.where(free[rows, tables.actions], _FREE_BIT, np.uint64(0)))
    next_row = tables.next_row.astype(np.uint64)
    first = np.repeat(tables.row_ptr[:-1], counts)
    threshold = keep_thresholds(tables.keep, np.arange(len(tables.keep)) - first)
    slot = np.stack([threshold.view(np.uint64), outcome,
                     outcome[tables.alias], next_row | next_row[tables.alias] << np.uint64(32)],
                    axis=1)
    lengths = np.diff(tables.act_ptr)
    width = int(lengths.max())
    start = np.arange(n) * width
    at = np.arange(len(tables.act_idx)) + np.repeat(start - tables.act_ptr[:-1], lengths)
    act_idx = np.full(n * width, n, dtype=np.uint64)
    act_p = np.zeros(n * width)
    act_idx[at] = tables.act_idx
    act_p[at] = tables.act_p
    cell = np.stack([tables.row_ptr[:-1], counts.astype(np.float64).view(np.int64), start,
                     start + lengths], axis=1).astype(np.uint64)
    return PackedTables(cell.ravel(), slot.ravel(), act_idx, act_p, width)


def keep_thresholds(keep: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """The least float64 t >= k + keep for each slot k (an integer) and its keep in [0, 1]:
    for a float x in [k, k + 1), x - k is exact, so x - k < keep exactly when x < t."""
    t = slots + keep
    return np.where(t - slots < keep, np.nextafter(t, np.inf), t)


@numba.njit(cache=True, error_model="numpy")
def _replay_kernel(cell, slot, act_idx, act_p, width, startable, next_ptr, next_idx, next_p,
                   to_centres, V, Q, gamma, alpha_v, alpha_q, policy_gradient, bound, budget,
                   max_length, state, ends, events, sequences, stop):
    """The event loop from ``events`` events and ``sequences`` sequences done, until the
    first sequence that ends at or after ``stop`` (<= budget) events; updates V (N + 1,:
    the last entry is the padding's 0), Q, state and ends (5,) in place; returns
    (events, sequences). next_ptr, next_idx, next_p: the next states' activations (CSR),
    read unless to_centres."""
    n_start = startable.shape[0]
    n_slots = cell.view(np.float64)
    threshold = slot.view(np.float64)
    kept_word, alias_word, rows = np.uint64(1), np.uint64(2), np.uint64(3)
    in_sequence = np.full(V.shape[0], -1, dtype=np.int64)  # id of the last sequence holding it
    pi = np.empty(8)
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    four = np.uint64(4)
    while events < stop:
        top, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        i = np.uint64(startable[min(int(np.float64(top) * TWO_M53 * n_start), n_start - 1)])
        in_sequence[i] = sequences
        length = 0
        while True:
            c = four * i
            n_pairs = n_slots[c + np.uint64(1)]
            if n_pairs == 0.0:
                ends[DEAD_END] += 1
                break
            top, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            x = np.float64(top) * TWO_M53 * n_pairs  # u n_i < n_i: no clamp needed
            m = four * (cell[c] + np.uint64(x))
            kept = x < threshold[m]
            word = slot[m + kept_word] if kept else slot[m + alias_word]
            j = word & _LOW32
            if in_sequence[j] == sequences:
                ends[LOOP] += 1
                break
            # TD(0) with s = centre of i and s' = the pair's next state, weights before the
            # update. (Written out rather than through state_value/learn: faster here.)
            a0 = cell[c + np.uint64(2)]
            v_s = 0.0
            for n in range(a0, a0 + width):
                v_s += act_p[n] * V[act_idx[n]]
            goal = word & _GOAL_BIT
            if goal:
                delta = 1.0 - v_s
            else:
                v_next = 0.0
                if to_centres:  # s' = centre of j: the padded centre table, faster
                    b0 = cell[four * j + np.uint64(2)]
                    for n in range(b0, b0 + width):
                        v_next += act_p[n] * V[act_idx[n]]
                else:
                    r = slot[m + rows]
                    r = r & _LOW32 if kept else r >> np.uint64(32)
                    for n in range(next_ptr[r], next_ptr[r + np.uint64(1)]):
                        v_next += next_p[n] * V[next_idx[n]]
                delta = gamma * v_next - v_s
            a = (word >> _ACTION_SHIFT) & np.uint64(7)
            alpha_a = alpha_q if word & _FREE_BIT else 0.0  # a blocked action: critic only
            a1 = cell[c + np.uint64(3)]
            if policy_gradient:
                learn(V, Q, a0, a1, act_idx, act_p, a, delta, alpha_v, alpha_a, True, bound,
                      pi)
            else:  # learn's 'td' rule, its two loops in one
                g_q = alpha_a * delta
                g_v = alpha_v * delta
                for n in range(a0, a1):
                    q = Q[act_idx[n], a] + g_q * act_p[n]
                    Q[act_idx[n], a] = min(max(q, -bound), bound) if bound > 0.0 else q
                    V[act_idx[n]] += g_v * act_p[n]
            events += 1
            length += 1
            in_sequence[j] = sequences
            if goal:
                ends[GOAL] += 1
                break
            if events == budget:
                ends[BUDGET] += 1
                break
            if length == max_length:
                ends[LENGTH] += 1
                break
            i = j
        sequences += 1
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3
    return events, sequences


def kernel_events(tables, ac, free: np.ndarray, budget: int, max_length: int, bound: float,
                  state: np.ndarray, ends: np.ndarray, chunk: int) -> tuple[int, int]:
    """``budget`` events on ``tables`` (ReplayTables) from the PRNG ``state``, updating
    ac.V / ac.Q, state and ends in place; returns (events, sequences).

    The kernel runs in chunks: each call ends at the first sequence end after ``chunk``
    more events, so no sequence is cut in two and only the PRNG state and the counters
    carry over (a sequence never revisits a cell: it overshoots by fewer events than
    there are cells).
    """
    lc = ac.cfg
    to_centres = tables.next_ptr is tables.act_ptr  # see replay_tables
    packed = packed_tables(tables, free)
    next_table = (tables.next_ptr.astype(np.uint64), tables.next_idx.astype(np.uint64),
                  tables.next_p)
    V = np.append(ac.V, 0.0)  # the padding's weight, 0 throughout
    events = sequences = 0
    try:
        while events < budget:
            events, sequences = _replay_kernel(
                packed.cell, packed.slot, packed.act_idx, packed.act_p,
                np.uint64(packed.width), tables.startable, *next_table, to_centres, V, ac.Q,
                float(lc.gamma), float(lc.alpha_v), float(lc.alpha_q),
                lc.actor_rule == "policy-gradient", bound, budget, max_length, state, ends,
                events, sequences, min(budget, events + chunk))
    finally:
        ac.V[:] = V[:-1]
    return int(events), int(sequences)
