"""The path-matrix replay kernel: the replay tables packed for it, and its event loop.

:func:`kernel_events` performs the events of :func:`pcnav.core.replay.replay`, the same
events with bit-identical V and Q as the plain-Python reference there. What makes it
fast is the layout (:func:`packed_tables`) and the arithmetic on it:

- one 8-byte word per cell (its first alias slot, its number of slots, the length of
  its activation row) and one 16-byte record per alias slot (the keep threshold and
  both outcomes: target, action, goal and free flags), so that a draw reads a word and
  a record. Narrow records keep the tables of a large explored world in the core's L2
  cache: the per-event cost then barely grows with the world (``benchmarks/scale.py``);
- the centre activations padded to the longest row with weight 0 on one extra entry
  of V held at 0, so that every sum over a row has the same length: a sum that starts
  at +0.0 is never -0.0, and adding +0.0 to it changes no bit. Their weights are
  stored once each (a regular place-cell grid has a few hundred distinct ones) and
  referred to by a 16-bit code where there are at most 2^16 of them;
- unsigned indices (no negative-index wraparound) and the PRNG state in registers;
- the draw without its fraction: x = u n_i as in the reference, slot k = int(x), and
  x - k < keep exactly when x is below the slot's threshold (:func:`keep_thresholds`).
  As u <= 1 - 2^-53, u n_i rounds below n_i: the reference's clamp to slot n_i - 1
  never acts.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pcnav.core.kernels import TWO_M53, learn, shift_row, xoshiro_step

END_RULES = ("goal", "loop", "dead_end", "length", "budget")
"""How a sequence can end, in the order of ReplayStats.ends."""
GOAL, LOOP, DEAD_END, LENGTH, BUDGET = range(len(END_RULES))

_LOW32 = np.uint64(0xFFFFFFFF)
_TARGET_BITS, _COUNT_BITS, _LENGTH_BITS = 27, 24, 8
_TARGET = np.uint64((1 << _TARGET_BITS) - 1)
_ACTION_SHIFT, _GOAL_BIT, _FREE_BIT = np.uint64(27), np.uint64(1 << 30), np.uint64(1 << 31)
_COUNT_SHIFT, _LENGTH_SHIFT = np.uint64(32), np.uint64(56)
_COUNT = np.uint64((1 << _COUNT_BITS) - 1)


class PackedTables(NamedTuple):
    """The replay tables (:class:`pcnav.core.replay.ReplayTables`) as the kernel reads them.

    cell (N,) uint64, cell i's first alias slot | its number of slots n_i << 32 | the
    length of its activation row << 56. slot (2 P,) uint64, two words per slot m (the
    pairs' order): the bits of its keep threshold (a float64); the outcome kept | the
    outcome aliased << 32, each target j | action << 27 | goal(j) << 30 | free(i, action)
    << 31. next_rows (2 P,) uint32: both outcomes' next-state rows. act_idx (N width,)
    uint32 and act_code (N width,) uint16 or uint32: the centre activations, row i at
    [i width, (i + 1) width), padded with index N and weight 0; weight n is
    weights[act_code[n]].
    """

    cell: np.ndarray
    slot: np.ndarray
    next_rows: np.ndarray
    act_idx: np.ndarray
    weights: np.ndarray
    act_code: np.ndarray
    width: np.uint64


def packed_tables(tables, free: np.ndarray, reverse: bool = False) -> PackedTables:
    """The kernel's layout of ``tables`` (ReplayTables; reverse: reverse replay's); free
    (N, 8) bool, the actions an event may teach the actor at each cell's centre."""
    n = len(tables.row_ptr) - 1
    counts = np.diff(tables.row_ptr)
    lengths = np.diff(tables.act_ptr)
    width = int(lengths.max())
    for what, value, bits in (("place cells", n, _TARGET_BITS), ("pairs", len(tables.targets), 32),
                              ("pairs from one cell", counts.max(), _COUNT_BITS),
                              ("place cells active at one centre", width, _LENGTH_BITS)):
        if value >= 1 << bits:
            raise ValueError(f"replay kernel: {value} {what}, more than its {bits}-bit field holds")
    state = tables.targets if reverse else np.repeat(np.arange(n), counts)  # each event's
    outcome = (tables.targets.astype(np.uint64)
               | tables.actions.astype(np.uint64) << _ACTION_SHIFT
               | np.where(tables.terminal, _GOAL_BIT, np.uint64(0))
               | np.where(free[state, tables.actions], _FREE_BIT, np.uint64(0)))
    first = np.repeat(tables.row_ptr[:-1], counts)
    threshold = keep_thresholds(tables.keep, np.arange(len(tables.keep)) - first)
    slot = np.stack([threshold.view(np.uint64), outcome | outcome[tables.alias] << np.uint64(32)],
                    axis=1)
    next_rows = np.stack([tables.next_row, tables.next_row[tables.alias]], axis=1)
    start = np.arange(n) * width
    at = np.arange(len(tables.act_idx)) + np.repeat(start - tables.act_ptr[:-1], lengths)
    act_idx = np.full(n * width, n, dtype=np.uint32)
    act_p = np.zeros(n * width)
    act_idx[at] = tables.act_idx
    act_p[at] = tables.act_p
    weights, act_code = np.unique(act_p, return_inverse=True)
    cell = (tables.row_ptr[:-1].astype(np.uint64) | counts.astype(np.uint64) << _COUNT_SHIFT
            | lengths.astype(np.uint64) << _LENGTH_SHIFT)
    return PackedTables(cell, slot.ravel(), next_rows.ravel().astype(np.uint32), act_idx,
                        weights, act_code.astype(np.uint16 if len(weights) <= 1 << 16
                                                 else np.uint32), np.uint64(width))


def keep_thresholds(keep: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """The least float64 t >= k + keep for each slot k (an integer) and its keep in [0, 1]:
    for a float x in [k, k + 1), x - k is exact, so x - k < keep exactly when x < t."""
    t = slots + keep
    return np.where(t - slots < keep, np.nextafter(t, np.inf), t)


@numba.njit(inline="always")
def _policy_draw(u, first, count, slot, weight, Q, act_idx, weights, act_code, a0, row_length,
                 preference, factor, odds):
    """The pair drawn by the uniform u among cell i's ``count`` pairs from ``first``, with
    probability exp(c_ij + Q_a(p_i)) / sum_k exp(c_ik + Q_a_k(p_i)) (``follow_policy``):
    Q_a(p_i) the actor's preferences at i's centre (its activation row from a0). Each
    pair's odds are its weight exp(c_ij - max_k c_ik) times exp(Q_a(p_i) - the row's
    greatest Q_a), one exp per action. Fills the scratch arrays preference and factor
    (8,) and odds (>= count,)."""
    preference[:] = 0.0
    for n in range(a0, a0 + row_length):
        k, p = act_idx[n], weights[act_code[n]]
        for a in range(8):
            preference[a] += p * Q[k, a]
    top = -np.inf
    for m in range(first, first + count):
        top = max(top, preference[(slot[2 * m + 1] >> _ACTION_SHIFT) & np.uint64(7)])
    factor[:] = -1.0
    total = 0.0
    for m in range(count):
        a = (slot[2 * (first + m) + 1] >> _ACTION_SHIFT) & np.uint64(7)
        if factor[a] < 0.0:
            factor[a] = math.exp(preference[a] - top)
        odds[m] = weight[first + m] * factor[a]
        total += odds[m]
    x = u * total
    acc = 0.0
    for m in range(count - 1):
        acc += odds[m]
        if x < acc:
            return first + m
    return first + count - 1


@numba.njit(cache=True, error_model="numpy")
def _replay_kernel(cell, slot, next_rows, act_idx, weights, act_code, width, startable, next_ptr,
                   next_idx, next_p, to_centres, V, Q, gamma, alpha_v, alpha_q, policy_gradient,
                   bound, shift, budget, max_length, state, ends, events, sequences, stop,
                   reverse, weight, follow_policy, max_pairs):
    """The event loop from ``events`` events and ``sequences`` sequences done, until the
    first sequence that ends at or after ``stop`` (<= budget) events; updates V (N + 1,:
    the last entry is the padding's 0), Q, state and ends (5,) in place; returns
    (events, sequences). next_ptr, next_idx, next_p: the next states' activations (CSR),
    read unless to_centres. reverse: the event drawn from cell i to j is j -> i.
    follow_policy: draw by :func:`_policy_draw` (weight (pairs,), exp(c_ij - max_k c_ik);
    max_pairs, the most pairs of a row) rather than the alias tables."""
    n_start = startable.shape[0]
    threshold = slot.view(np.float64)
    in_sequence = np.full(V.shape[0], -1, dtype=np.int64)  # id of the last sequence holding it
    pi = np.empty(8)
    row_idx, row_p = np.empty(width, dtype=np.uint32), np.empty(width)  # for learn
    preference, factor, odds = np.empty(8), np.empty(8), np.empty(max_pairs)  # _policy_draw
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    one, two = np.uint64(1), np.uint64(2)
    while events < stop:
        top, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
        i = np.uint64(startable[min(int(np.float64(top) * TWO_M53 * n_start), n_start - 1)])
        in_sequence[i] = sequences
        length = 0
        while True:
            c = cell[i]
            n_pairs = np.float64((c >> _COUNT_SHIFT) & _COUNT)
            if n_pairs == 0.0:
                ends[DEAD_END] += 1
                break
            top, s0, s1, s2, s3 = xoshiro_step(s0, s1, s2, s3)
            if follow_policy:
                m = two * np.uint64(_policy_draw(
                    np.float64(top) * TWO_M53, int(c & _LOW32), int(n_pairs), slot, weight,
                    Q, act_idx, weights, act_code, i * width, c >> _LENGTH_SHIFT, preference,
                    factor, odds))
                kept = True
            else:
                x = np.float64(top) * TWO_M53 * n_pairs  # u n_i < n_i: no clamp needed
                m = two * ((c & _LOW32) + np.uint64(x))
                kept = x < threshold[m]
            word = slot[m + one] & _LOW32 if kept else slot[m + one] >> np.uint64(32)
            j = word & _TARGET
            if in_sequence[j] == sequences:
                ends[LOOP] += 1
                break
            # TD(0) with s = centre of e and s' = the pair's next state, weights before the
            # update. (Written out rather than through state_value/learn: faster here.)
            e, other = (j, i) if reverse else (i, j)
            a0 = e * width
            v_s = 0.0
            for n in range(a0, a0 + width):
                v_s += weights[act_code[n]] * V[act_idx[n]]
            goal = word & _GOAL_BIT
            if goal:
                delta = 1.0 - v_s
            else:
                v_next = 0.0
                if to_centres:  # s' = centre of the other: the padded centre table, faster
                    b0 = other * width
                    for n in range(b0, b0 + width):
                        v_next += weights[act_code[n]] * V[act_idx[n]]
                else:
                    r = np.uint64(next_rows[m if kept else m + one])
                    for n in range(next_ptr[r], next_ptr[r + one]):
                        v_next += next_p[n] * V[next_idx[n]]
                delta = gamma * v_next - v_s
            a = (word >> _ACTION_SHIFT) & np.uint64(7)
            alpha_a = alpha_q if word & _FREE_BIT else 0.0  # a blocked action: critic only
            row_length = (cell[e] if reverse else c) >> _LENGTH_SHIFT
            if policy_gradient:
                for n in range(row_length):
                    row_idx[n] = act_idx[a0 + n]
                    row_p[n] = weights[act_code[a0 + n]]
                learn(V, Q, 0, row_length, row_idx, row_p, a, delta, alpha_v, alpha_a, True,
                      0.0 if shift else bound, pi)
                if shift:
                    for n in range(row_length):
                        shift_row(Q, row_idx[n], bound)
            else:  # learn's 'td' rule, its two loops in one
                g_q = alpha_a * delta
                g_v = alpha_v * delta
                for n in range(a0, a0 + row_length):
                    k, p = act_idx[n], weights[act_code[n]]
                    q = Q[k, a] + g_q * p
                    if shift and abs(q) > bound:
                        Q[k, a] = q
                        shift_row(Q, k, bound)
                    else:
                        Q[k, a] = min(max(q, -bound), bound) if bound > 0.0 else q
                    V[k] += g_v * p
            events += 1
            length += 1
            in_sequence[j] = sequences
            if goal and not reverse:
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
                  shift: bool, state: np.ndarray, ends: np.ndarray, reverse: bool,
                  follow_policy: bool, chunk: int) -> tuple[int, int]:
    """``budget`` events on ``tables`` (ReplayTables) from the PRNG ``state``, updating
    ac.V / ac.Q, state and ends in place; returns (events, sequences). bound > 0 keeps
    the changed actor weights within [-bound, bound]: by clipping, or (shift) by
    :func:`pcnav.core.kernels.shift_row`; shift needs bound > 0. reverse: the tables are
    reverse replay's (:func:`pcnav.core.replay.replay_tables`); follow_policy: draws follow
    the actor (:func:`_policy_draw`; forward replay only).

    The kernel runs in chunks: each call ends at the first sequence end after ``chunk``
    more events, so no sequence is cut in two and only the PRNG state and the counters
    carry over (a sequence never revisits a cell: it overshoots by fewer events than
    there are cells).
    """
    lc = ac.cfg
    to_centres = tables.next_ptr is tables.act_ptr  # see replay_tables
    packed = packed_tables(tables, free, reverse)
    next_table = (tables.next_ptr.astype(np.uint64), tables.next_idx.astype(np.uint64),
                  tables.next_p)
    V = np.append(ac.V, 0.0)  # the padding's weight, 0 throughout
    max_pairs = max(int(np.diff(tables.row_ptr).max()), 1)  # _policy_draw's scratch
    events = sequences = 0
    try:
        while events < budget:
            events, sequences = _replay_kernel(
                *packed, tables.startable, *next_table, to_centres, V, ac.Q,
                float(lc.gamma), float(lc.alpha_v), float(lc.alpha_q),
                lc.actor_rule == "policy-gradient", bound, shift, budget, max_length, state,
                ends, events, sequences, min(budget, events + chunk), reverse,
                tables.weight, follow_policy, max_pairs)
    finally:
        ac.V[:] = V[:-1]
    return int(events), int(sequences)
