"""Actor-critic (docs/model.md section 3): policy, momentum, TD(0), the policy-gradient rule."""

import math
import warnings

import numpy as np
import pytest

from pcnav.config import LearningConfig
from pcnav.core.actor_critic import ActorCritic, momentum_weights

ALL_FREE = np.ones(8, dtype=bool)
ONE_CELL = (np.array([0]), np.array([1.0]))


def test_blocked_actions_have_probability_exactly_zero():
    ac = ActorCritic(1, LearningConfig())
    ac.Q[0] = [5.0, 1.0, -2.0, 0.0, 3.0, 9.0, 0.5, -1.0]
    mask = np.array([True, False, True, True, False, False, True, True])
    for previous in (None, 5, 0):
        pi = ac.policy(*ONE_CELL, mask, previous)
        assert (pi[~mask] == 0.0).all() and (pi[mask] > 0).all()
        assert pi.sum() == pytest.approx(1.0, abs=1e-15)
    rng = np.random.default_rng(0)
    assert all(mask[ac.act(rng, *ONE_CELL, mask, None)] for _ in range(200))


def test_no_overflow_at_extreme_preferences():
    ac = ActorCritic(1, LearningConfig(momentum=False))
    ac.Q[0] = [1e4, -1e4, 1e4, -1e4, 0.0, 0.0, 0.0, 0.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pi = ac.policy(*ONE_CELL, ALL_FREE, None)
        np.testing.assert_array_equal(pi, [0.5, 0, 0.5, 0, 0, 0, 0, 0])
        mask = np.array([False, True, False, True, True, False, False, False])
        np.testing.assert_array_equal(ac.policy(*ONE_CELL, mask, None), [0, 0, 0, 0, 1, 0, 0, 0])


def test_momentum_weights_hand_example():
    cfg = LearningConfig()
    np.testing.assert_allclose(momentum_weights(cfg, 0),
                               [0.83, 0.06, 0.01, 0.01, 0.01, 0.01, 0.01, 0.06])
    ac = ActorCritic(1, cfg)
    # Equal preferences: the policy is the bias itself (it sums to 1).
    np.testing.assert_allclose(ac.policy(*ONE_CELL, ALL_FREE, 2),
                               [0.01, 0.06, 0.83, 0.06, 0.01, 0.01, 0.01, 0.01], atol=1e-15)
    # Previous heading blocked: renormalise over the free ones, 0.06 + 0.06 + 5 * 0.01 = 0.17.
    mask = ALL_FREE.copy()
    mask[2] = False
    np.testing.assert_allclose(ac.policy(*ONE_CELL, mask, 2),
                               np.array([0.01, 0.06, 0, 0.06, 0.01, 0.01, 0.01, 0.01]) / 0.17)
    # With preferences: Q_0 = ln 2 doubles action 0 before the bias (0.01 * 2 = 0.02).
    ac.Q[0, 0] = math.log(2.0)
    np.testing.assert_allclose(ac.policy(*ONE_CELL, ALL_FREE, 2),
                               np.array([0.02, 0.06, 0.83, 0.06, 0.01, 0.01, 0.01, 0.01]) / 1.01)
    # First action of an episode, or momentum switched off: no bias.
    off = ActorCritic(1, LearningConfig(momentum=False))
    np.testing.assert_allclose(ActorCritic(1, cfg).policy(*ONE_CELL, ALL_FREE, None), 1 / 8)
    np.testing.assert_allclose(off.policy(*ONE_CELL, ALL_FREE, 2), 1 / 8)


def test_act_follows_the_policy_and_the_seed():
    ac = ActorCritic(1, LearningConfig())
    draws = [ac.act(np.random.default_rng(3), *ONE_CELL, ALL_FREE, 6) for _ in range(3)]
    assert len(set(draws)) == 1
    rng = np.random.default_rng(1)
    counts = np.bincount([ac.act(rng, *ONE_CELL, ALL_FREE, 6) for _ in range(4000)], minlength=8)
    assert 0.80 < counts[6] / 4000 < 0.86


def test_td_two_steps_hand_computed():
    ac = ActorCritic(3, LearningConfig())  # gamma 0.95, alpha_V = alpha_Q = 0.4
    s_a = (np.array([1, 2]), np.array([0.25, 0.75]))
    s_b = (np.array([0, 1]), np.array([0.5, 0.5]))
    # Step 1: s_a --action 2--> goal (terminal, r = 1): delta = 1.
    assert ac.update(*s_a, 2, 1.0, *s_b, terminal=True) == pytest.approx(1.0)
    np.testing.assert_allclose(ac.V, [0.0, 0.1, 0.3])
    np.testing.assert_allclose(ac.Q[:, 2], [0.0, 0.1, 0.3])
    # Step 2: s_b --action 0--> s_a, r = 0: V(s') = 0.25, V(s) = 0.05,
    # delta = 0.95 * 0.25 - 0.05 = 0.1875; V_0, V_1 += 0.4 * 0.1875 * 0.5 = 0.0375.
    assert ac.update(*s_b, 0, 0.0, *s_a, terminal=False) == pytest.approx(0.1875)
    np.testing.assert_allclose(ac.V, [0.0375, 0.1375, 0.3])
    np.testing.assert_allclose(ac.Q[:, 0], [0.0375, 0.0375, 0.0])
    np.testing.assert_allclose(ac.Q[:, 2], [0.0, 0.1, 0.3])
    assert ac.value(*s_b) == pytest.approx(0.0875)
    np.testing.assert_allclose(ac.preferences(*s_b), [0.0375, 0, 0.05, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(ac.greedy_actions(), [0, 2, 2])  # Q_1 = (0.0375, 0, 0.1, ...)


def test_terminal_ignores_next_value_and_empty_state_is_zero():
    ac = ActorCritic(2, LearningConfig())
    ac.V[:] = [0.5, 2.0]
    s = (np.array([0]), np.array([1.0]))
    nxt = (np.array([1]), np.array([1.0]))
    assert ac.update(*s, 3, 1.0, *nxt, terminal=True) == pytest.approx(0.5)
    empty = (np.zeros(0, np.int64), np.zeros(0))
    assert ac.value(*empty) == 0.0 and (ac.preferences(*empty) == 0).all()


def test_policy_gradient_variant_hand_computed():
    ac = ActorCritic(3, LearningConfig(actor_rule="policy-gradient"))
    s_a = (np.array([1, 2]), np.array([0.25, 0.75]))
    ac.update(*s_a, 2, 1.0, *s_a, terminal=True)  # delta = 1, pi = 1/8 everywhere
    expected = np.full(8, -1 / 8)
    expected[2] += 1
    np.testing.assert_allclose(ac.Q[1], 0.4 * 0.25 * expected)
    np.testing.assert_allclose(ac.Q[2], 0.4 * 0.75 * expected)
    np.testing.assert_allclose(ac.V, [0.0, 0.1, 0.3])
    # Only the free actions share pi: with 4 free, pi = 1/4 on them (Q is still equal there).
    ac2 = ActorCritic(1, LearningConfig(actor_rule="policy-gradient"))
    mask = np.array([True, True, True, True, False, False, False, False])
    ac2.update(*ONE_CELL, 0, 1.0, *ONE_CELL, terminal=True, mask=mask)
    np.testing.assert_allclose(ac2.Q[0], 0.4 * np.array([0.75, -0.25, -0.25, -0.25, 0, 0, 0, 0]))
