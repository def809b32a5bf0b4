"""Experience replay: the online transitions, as they happened, replayed uniformly.

A trial (pcnav.experiment.trial) appends every online step (s, a, r, s', terminal) to an
:class:`ExperienceBuffer`; a replay phase of budget B then draws B transitions
uniformly (with replacement) from the buffer and applies to each the same TD(0)
update as online. States are stored as their sparse normalised activations. When
the buffer is full the oldest transition is dropped. As in path-matrix replay, the
'policy-gradient' actor rule takes pi(s) over all 8 actions (no mask, no momentum).

Randomness: the xoshiro256** stream of :mod:`pcnav.core.kernels`, one uniform per
event; the numba kernel and the plain-Python reference give bit-identical V and Q.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from pcnav.core.actor_critic import ActorCritic
from pcnav.core.chunks import chunks
from pcnav.core.kernels import (
    learn,
    learn_reference,
    next_uniform,
    seed_state,
    state_value,
    state_value_reference,
    uniform_reference,
)
from pcnav.core.replay import ReplayStats


class ExperienceBuffer:
    """The last ``capacity`` online transitions of a trial.

    Storage grows as transitions arrive (up to ``capacity``): states as padded rows
    ``s_idx`` / ``s_p`` (rows, width) with their lengths ``s_len``, the same for the
    next states (``t_*``), and ``actions``, ``rewards``, ``terminal`` per row.
    Row order is a ring: once full, transition k overwrites row k % capacity.
    """

    def __init__(self, capacity: int):
        if capacity < 1:
            raise ValueError(f"experience buffer capacity must be >= 1, not {capacity}")
        self.capacity = int(capacity)
        self.appended = 0  # transitions ever appended
        self._allocate(rows=min(self.capacity, 1024), width=16)

    def _allocate(self, rows: int, width: int) -> None:
        old = getattr(self, "s_idx", None)
        fields = {"s_idx": (np.int64, True), "s_p": (float, True), "s_len": (np.int64, False),
                  "t_idx": (np.int64, True), "t_p": (float, True), "t_len": (np.int64, False),
                  "actions": (np.int64, False), "rewards": (float, False),
                  "terminal": (np.bool_, False)}
        for name, (dtype, padded) in fields.items():
            new = np.zeros((rows, width) if padded else rows, dtype=dtype)
            if old is not None:
                before = getattr(self, name)
                new[tuple(slice(0, n) for n in before.shape)] = before
            setattr(self, name, new)

    def __len__(self) -> int:
        return min(self.appended, self.capacity)

    def append(self, idx, p, action: int, reward: float, next_idx, next_p,
               terminal: bool) -> None:
        """Store one transition; states as (k,) indices and (k,) normalised activations."""
        row = self.appended % self.capacity
        rows, width = self.s_idx.shape
        need = max(len(idx), len(next_idx))
        if row >= rows or need > width:
            self._allocate(rows if row < rows else min(self.capacity, 2 * rows),
                           max(width, need))
        for prefix, cells, values in (("s", idx, p), ("t", next_idx, next_p)):
            k = len(cells)
            getattr(self, f"{prefix}_idx")[row, :k] = cells
            getattr(self, f"{prefix}_p")[row, :k] = values
            getattr(self, f"{prefix}_p")[row, k:] = 0.0
            getattr(self, f"{prefix}_len")[row] = k
        self.actions[row], self.rewards[row], self.terminal[row] = action, reward, terminal
        self.appended += 1

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The stored rows, in the kernel's argument order."""
        n = len(self)
        return (self.s_idx[:n], self.s_p[:n], self.s_len[:n], self.actions[:n],
                self.rewards[:n], self.terminal[:n], self.t_idx[:n], self.t_p[:n],
                self.t_len[:n])


@numba.njit(cache=True, error_model="numpy")
def _experience_kernel(s_idx, s_p, s_len, actions, rewards, terminal, t_idx, t_p, t_len,
                       V, Q, gamma, alpha_v, alpha_q, policy_gradient, bound, budget, state):
    """``budget`` uniform draws from the buffer, one TD(0) update each."""
    n = actions.shape[0]
    ptr = np.zeros(2, dtype=np.int64)
    pi = np.empty(8)
    for _ in range(budget):
        k = min(int(next_uniform(state) * n), n - 1)
        ptr[1] = s_len[k]
        v_s = state_value(V, ptr, s_idx[k], s_p[k], 0)
        v_next = 0.0
        if not terminal[k]:
            ptr[1] = t_len[k]
            v_next = state_value(V, ptr, t_idx[k], t_p[k], 0)
        delta = rewards[k] + gamma * v_next - v_s
        learn(V, Q, 0, s_len[k], s_idx[k], s_p[k], actions[k], delta, alpha_v, alpha_q,
              policy_gradient, bound, pi)


def _reference_loop(arrays, ac: ActorCritic, budget: int, bound: float,
                    state: np.ndarray) -> None:
    """The kernel's loop, one statement for one, on Python lists and ints."""
    s_idx, s_p, s_len, actions, rewards, terminal, t_idx, t_p, t_len = (
        a.tolist() for a in arrays)
    V, Q = ac.V.tolist(), ac.Q.tolist()
    lc = ac.cfg
    s = [int(x) for x in state]
    n = len(actions)
    for _ in range(budget):
        k = min(int(uniform_reference(s) * n), n - 1)
        v_s = state_value_reference(V, [0, s_len[k]], s_idx[k], s_p[k], 0)
        v_next = 0.0
        if not terminal[k]:
            v_next = state_value_reference(V, [0, t_len[k]], t_idx[k], t_p[k], 0)
        delta = rewards[k] + lc.gamma * v_next - v_s
        learn_reference(V, Q, 0, s_len[k], s_idx[k], s_p[k], actions[k], delta, lc.alpha_v,
                        lc.alpha_q, lc.actor_rule == "policy-gradient", bound)
    ac.V[:] = V
    ac.Q[:] = Q
    state[:] = s


CHUNK_EVENTS = 1 << 21
"""Draws per kernel call (~0.15 s; see :mod:`pcnav.core.chunks`)."""


def experience_replay(buffer: ExperienceBuffer, actor_critic: ActorCritic, budget: int,
                      seed: int, bound: float = 0.0, reference: bool = False,
                      chunk: int = CHUNK_EVENTS) -> ReplayStats:
    """Replay ``budget`` transitions drawn uniformly from ``buffer``; updates V/Q in place.

    bound > 0: actor weights clipped to [-bound, bound] after each update.
    reference=True runs the plain-Python loop (slow; for tests). An empty buffer
    gives no event. The kernel runs ``chunk`` draws at a time (the same draws).
    """
    start = time.perf_counter()
    stats = ReplayStats()
    state = seed_state(seed)
    if budget > 0 and len(buffer):
        if reference:
            _reference_loop(buffer.arrays(), actor_critic, int(budget), float(bound), state)
        else:
            lc = actor_critic.cfg
            for events in chunks(int(budget), chunk):
                _experience_kernel(*buffer.arrays(), actor_critic.V, actor_critic.Q,
                                   float(lc.gamma), float(lc.alpha_v), float(lc.alpha_q),
                                   lc.actor_rule == "policy-gradient", float(bound), events,
                                   state)
        stats.events = stats.sequences = int(budget)
        stats.mean_sequence_length = 1.0
    stats.seconds = time.perf_counter() - start
    return stats
