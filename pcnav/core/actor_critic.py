"""The place-cell actor-critic (docs/model.md section 3).

The state is the sparse normalised activation of the place cells (idx, p): the
critic is V(s) = sum_i P_i V_i and the actor's preferences are
Q_j(s) = sum_i P_i Q_ij for the 8 allocentric actions (action j heads j * pi/4).
"""

from __future__ import annotations

import numpy as np

from pcnav.config import LearningConfig

N_ACTIONS = 8


def momentum_weights(cfg: LearningConfig, previous_action: int) -> np.ndarray:
    """(8,) exploration-momentum bias: same heading, +-45 degrees, any other heading."""
    diff = np.abs(np.arange(N_ACTIONS) - previous_action) % N_ACTIONS
    turn = np.minimum(diff, N_ACTIONS - diff)  # 0..4 steps of 45 degrees
    return np.where(turn == 0, cfg.momentum_same,
                    np.where(turn == 1, cfg.momentum_adjacent, cfg.momentum_other))


def masked_softmax(preferences: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(8,) pi_j = b_j exp(Q_j) / sum_k b_k exp(Q_k), maximum subtracted; exactly 0 if blocked."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        raise ValueError("no free action: the policy is undefined")
    w = np.zeros(N_ACTIONS)
    free = preferences[mask]
    w[mask] = np.exp(free - free.max())
    return w / w.sum()


class ActorCritic:
    """Critic weights V (N,) and actor weights Q (N, 8), both starting at 0.

    Every method takes the state as (idx, p): (k,) int64 ascending indices of the
    active cells and (k,) their normalised activations, as returned by
    :meth:`pcnav.core.place_cells.PlaceCells.activations`. A state with no active
    cell (empty arrays) has value 0 and preferences 0.
    """

    def __init__(self, n_cells: int, cfg: LearningConfig):
        self.cfg = cfg
        self.V = np.zeros(n_cells)
        self.Q = np.zeros((n_cells, N_ACTIONS))

    def value(self, idx, p) -> float:
        """V(s) = sum_i P_i(s) V_i."""
        return float(np.dot(p, self.V[idx]))

    def preferences(self, idx, p) -> np.ndarray:
        """(8,) Q_j(s) = sum_i P_i(s) Q_ij."""
        return np.asarray(p) @ self.Q[idx]

    def policy(self, idx, p, mask, previous_action: int | None,
               familiarity: float = 0.0) -> np.ndarray:
        """(8,) action probabilities at state s; 0 exactly where mask (8,) bool is False.

        The masked softmax of the preferences divided by 1 + familiarity (the state's
        :class:`Familiarity`, 0: the preferences themselves), multiplied (when cfg.momentum is on
        and there is a previous action) by the momentum weights around
        previous_action and renormalised over the free actions. If those weights
        are 0 for every free action, the unbiased policy is used.
        """
        pi = masked_softmax(self.preferences(idx, p) / (1.0 + familiarity), mask)
        if self.cfg.momentum and previous_action is not None:
            biased = pi * momentum_weights(self.cfg, previous_action)
            total = biased.sum()
            if total > 0:
                pi = biased / total
        return pi

    def act(self, rng: np.random.Generator, idx, p, mask, previous_action: int | None,
            familiarity: float = 0.0) -> int:
        """An action drawn from :meth:`policy` with the caller's generator."""
        return int(rng.choice(N_ACTIONS, p=self.policy(idx, p, mask, previous_action,
                                                        familiarity)))

    def update(self, idx, p, action: int, reward: float, next_idx, next_p, terminal: bool,
               mask=None) -> float:
        """One TD(0) step s -> s' after taking ``action``; returns delta.

        delta = r + gamma V(s') - V(s), with V(s') = 0 when s' is terminal, both
        computed before the update; then V_i += alpha_V delta P_i(s) and, with
        cfg.actor_rule == 'td', Q_ia += alpha_Q delta P_i(s). With 'policy-gradient',
        Q_i. += alpha_Q delta P_i(s) (e_a - pi(s)), where pi(s) is the masked softmax
        of the preferences at s over the free actions of ``mask`` (8,) bool (None:
        all free); the momentum bias, an exploration device, is not part of it.
        """
        cfg = self.cfg
        v_next = 0.0 if terminal else self.value(next_idx, next_p)
        delta = reward + cfg.gamma * v_next - self.value(idx, p)
        p = np.asarray(p)
        if cfg.actor_rule == "policy-gradient":
            free = np.ones(N_ACTIONS, dtype=bool) if mask is None else mask
            step = -masked_softmax(self.preferences(idx, p), free)
            step[action] += 1.0
            self.Q[idx] += (cfg.alpha_q * delta) * p[:, None] * step[None, :]
        else:
            self.Q[idx, action] += (cfg.alpha_q * delta) * p
        self.V[idx] += (cfg.alpha_v * delta) * p
        return float(delta)

    def greedy_actions(self) -> np.ndarray:
        """(N,) int: argmax_j Q_ij of every cell (ties: the lowest j), for figures."""
        return np.argmax(self.Q, axis=1)


class Familiarity:
    """How familiar the places of one episode are (the remedy for robots locked in place
    after replay, config ``[learning] familiarity``).

    n (N,) sums the normalised activations P(s) of the states visited so far; the
    familiarity of state s is F(s) = sum_i P_i(s) n_i: 0 where the episode has not been,
    growing by about one with every return. Dividing the preferences by 1 + F(s)
    (:meth:`ActorCritic.policy`) leaves a robot on a fresh route with its learned policy,
    while one that keeps returning to the same places (two positions whose preferred free
    actions lead to each other) tends to the masked uniform policy and walks out, whatever
    the gap between its preferences.
    """

    def __init__(self, n_cells: int):
        self.n = np.zeros(n_cells)

    def visit(self, idx, p) -> float:
        """F(s) of state (idx, p) from the states before it; then counts s as visited."""
        f = float(np.dot(p, self.n[idx]))
        self.n[idx] += p
        return f
