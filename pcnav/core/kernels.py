"""The kernels' building blocks, each with its plain-Python twin (bit-identical results).

- The PRNG: xoshiro256** seeded through splitmix64 (:func:`seed_state`); the numba
  :func:`next_uniform` and the Python :func:`xoshiro_next` / :func:`uniform_reference`
  draw the same stream, uniforms being (x >> 11) * 2^-53.
- :func:`state_value` and :func:`learn`: V(s) of a sparse state and the online TD(0)
  update (``ActorCritic.update`` without mask or momentum), for the replay kernels of
  :mod:`pcnav.core.replay`, :mod:`pcnav.core.experience` and :mod:`pcnav.core.prioritized`;
  :func:`state_value_reference` and :func:`learn_reference` are the same statements on
  Python lists.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_MASK64 = (1 << 64) - 1
TWO_M53 = 2.0 ** -53
"""2^-53: a 53-bit integer times this is a uniform in [0, 1)."""


def seed_state(seed: int) -> np.ndarray:
    """(4,) uint64 xoshiro256** state from an integer seed >= 0, through splitmix64."""
    if seed < 0:
        raise ValueError(f"replay seed must be >= 0, not {seed}")
    x = seed & _MASK64
    state = []
    for _ in range(4):
        x = (x + 0x9E3779B97F4A7C15) & _MASK64
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
        state.append(z ^ (z >> 31))
    return np.array(state, dtype=np.uint64)


@numba.njit(inline="always")
def _rotl(x, k):
    return (x << k) | (x >> (np.uint64(64) - k))


@numba.njit(inline="always")
def xoshiro_step(s0, s1, s2, s3):
    """xoshiro256** on a state held in four uint64 scalars (kept in registers by a
    kernel): (the output's top 53 bits, the next s0, s1, s2, s3)."""
    result = _rotl(s1 * np.uint64(5), np.uint64(7)) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, np.uint64(45))
    return result >> np.uint64(11), s0, s1, s2, s3


@numba.njit(inline="always")
def next_uniform(s):
    """xoshiro256**: advance the (4,) uint64 state s; return a uniform in [0, 1)."""
    top, s[0], s[1], s[2], s[3] = xoshiro_step(s[0], s[1], s[2], s[3])
    return np.float64(top) * TWO_M53


@numba.njit(inline="always")
def state_value(V, ptr, idx, p, row):
    """V(s) = sum_k P_k V_k for the state in row ``row`` of a CSR activation table."""
    v = 0.0
    for n in range(ptr[row], ptr[row + 1]):
        v += p[n] * V[idx[n]]
    return v


@numba.njit(inline="always")
def learn(V, Q, s0, s1, idx, p, a, delta, alpha_v, alpha_q, policy_gradient, bound, pi):
    """The online TD(0) update (ActorCritic.update) for the state idx[s0:s1], p[s0:s1]
    after action a with TD error delta; then, if bound > 0, the actor weights it changed
    are clipped to [-bound, bound]. pi (8,) is scratch space."""
    if policy_gradient:
        for b in range(8):
            q = 0.0
            for n in range(s0, s1):
                q += p[n] * Q[idx[n], b]
            pi[b] = q
        q_max = pi[0]
        for b in range(1, 8):
            q_max = max(q_max, pi[b])
        total = 0.0
        for b in range(8):
            pi[b] = np.exp(pi[b] - q_max)
            total += pi[b]
        for b in range(8):
            pi[b] = -(pi[b] / total)
        pi[a] += 1.0
        g = alpha_q * delta
        for n in range(s0, s1):
            for b in range(8):
                Q[idx[n], b] += g * p[n] * pi[b]
                if bound > 0.0:
                    Q[idx[n], b] = min(max(Q[idx[n], b], -bound), bound)
    elif bound > 0.0:
        g = alpha_q * delta
        for n in range(s0, s1):
            Q[idx[n], a] = min(max(Q[idx[n], a] + g * p[n], -bound), bound)
    else:
        g = alpha_q * delta
        for n in range(s0, s1):
            Q[idx[n], a] += g * p[n]
    g = alpha_v * delta
    for n in range(s0, s1):
        V[idx[n]] += g * p[n]


def xoshiro_next(s: list[int]) -> int:
    """xoshiro256** on a list of 4 Python ints, advanced in place: the next 64-bit output."""
    x = (s[1] * 5) & _MASK64
    result = ((((x << 7) | (x >> 57)) & _MASK64) * 9) & _MASK64
    t = (s[1] << 17) & _MASK64
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = ((s[3] << 45) | (s[3] >> 19)) & _MASK64
    return result


def uniform_reference(s: list[int]) -> float:
    """:func:`next_uniform` on a list of 4 Python ints: the next uniform in [0, 1)."""
    return (xoshiro_next(s) >> 11) * TWO_M53


def state_value_reference(V, ptr, idx, p, row) -> float:
    """:func:`state_value` on Python lists."""
    v = 0.0
    for n in range(ptr[row], ptr[row + 1]):
        v += p[n] * V[idx[n]]
    return v


@numba.njit(inline="always")
def shift_row(Q, k, bound):
    """The 'shift' bound rule on cell k's actor row after an update (bound > 0): when its
    largest weight exceeds bound, lower the whole row by the excess (the order of the
    cell's actions is kept), then raise every weight below -bound to -bound."""
    excess = Q[k, 0]
    for b in range(1, 8):
        excess = max(excess, Q[k, b])
    excess = max(excess - bound, 0.0)
    for b in range(8):
        Q[k, b] = max(Q[k, b] - excess, -bound)


def shift_row_reference(row, bound) -> None:
    """:func:`shift_row` on one actor row (a list of 8), one statement for one."""
    excess = max(max(row) - bound, 0.0)
    for b in range(8):
        row[b] = max(row[b] - excess, -bound)


def learn_reference(V, Q, s0, s1, idx, p, a, delta, alpha_v, alpha_q, policy_gradient,
                    bound) -> None:
    """:func:`learn` on Python lists (V: list, Q: list of 8-lists), one statement for one."""
    if policy_gradient:
        pi = [0.0] * 8
        for b in range(8):
            q = 0.0
            for n in range(s0, s1):
                q += p[n] * Q[idx[n]][b]
            pi[b] = q
        q_max = max(pi)
        total = 0.0
        for b in range(8):
            pi[b] = math.exp(pi[b] - q_max)
            total += pi[b]
        for b in range(8):
            pi[b] = -(pi[b] / total)
        pi[a] += 1.0
        g = alpha_q * delta
        for n in range(s0, s1):
            row = Q[idx[n]]
            for b in range(8):
                row[b] += g * p[n] * pi[b]
                if bound > 0.0:
                    row[b] = min(max(row[b], -bound), bound)
    else:
        g = alpha_q * delta
        for n in range(s0, s1):
            Q[idx[n]][a] += g * p[n]
            if bound > 0.0:
                Q[idx[n]][a] = min(max(Q[idx[n]][a], -bound), bound)
    g = alpha_v * delta
    for n in range(s0, s1):
        V[idx[n]] += g * p[n]
