"""Prioritised sweeping over the path matrix's transitions (Sutton & Barto, section 8.4).

The model is the path matrix: each replayable pair m = (i -> j) (c_ij > T, i's
field not containing the goal) is a transition from the centre of i, with the
action closest to p_j - p_i, to the pair's next state (the centre of j, or one step
away with one-step transitions), terminal with reward 1 when the goal lies in j's
field. Its priority is |delta_m|, the TD error it would have now. A replay phase:

1. queue every pair with |delta_m| > theta (``priority_threshold``);
2. one event: take the pair with the largest priority (ties: the lowest pair
   index), apply the online TD(0) update to it, then recompute the priority of
   the pairs leaving i (V(p_i) changed) and of i's predecessors, the pairs k -> i,
   (re-)queueing those above theta and dropping the others;
3. repeat until the budget is spent or the queue is empty (``converged``).

With function approximation an update at p_i also changes V at neighbouring
centres; those pairs keep their earlier priority until they are recomputed (the
textbook rule re-queues predecessors only). The kernel keeps the queue in an
indexed binary max-heap (O(log P) per change); the plain-Python reference scans
every priority for the maximum. Both give bit-identical V and Q.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from pcnav.core.actor_critic import ActorCritic
from pcnav.core.chunks import chunks
from pcnav.core.kernels import learn, learn_reference, state_value, state_value_reference
from pcnav.core.replay import ReplayStats, ReplayTables


class SweepModel:
    """The transitions of one replay phase, from :func:`pcnav.core.replay.replay_tables`.

    source (P,) int64: cell i of each pair; eligible (P,) bool: i's field does not
    contain the goal; pred_ptr (N + 1,), pred_pairs: the pairs entering each cell (CSR).
    """

    def __init__(self, tables: ReplayTables):
        self.tables = tables
        n = len(tables.row_ptr) - 1
        self.source = np.repeat(np.arange(n), np.diff(tables.row_ptr)).astype(np.int64)
        self.eligible = ~tables.goal_cell[self.source]
        order = np.argsort(tables.targets, kind="stable")
        self.pred_pairs = order.astype(np.int64)
        self.pred_ptr = np.searchsorted(tables.targets[order], np.arange(n + 1)).astype(np.int64)


# ------------------------------------------------------------------ the kernel
@numba.njit(inline="always")
def _before(prio, a, b):
    """Pair a comes out of the queue before pair b: higher priority, then lower index."""
    return prio[a] > prio[b] or (prio[a] == prio[b] and a < b)


@numba.njit
def _sift_up(heap, pos, prio, k):
    m = heap[k]
    while k > 0:
        parent = (k - 1) >> 1
        if not _before(prio, m, heap[parent]):
            break
        heap[k] = heap[parent]
        pos[heap[k]] = k
        k = parent
    heap[k] = m
    pos[m] = k


@numba.njit
def _sift_down(heap, pos, prio, k, size):
    m = heap[k]
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and _before(prio, heap[c + 1], heap[c]):
            c += 1
        if not _before(prio, heap[c], m):
            break
        heap[k] = heap[c]
        pos[heap[k]] = k
        k = c
    heap[k] = m
    pos[m] = k


@numba.njit
def _set_priority(heap, pos, prio, size, m, value, theta):
    """Queue pair m with priority value if value > theta, else drop it; returns the size."""
    if value > theta:
        if pos[m] < 0:
            prio[m] = value
            heap[size] = m
            pos[m] = size
            size += 1
            _sift_up(heap, pos, prio, size - 1)
        else:
            old = prio[m]
            prio[m] = value
            if value > old:
                _sift_up(heap, pos, prio, pos[m])
            else:
                _sift_down(heap, pos, prio, pos[m], size)
    elif pos[m] >= 0:
        k = pos[m]
        pos[m] = -1
        size -= 1
        if k < size:
            last = heap[size]
            heap[k] = last
            pos[last] = k
            _sift_up(heap, pos, prio, k)
            _sift_down(heap, pos, prio, pos[last], size)
    return size


@numba.njit(inline="always")
def _delta(V, m, i, targets, goal_cell, act_ptr, act_idx, act_p, next_ptr, next_idx, next_p,
           next_row, gamma):
    v_s = state_value(V, act_ptr, act_idx, act_p, i)
    if goal_cell[targets[m]]:
        return 1.0 - v_s
    return gamma * state_value(V, next_ptr, next_idx, next_p, next_row[m]) - v_s


@numba.njit(cache=True, error_model="numpy")
def _fill_queue(targets, goal_cell, act_ptr, act_idx, act_p, next_ptr, next_idx, next_p,
                next_row, source, eligible, V, gamma, theta, heap, pos, prio):
    """Queue every eligible pair by |delta| (heap, pos, prio filled in place); returns
    the queue's size."""
    size = 0
    for m in range(targets.shape[0]):
        if eligible[m]:
            d = _delta(V, m, source[m], targets, goal_cell, act_ptr, act_idx, act_p,
                       next_ptr, next_idx, next_p, next_row, gamma)
            size = _set_priority(heap, pos, prio, size, m, abs(d), theta)
    return size


@numba.njit(cache=True, error_model="numpy")
def _sweep_kernel(row_ptr, targets, actions, goal_cell, act_ptr, act_idx, act_p, next_ptr,
                  next_idx, next_p, next_row, source, eligible, pred_ptr, pred_pairs, V, Q, gamma,
                  alpha_v, alpha_q, policy_gradient, bound, theta, budget, centre_next,
                  heap, pos, prio, size):
    """At most ``budget`` events of the prioritised-sweeping loop on the queue (heap,
    pos, prio, size; see :func:`_fill_queue`); updates V, Q and the queue in place;
    returns the events and the queue's size.

    centre_next: the next state of pair i -> j is the centre of j (its row in the
    next-state table is j's row in the centre table)."""
    pi = np.empty(8)
    events = 0
    while events < budget and size > 0:
        m = heap[0]
        size = _set_priority(heap, pos, prio, size, m, -1.0, theta)  # pop
        i = source[m]
        d = _delta(V, m, i, targets, goal_cell, act_ptr, act_idx, act_p, next_ptr, next_idx,
                   next_p, next_row, gamma)
        learn(V, Q, act_ptr[i], act_ptr[i + 1], act_idx, act_p, actions[m], d, alpha_v,
              alpha_q, policy_gradient, bound, pi)
        events += 1
        # V(p_i), the same for every pair leaving i and, with centre transitions, the
        # next state's value of every pair entering i: computed once (same arithmetic).
        v_i = state_value(V, act_ptr, act_idx, act_p, i)
        for m2 in range(row_ptr[i], row_ptr[i + 1]):
            if eligible[m2]:
                if goal_cell[targets[m2]]:
                    d = 1.0 - v_i
                else:
                    d = gamma * state_value(V, next_ptr, next_idx, next_p, next_row[m2]) - v_i
                size = _set_priority(heap, pos, prio, size, m2, abs(d), theta)
        for n in range(pred_ptr[i], pred_ptr[i + 1]):
            m2 = pred_pairs[n]
            if eligible[m2]:
                if centre_next and not goal_cell[i]:
                    d = gamma * v_i - state_value(V, act_ptr, act_idx, act_p, source[m2])
                else:
                    d = _delta(V, m2, source[m2], targets, goal_cell, act_ptr, act_idx, act_p,
                               next_ptr, next_idx, next_p, next_row, gamma)
                size = _set_priority(heap, pos, prio, size, m2, abs(d), theta)
    return events, size


# ------------------------------------------------------- plain-Python reference
def _reference_loop(t: dict, ac: ActorCritic, theta: float, budget: int, bound: float) -> int:
    """The same events with a plain list of priorities (None: not queued), scanned for
    the maximum at every event."""
    V, Q = ac.V.tolist(), ac.Q.tolist()
    lc = ac.cfg
    policy_gradient = lc.actor_rule == "policy-gradient"

    def delta(m: int) -> float:
        i = t["source"][m]
        v_s = state_value_reference(V, t["act_ptr"], t["act_idx"], t["act_p"], i)
        if t["goal_cell"][t["targets"][m]]:
            return 1.0 - v_s
        return lc.gamma * state_value_reference(V, t["next_ptr"], t["next_idx"],
                                                t["next_p"], t["next_row"][m]) - v_s

    def requeue(m: int) -> None:
        if t["eligible"][m]:
            d = abs(delta(m))
            priority[m] = d if d > theta else None

    priority: list[float | None] = [None] * len(t["targets"])
    for m in range(len(priority)):
        requeue(m)
    events = 0
    while events < budget:
        queued = [(p, -m) for m, p in enumerate(priority) if p is not None]
        if not queued:
            break
        m = -max(queued)[1]
        priority[m] = None
        i = t["source"][m]
        learn_reference(V, Q, t["act_ptr"][i], t["act_ptr"][i + 1], t["act_idx"], t["act_p"],
                        t["actions"][m], delta(m), lc.alpha_v, lc.alpha_q, policy_gradient,
                        bound)
        events += 1
        for m2 in range(t["row_ptr"][i], t["row_ptr"][i + 1]):
            requeue(m2)
        for n in range(t["pred_ptr"][i], t["pred_ptr"][i + 1]):
            requeue(t["pred_pairs"][n])
    ac.V[:] = V
    ac.Q[:] = Q
    return events


def _centre_next(tables: ReplayTables) -> bool:
    """Whether each pair's next state is its target's centre (the paper's transitions)."""
    return bool(np.array_equal(tables.next_row, tables.targets)
                and np.array_equal(tables.next_ptr, tables.act_ptr)
                and np.array_equal(tables.next_idx, tables.act_idx)
                and np.array_equal(tables.next_p, tables.act_p))


CHUNK_EVENTS = 1 << 16
"""Events per kernel call (~0.15 s; see :mod:`pcnav.core.chunks`)."""


def prioritized_sweeping(tables: ReplayTables, actor_critic: ActorCritic, budget: int,
                         theta: float, bound: float = 0.0, reference: bool = False,
                         chunk: int = CHUNK_EVENTS) -> ReplayStats:
    """At most ``budget`` prioritised-sweeping events on the tables' pairs; updates V/Q.

    theta: the priority threshold (>= 0); bound > 0: actor weights clipped to
    [-bound, bound] after each update. Deterministic: no random draw at all.
    reference=True runs the plain-Python loop (slow; for tests). The kernel runs at most
    ``chunk`` events at a time, its queue carried over (the same events).
    """
    start = time.perf_counter()
    model = SweepModel(tables)
    lc = actor_critic.cfg
    if reference:
        arrays = {name: getattr(tables, name).tolist() for name in ReplayTables._fields}
        arrays.update(source=model.source.tolist(), eligible=model.eligible.tolist(),
                      pred_ptr=model.pred_ptr.tolist(), pred_pairs=model.pred_pairs.tolist())
        events = _reference_loop(arrays, actor_critic, float(theta), int(budget), float(bound))
    else:
        t, n_pairs = tables, len(tables.targets)
        heap, pos, prio = (np.empty(n_pairs, dtype=np.int64), np.full(n_pairs, -1, np.int64),
                           np.zeros(n_pairs))
        size = _fill_queue(t.targets, t.goal_cell, t.act_ptr, t.act_idx, t.act_p, t.next_ptr,
                           t.next_idx, t.next_p, t.next_row, model.source, model.eligible,
                           actor_critic.V, float(lc.gamma), float(theta), heap, pos, prio)
        events, centre_next = 0, _centre_next(tables)
        for most in chunks(int(budget), chunk):
            done, size = _sweep_kernel(
                t.row_ptr, t.targets, t.actions, t.goal_cell, t.act_ptr, t.act_idx, t.act_p,
                t.next_ptr, t.next_idx, t.next_p, t.next_row, model.source, model.eligible,
                model.pred_ptr, model.pred_pairs, actor_critic.V, actor_critic.Q,
                float(lc.gamma), float(lc.alpha_v), float(lc.alpha_q),
                lc.actor_rule == "policy-gradient", float(bound), float(theta), most,
                centre_next, heap, pos, prio, size)
            events += int(done)
            if done < most:  # the queue ran empty
                break
    stats = ReplayStats(events=events, sequences=events,
                        mean_sequence_length=1.0 if events else 0.0,
                        converged=events < budget)
    stats.seconds = time.perf_counter() - start
    return stats
