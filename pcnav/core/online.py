"""The learner's online step: the numpy reference and the same step in compiled calls.

One online step (docs/model.md sections 2-4) at state s: the familiarity of s (when the
episode uses it), the action drawn from the masked softmax with exploration momentum,
and after the move to s': the place-cell activations at s', the TD(0) update and the
path-matrix update. :class:`ReferenceStep` is the step as numpy code
(:class:`~pcnav.core.actor_critic.ActorCritic`, :class:`~pcnav.core.place_cells.PlaceCells`,
:class:`~pcnav.core.path_matrix.PathMatrix`); :class:`CompiledStep` does the same in two
numba calls per action, :meth:`~CompiledStep.act` and :meth:`~CompiledStep.learn`.

The kernels are plain loops (numba; run as Python with ``NUMBA_DISABLE_JIT=1`` they
give the same bits). They make numpy's operations in numpy's order, with libm's exp and
atan and the sums of :mod:`pcnav.core.arithmetic`, and draw the action as
``Generator.choice(8, p=pi)`` does: one ``rng.random()`` (drawn in Python, passed in)
searched in the normalised cumulative sum of pi. The two steps choose the same actions
and agree to rounding; on an x86-64 CPU with AVX2 and no AVX-512 they are bit-identical.
Both update the learner's V and Q, the path matrix's values and the familiarity counts
in place.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pcnav.core.actor_critic import N_ACTIONS, ActorCritic, Familiarity, momentum_weights
from pcnav.core.arithmetic import dot_at, matvec_at, pairwise_sum
from pcnav.core.path_matrix import PathMatrix, too_long_step
from pcnav.core.place_cells import PlaceCells, sees


class ReferenceStep:
    """The online step in numpy: the reference :class:`CompiledStep` is tested against.

    state (idx, raw, p): the sparse activations at the current position; after
    :meth:`learn`, ``transition`` is the last step's (idx, p, next_idx, next_p).
    """

    def __init__(self, cells: PlaceCells, learner: ActorCritic, path_matrix: PathMatrix,
                 familiarity: Familiarity | None = None):
        self.cells, self.learner, self.path_matrix = cells, learner, path_matrix
        self.familiarity = familiarity

    def start(self, xy) -> None:
        """The episode starts at xy (2,) m."""
        self.idx, self.raw, self.p = self.cells.activations(xy)

    def act(self, rng: np.random.Generator, mask: np.ndarray, previous: int | None) -> int:
        """An action at the current state, free in mask (8,) bool; previous: the last action."""
        self.mask = mask
        f = 0.0 if self.familiarity is None else self.familiarity.visit(self.idx, self.p)
        return self.learner.act(rng, self.idx, self.p, mask, previous, f)

    def learn(self, action: int, xy, reached: bool) -> None:
        """TD and path-matrix updates for ``action`` having led to xy (2,) m."""
        next_idx, next_raw, next_p = self.cells.activations(xy)
        self.learner.update(self.idx, self.p, action, float(reached), next_idx, next_p,
                            reached, mask=self.mask)
        self.path_matrix.update(self.idx, self.raw, next_idx, next_raw)
        self.transition = (self.idx, self.p, next_idx, next_p)
        self.idx, self.raw, self.p = next_idx, next_raw, next_p


_PREVIOUS, _CURRENT, _NEXT = range(3)
"""Rows of CompiledStep's state buffers."""


class CompiledStep:
    """:class:`ReferenceStep` in two numba calls per action.

    The state lives in buffers of ``width`` cells (the most cells active at one position).
    """

    def __init__(self, cells: PlaceCells, learner: ActorCritic, path_matrix: PathMatrix,
                 familiarity: Familiarity | None = None):
        cfg = learner.cfg
        self.learner, self.path_matrix = learner, path_matrix
        self.grid = (cells.centres, cells.radii, cells._order, cells._bin_ptr,
                     np.array([*cells._origin, cells._bin, cells._log_alpha]),
                     np.asarray(cells._shape, dtype=np.int64), *cells.occluders)
        width = int(np.diff(cells._bin_ptr).max()) * 9
        self.idx = np.zeros((3, width), dtype=np.int64)
        self.raw = np.zeros((3, width))
        self.p = np.zeros((3, width))
        self.count = np.zeros(3, dtype=np.int64)
        self.familiar = familiarity is not None
        self.counts = familiarity.n if self.familiar else np.zeros(1)
        self.momentum = np.array([momentum_weights(cfg, a) for a in range(N_ACTIONS)],
                                 dtype=float)
        self.params = np.array([cfg.gamma, cfg.alpha_v, cfg.alpha_q])
        self.flags = np.array([cfg.momentum, cfg.actor_rule == "policy-gradient",
                               path_matrix.rule == "johnson-redish", self.familiar],
                              dtype=np.int64)
        self.pi = np.zeros(N_ACTIONS)  # the masked softmax at the current state, unbiased
        self.scratch = np.zeros(4 * width * width)
        self.places = np.zeros(4 * width * width, dtype=np.int64)
        # the kernels' arguments that stay the same through the episode
        self._act_arrays = (learner.Q, self.counts, self.idx, self.p, self.count,
                            self.momentum, self.flags, self.pi)
        self._learn_arrays = (*self.grid, learner.V, learner.Q, path_matrix.indptr,
                              path_matrix.indices, path_matrix.inhibitor, path_matrix.values,
                              self.idx, self.raw, self.p, self.count, self.pi, self.params,
                              self.flags, self.scratch, self.places)

    def start(self, xy) -> None:
        """The episode starts at xy (2,) m."""
        x, y = np.asarray(xy, dtype=float)
        _activations(*self.grid, x, y, self.idx[_CURRENT], self.raw[_CURRENT],
                     self.p[_CURRENT], self.count, _CURRENT)

    def act(self, rng: np.random.Generator, mask: np.ndarray, previous: int | None) -> int:
        """An action at the current state, free in mask (8,) bool; previous: the last action.
        Draws one ``rng.random()``, as ``rng.choice(8, p=pi)`` does."""
        action = _act(np.asarray(mask, dtype=np.bool_), rng.random(),
                      -1 if previous is None else previous, *self._act_arrays)
        if action < 0:
            raise ValueError("no free action: the policy is undefined")
        return action

    def learn(self, action: int, xy, reached: bool) -> None:
        """TD and path-matrix updates for ``action`` having led to xy (2,) m."""
        far = _learn(np.asarray(xy, dtype=float), action, float(reached), reached,
                     *self._learn_arrays)
        if far >= 0:
            raise too_long_step(far, self.path_matrix.n_cells, self.path_matrix.max_step)

    @property
    def transition(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The last step's (idx, p, next_idx, next_p) (views of the buffers)."""
        k0, k1 = self.count[_PREVIOUS], self.count[_CURRENT]
        return (self.idx[_PREVIOUS, :k0], self.p[_PREVIOUS, :k0],
                self.idx[_CURRENT, :k1], self.p[_CURRENT, :k1])


@numba.njit(cache=True)
def _activations(centres, radii, order, bin_ptr, grid, shape, wall_ptr, wall_index, boxes, x, y,
                 idx, raw, p, count, row):
    """PlaceCells.activations at (x, y) into idx, raw, p; count[row] = their length."""
    ox, oy, width, log_alpha = grid[0], grid[1], grid[2], grid[3]
    bx = np.int64(np.floor((x - ox) / width))
    by = np.int64(np.floor((y - oy) / width))
    nx, ny = shape[0], shape[1]
    x0, x1 = max(bx - 1, 0), min(bx + 1, nx - 1)
    m = 0
    if x0 <= x1:
        for r in range(max(by - 1, 0), min(by + 1, ny - 1) + 1):
            for n in range(bin_ptr[r * nx + x0], bin_ptr[r * nx + x1 + 1]):
                idx[m] = order[n]
                m += 1
    idx[:m] = np.sort(idx[:m])
    k = 0
    for n in range(m):
        i = idx[n]
        dx, dy = centres[i, 0] - x, centres[i, 1] - y
        d2 = dx * dx + dy * dy
        r2 = radii[i] * radii[i]
        if d2 < r2 and sees(wall_ptr, wall_index, boxes, i, centres[i, 0], centres[i, 1], x, y):
            idx[k] = i
            raw[k] = math.exp(log_alpha * d2 / r2)
            k += 1
    total = pairwise_sum(raw, k)
    for n in range(k):
        p[n] = raw[n] / total
    count[row] = k


@numba.njit(cache=True)
def _masked_softmax(preferences, mask, out):
    """out (8,) = masked_softmax(preferences, mask) (at least one action free); out may
    be preferences."""
    top = -np.inf
    for a in range(8):
        if mask[a] and preferences[a] > top:
            top = preferences[a]
    for a in range(8):
        out[a] = math.exp(preferences[a] - top) if mask[a] else 0.0
    total = pairwise_sum(out, 8)
    for a in range(8):
        out[a] = out[a] / total


@numba.njit(cache=True)
def _act(mask, u, previous, Q, counts, idx, p, count, momentum, flags, pi):
    """ReferenceStep.act: familiarity, policy, and Generator.choice with uniform u;
    -1 if no action is free."""
    free = False
    for a in range(8):
        free = free or mask[a]
    if not free:
        return -1
    k = count[1]
    s_idx, s_p = idx[1], p[1]
    f = 0.0
    if flags[3]:
        f = dot_at(s_p, counts, s_idx, k)
        for n in range(k):
            counts[s_idx[n]] += s_p[n]
    preferences = np.empty(8)
    matvec_at(s_p, Q, s_idx, k, preferences)
    policy = np.empty(8)
    for a in range(8):
        policy[a] = preferences[a] / (1.0 + f)
    _masked_softmax(policy, mask, policy)
    if flags[1]:  # the policy-gradient step's pi(s): the masked softmax of the preferences
        if f == 0.0:
            pi[:] = policy
        else:
            _masked_softmax(preferences, mask, pi)
    if flags[0] and previous >= 0:
        biased = np.empty(8)
        for a in range(8):
            biased[a] = policy[a] * momentum[previous, a]
        total = pairwise_sum(biased, 8)
        if total > 0:
            for a in range(8):
                policy[a] = biased[a] / total
    cdf = np.empty(8)
    cdf[0] = policy[0]
    for a in range(1, 8):
        cdf[a] = cdf[a - 1] + policy[a]
    last = cdf[7]
    action = 0
    for a in range(8):
        cdf[a] = cdf[a] / last
        if cdf[a] <= u:
            action = a + 1
    return action


@numba.njit(cache=True)
def _find(indptr, indices, i, j):
    """Position of c_ij in the path matrix's candidates, or -1."""
    lo, hi = indptr[i], indptr[i + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if indices[mid] < j:
            lo = mid + 1
        else:
            hi = mid
    return lo if lo < indptr[i + 1] and indices[lo] == j else -1


@numba.njit(cache=True)
def _learn(xy, action, reward, terminal, centres, radii, order, bin_ptr, grid, shape, wall_ptr,
           wall_index, boxes, V, Q, indptr, indices, inhibitor, values, idx, raw, p, count, pi,
           params, flags, scratch, places):
    """ReferenceStep.learn: activations at xy, TD(0) and path-matrix updates, then the
    state shifts (previous <- current <- next). Returns -1, or (path matrix unchanged) the
    first pair i * N + j farther apart than the path matrix allows."""
    _activations(centres, radii, order, bin_ptr, grid, shape, wall_ptr, wall_index, boxes,
                 xy[0], xy[1], idx[2], raw[2], p[2], count, 2)
    k0, k1 = count[1], count[2]
    i0, p0, r0, i1, p1, r1 = idx[1], p[1], raw[1], idx[2], p[2], raw[2]
    # the path matrix first (nothing changes if it refuses the step)
    m = 0
    a = b = 0
    cells = np.empty(k0 + k1, dtype=np.int64)
    before = np.zeros(k0 + k1)
    after = np.zeros(k0 + k1)
    while a < k0 or b < k1:  # the union of two ascending index lists
        if b == k1 or (a < k0 and i0[a] < i1[b]):
            cells[m], before[m] = i0[a], r0[a]
            a += 1
        elif a == k0 or i1[b] < i0[a]:
            cells[m], after[m] = i1[b], r1[b]
            b += 1
        else:
            cells[m], before[m], after[m] = i0[a], r0[a], r1[b]
            a += 1
            b += 1
        m += 1
    if m >= 2:
        pairs = 0
        for a in range(m):
            presynaptic = after[a] if flags[2] else (after[a] + before[a]) / 2.0
            for b in range(m):
                if a != b:
                    at = _find(indptr, indices, cells[a], cells[b])
                    if at < 0:
                        return cells[a] * (len(indptr) - 1) + cells[b]
                    places[pairs] = at
                    scratch[pairs] = presynaptic * (after[b] - before[b])
                    pairs += 1
        for n in range(pairs):
            if inhibitor[places[n]]:
                values[places[n]] += math.atan(scratch[n])
    # TD(0): delta from V before the update
    gamma, alpha_v, alpha_q = params[0], params[1], params[2]
    v_next = 0.0 if terminal else dot_at(p1, V, i1, k1)
    delta = reward + gamma * v_next - dot_at(p0, V, i0, k0)
    g = alpha_q * delta
    if flags[1]:
        step = np.empty(8)
        for b in range(8):
            step[b] = -pi[b]
        step[action] += 1.0
        for n in range(k0):
            gp = g * p0[n]
            for b in range(8):
                Q[i0[n], b] += gp * step[b]
    else:
        for n in range(k0):
            Q[i0[n], action] += g * p0[n]
    g = alpha_v * delta
    for n in range(k0):
        V[i0[n]] += g * p0[n]
    for row in range(2):
        idx[row] = idx[row + 1]
        raw[row] = raw[row + 1]
        p[row] = p[row + 1]
        count[row] = count[row + 1]
    return -1
