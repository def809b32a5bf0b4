"""Replay: offline learning from the path matrix between episodes (docs/model.md section 5).

A replay phase performs ``budget`` replay events. A sequence starts at a cell drawn
uniformly at random; one event from cell i draws j among C_i = {j != i : c_ij > T}
with probability exp(c_ij) / sum_{k in C_i} exp(c_ik), takes as state the centre
p_i, as action the heading closest to p_j - p_i, and applies the online TD(0)
update with s = p_i, s' = p_j (terminal, reward 1, when the goal lies in cell j's
field). A sequence ends ('goal') when it reaches a cell whose field contains the
goal, ('loop') when the drawn cell is already in the sequence -- that event is
neither learned from nor counted --, ('dead_end') when C_i is empty, ('length')
after cfg.max_sequence_events events, or ('budget') when the budget is spent.
Each sequence ends in exactly one way; after an event they are checked in the
order goal, budget, length.

Reverse replay (strategy 'reverse'): the same draws run backward. From cell j a
sequence draws a predecessor i among {i != j : c_ij > T, the goal outside i's field}
with probability exp(c_ij) / sum_k exp(c_kj), and learns the event i -> j, its state
p_i and s' = p_j, as forward replay would; then it goes on from i. A sequence starts at
any cell with a predecessor, drawn uniformly, the goal's cells included, and never
ends at the goal (it draws no cell whose field holds it): each event learns from a
value its sequence has just updated, so the goal's value travels a whole sequence in
one pass, where a forward sequence carries it one event.

Draws that follow the actor (cfg.follow_policy, forward replay only): j is drawn with
probability exp(c_ij + Q_a(p_i)) / sum_k exp(c_ik + Q_a_k(p_i)), Q_a(p_i) the actor's
preference at p_i for the pair's action before the event's update, so that replay
evaluates the policy learnt so far rather than the paper's random draws.

Choices written down here:
- Start cells are drawn uniformly among the *startable* cells (C_i not empty and
  the goal outside the field): a sequence started elsewhere would end at once with
  no event, so this is the same process without the empty draws. With no startable
  cell, replay returns at once.
- The states' activations are the normalised activations at the cell centres.
- With the 'policy-gradient' actor rule, pi(s) is the softmax of the preferences
  at p_i over all 8 actions (replay has no sensors, hence no mask, and no momentum).
- Randomness: the xoshiro256** stream of :mod:`pcnav.core.kernels`, seeded from the
  explicit ``seed``. Nothing reads numpy's or numba's global state, and the numba
  kernel and the plain-Python reference produce the same events and bit-identical V
  and Q.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import partial
from typing import NamedTuple

import numpy as np

from pcnav.config import ReplayConfig
from pcnav.core.actor_critic import N_ACTIONS, ActorCritic
from pcnav.core.alias import alias_tables
from pcnav.core.kernels import (
    learn_reference,
    seed_state,
    shift_row_reference,
    state_value_reference,
    uniform_reference,
)
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.replay_kernel import (
    BUDGET,
    DEAD_END,
    END_RULES,
    GOAL,
    LENGTH,
    LOOP,
    kernel_events,
)


@dataclass
class ReplayStats:
    """What one replay phase did: events learned from, sequences, how each ended,
    mean events per sequence, and wall-clock seconds (tables + events).

    Strategies without sequences (experience, prioritized) count every event as a
    sequence of one and leave ``ends`` at 0; ``converged`` is True when prioritized
    sweeping stopped before the budget because no |delta| exceeded its threshold.
    """

    events: int = 0
    sequences: int = 0
    ends: dict[str, int] = field(default_factory=lambda: dict.fromkeys(END_RULES, 0))
    mean_sequence_length: float = 0.0
    seconds: float = 0.0
    converged: bool = False


class ReplayTables(NamedTuple):
    """Everything the event loop reads, built once per replay phase.

    row_ptr (N + 1,): row i's replayable targets are targets[row_ptr[i]:row_ptr[i+1]]
    (c_ij > T); keep and alias, the row's alias table for drawing j with probability
    exp(c_ij) / sum_k exp(c_ik) (one uniform: its integer part picks a slot, its
    fraction decides keep or alias); actions, the action of each pair; weight, its
    exp(c_ij - max_k c_ik). goal_cell (N,) bool: the goal lies in the cell's field;
    terminal (pairs,) bool: the pair's s' is (the goal lies in the field of the cell it
    leads to). act_ptr, act_idx, act_p: the normalised
    activations at each cell centre (CSR). startable (S,) int64: cells a sequence can
    start at. Reverse tables (:func:`replay_tables` with reverse) hold in row j the
    predecessors i of j: pair (j, i) is the event i -> j.
    next_ptr, next_idx, next_p: normalised activations (CSR) of the next states s',
    and next_row (pairs,): the row of pair m's s' in them. With transitions to the
    centres these are the centre table itself (the same arrays) and the target j;
    with one-step transitions, one row per pair: the point one step from p_i along
    its action.
    """

    row_ptr: np.ndarray
    targets: np.ndarray
    keep: np.ndarray
    alias: np.ndarray
    actions: np.ndarray
    weight: np.ndarray
    goal_cell: np.ndarray
    terminal: np.ndarray
    act_ptr: np.ndarray
    act_idx: np.ndarray
    act_p: np.ndarray
    startable: np.ndarray
    next_ptr: np.ndarray
    next_idx: np.ndarray
    next_p: np.ndarray
    next_row: np.ndarray


def replay_tables(path_matrix: PathMatrix, cells: PlaceCells, goal, threshold: float,
                  step: float | None = None, reverse: bool = False) -> ReplayTables:
    """Per-row sampling tables and centre activations for one replay phase.

    step: None, the next state of the event i -> j is the centre p_j (docs/model.md
    section 5); a length (m), it is p_i + step * (cos theta_a, sin theta_a), the place one
    action away, as in the authors' simulator. reverse: row j draws among j's
    predecessors, for reverse replay (see the module's docstring).
    """
    n = path_matrix.n_cells
    goal_cell = cells.fields_containing(goal)
    strong = path_matrix.values > threshold
    source = path_matrix.rows[strong]
    target = path_matrix.indices[strong]
    c = path_matrix.values[strong]
    if reverse:  # grouped by j; no event leaves a cell whose field holds the goal
        kept = ~goal_cell[source]
        order = np.lexsort((source[kept], target[kept]))
        source, target, c = source[kept][order], target[kept][order], c[kept][order]
        rows, drawn = target, source
    else:
        rows, drawn = source, target
    row_ptr = np.searchsorted(rows, np.arange(n + 1)).astype(np.int64)
    counts = np.diff(row_ptr)
    # exp(c_ij - max_k c_ik): the row maximum is subtracted against overflow.
    nonempty = counts > 0
    row_max = np.zeros(len(c))
    if len(c):
        row_max = np.repeat(np.maximum.reduceat(c, row_ptr[:-1][nonempty]), counts[nonempty])
    weights = np.exp(c - row_max)
    keep, alias = alias_tables(row_ptr, weights, np.flatnonzero(nonempty))
    d = cells.centres[target] - cells.centres[source]
    actions = (np.rint(np.arctan2(d[:, 1], d[:, 0]) / (np.pi / 4)).astype(np.int64)
               % N_ACTIONS)
    startable = np.flatnonzero(nonempty if reverse else nonempty & ~goal_cell).astype(np.int64)
    centre = cells.centre_activations()
    if step is None:
        next_ptr, next_idx, next_p = centre.indptr, centre.indices, centre.normalised
        next_row = target
    else:
        heading = actions * (np.pi / 4)
        points = cells.centres[source] + step * np.stack([np.cos(heading), np.sin(heading)], 1)
        next_ptr, next_idx, next_p = sparse_activations(cells, points)
        next_row = np.arange(len(target))
    return ReplayTables(row_ptr, drawn.astype(np.int64), keep, alias, actions, weights, goal_cell,
                        goal_cell[target], centre.indptr, centre.indices, centre.normalised,
                        startable, next_ptr, next_idx.astype(np.int64), next_p,
                        next_row.astype(np.int64))


def sparse_activations(cells: PlaceCells, points: np.ndarray):
    """Normalised activations at points (M, 2) as CSR: ptr (M + 1,), idx, p."""
    rows = [cells.activations(xy) for xy in points]
    ptr = np.concatenate([[0], np.cumsum([len(r[0]) for r in rows])]).astype(np.int64)
    idx = np.concatenate([r[0] for r in rows] + [np.zeros(0, dtype=np.int64)]).astype(np.int64)
    p = np.concatenate([r[2] for r in rows] + [np.zeros(0)])
    return ptr, idx, p


CHUNK_EVENTS = 1 << 22
"""Events per kernel call (~0.15 s): a signal stops a replay phase between two calls
(:mod:`pcnav.core.chunks`)."""


def replay(path_matrix: PathMatrix, cells: PlaceCells, actor_critic: ActorCritic, goal,
           budget: int, cfg: ReplayConfig, seed: int, step: float | None = None,
           chunk: int = CHUNK_EVENTS, free: np.ndarray | None = None,
           reverse: bool = False) -> ReplayStats:
    """Perform ``budget`` replay events (numba kernel); updates actor_critic.V/Q in place.

    goal: (2,) metres. Learning parameters come from ``actor_critic.cfg``. step: the
    robot's step (m), used (and required) when cfg.transition is 'one-step'. The kernel
    runs about ``chunk`` events at a time (the same events; see
    :func:`pcnav.core.replay_kernel.kernel_events`).
    free: (N, 8) bool, the actions free at each cell's centre by the robot's own mask;
    an event whose action is blocked there teaches the critic only (None: every action
    is taught, the paper). reverse: reverse replay (the module's docstring).
    """
    return _run(path_matrix, cells, actor_critic, goal, budget, cfg, seed, step, free,
                reverse, partial(kernel_events, chunk=chunk))


def replay_reference(path_matrix: PathMatrix, cells: PlaceCells, actor_critic: ActorCritic,
                     goal, budget: int, cfg: ReplayConfig, seed: int,
                     step: float | None = None, free: np.ndarray | None = None,
                     reverse: bool = False) -> ReplayStats:
    """The same events as :func:`replay` in plain Python (slow; for tests and benchmarks)."""
    return _run(path_matrix, cells, actor_critic, goal, budget, cfg, seed, step, free,
                reverse, _reference_events)


def transition_step(cfg: ReplayConfig, step: float | None) -> float | None:
    """The length of a replayed transition: None (to the target's centre) or ``step``."""
    if cfg.transition == "centres":
        return None
    if step is None:
        raise ValueError("replay.transition = 'one-step' needs the robot's step length")
    return float(step)


def _run(path_matrix, cells, actor_critic, goal, budget, cfg, seed, step, free, reverse,
         events_fn) -> ReplayStats:
    start = time.perf_counter()
    stats = ReplayStats()
    state = seed_state(seed)
    if budget > 0:
        if reverse and cfg.follow_policy:
            raise ValueError("replay.follow_policy draws forward events only, not reverse")
        tables = replay_tables(path_matrix, cells, goal, cfg.threshold,
                               transition_step(cfg, step), reverse)
        if len(tables.startable):
            ends = np.zeros(len(END_RULES), dtype=np.int64)
            if free is None:
                free = np.ones((path_matrix.n_cells, N_ACTIONS), dtype=np.bool_)
            stats.events, stats.sequences = events_fn(
                tables, actor_critic, np.asarray(free, dtype=np.bool_), int(budget),
                int(cfg.max_sequence_events), float(cfg.actor_bound),
                cfg.bound_rule == "shift" and cfg.actor_bound > 0.0, state, ends, reverse,
                cfg.follow_policy)
            stats.ends = dict(zip(END_RULES, (int(e) for e in ends), strict=True))
            stats.mean_sequence_length = stats.events / stats.sequences
    stats.seconds = time.perf_counter() - start
    return stats


# ------------------------------------------------------ plain-Python reference
def _reference_events(tables: ReplayTables, ac: ActorCritic, free, budget, max_length, bound,
                      shift, state, ends, reverse, follow_policy):
    """The kernel's loop, one statement for one, on Python lists and ints."""
    (row_ptr, targets, keep, alias, actions, weight, _, terminal, act_ptr, act_idx, act_p,
     startable, next_ptr, next_idx, next_p, next_row) = (t.tolist() for t in tables)
    V, Q, free = ac.V.tolist(), ac.Q.tolist(), free.tolist()
    lc = ac.cfg
    gamma, alpha_v, alpha_q = float(lc.gamma), float(lc.alpha_v), float(lc.alpha_q)
    policy_gradient = lc.actor_rule == "policy-gradient"
    s = [int(x) for x in state]

    n_start = len(startable)
    in_sequence = [-1] * len(V)
    events = sequences = 0
    while events < budget:
        i = startable[min(int(uniform_reference(s) * n_start), n_start - 1)]
        in_sequence[i] = sequences
        length = 0
        while True:
            lo, hi = row_ptr[i], row_ptr[i + 1]
            if lo == hi:
                ends[DEAD_END] += 1
                break
            if follow_policy:
                m = _policy_draw_reference(uniform_reference(s), lo, hi, actions, weight,
                                           Q, act_ptr, act_idx, act_p, i)
            else:
                x = uniform_reference(s) * (hi - lo)
                slot = min(int(x), hi - lo - 1)
                m = lo + slot
                if x - slot >= keep[m]:
                    m = alias[m]
            j = targets[m]
            if in_sequence[j] == sequences:
                ends[LOOP] += 1
                break
            e = j if reverse else i  # the event's state: e -> the other
            v_s = state_value_reference(V, act_ptr, act_idx, act_p, e)
            if terminal[m]:
                delta = 1.0 - v_s
            else:
                delta = gamma * state_value_reference(V, next_ptr, next_idx, next_p,
                                                      next_row[m]) - v_s
            a = actions[m]
            learn_reference(V, Q, act_ptr[e], act_ptr[e + 1], act_idx, act_p, a, delta,
                            alpha_v, alpha_q if free[e][a] else 0.0, policy_gradient,
                            0.0 if shift else bound)
            if shift:
                for n in range(act_ptr[e], act_ptr[e + 1]):
                    shift_row_reference(Q[act_idx[n]], bound)
            events += 1
            length += 1
            in_sequence[j] = sequences
            if terminal[m] and not reverse:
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
    ac.V[:] = V
    ac.Q[:] = Q
    state[:] = s
    return events, sequences


def _policy_draw_reference(u, lo, hi, actions, weight, Q, act_ptr, act_idx, act_p, i):
    """The kernel's _policy_draw: pair m of row i with probability exp(c_m + Q_a_m(p_i))
    over the row, in the same order of operations."""
    preference = [0.0] * N_ACTIONS
    for n in range(act_ptr[i], act_ptr[i + 1]):
        for a in range(N_ACTIONS):
            preference[a] += act_p[n] * Q[act_idx[n]][a]
    top = max(preference[actions[m]] for m in range(lo, hi))
    factor = {a: math.exp(preference[a] - top) for a in set(actions[lo:hi])}
    odds = [weight[m] * factor[actions[m]] for m in range(lo, hi)]
    total = 0.0
    for o in odds:
        total += o
    x, acc = u * total, 0.0
    for m in range(hi - lo - 1):
        acc += odds[m]
        if x < acc:
            return lo + m
    return hi - 1
