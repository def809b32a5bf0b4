"""Replay (docs/model.md section 5): events, end rules, learning, determinism, kernel == reference.

Most tests use *isolated* cells: centres 0.1 m apart with radius 0.04 m, visited by
0.1 m steps from centre to centre. Only one cell is active at each centre (P = 1),
and a step i -> j gives c_ij = atan(1/2) > 0 and c_ji = -atan(1/2), so every
expectation can be computed by hand.
"""

import math

import numpy as np
import pytest
from scripted import BOUNDARY, FAR, isolated, random_walk_matrix

from pcnav.config import LearningConfig, PlaceCellConfig, ReplayConfig
from pcnav.core import replay_kernel
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.alias import alias_table_reference
from pcnav.core.kernels import (
    next_uniform,
    seed_state,
    shift_row,
    shift_row_reference,
    uniform_reference,
    xoshiro_next,
)
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.replay import replay, replay_reference, replay_tables
from pcnav.core.replay_kernel import keep_thresholds, packed_tables

RING = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]]
CHAIN = [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0]]


def run(cells, matrix, goal, budget, seed=0, learning=None, **replay_cfg):
    ac = ActorCritic(len(cells), learning or LearningConfig())
    stats = replay(matrix, cells, ac, goal, budget, ReplayConfig(**replay_cfg), seed)
    return ac, stats


def test_prng_matches_hand_computed_xoshiro_and_splitmix_outputs():
    # splitmix64 from 0: first output 0xE220A8397B1DCDAF (the published test value).
    assert int(seed_state(0)[0]) == 0xE220A8397B1DCDAF
    # xoshiro256** from state (1, 2, 3, 4): rotl(2 * 5, 7) * 9 = 11520, then the state is
    # (7, 0, 262146, rotl(6, 45)) and the next output rotl(0 * 5, 7) * 9 = 0.
    python_state = [1, 2, 3, 4]
    assert [xoshiro_next(python_state) for _ in range(2)] == [11520, 0]
    kernel_state = np.array([1, 2, 3, 4], dtype=np.uint64)
    assert [next_uniform(kernel_state) for _ in range(2)] == [(11520 >> 11) * 2.0 ** -53, 0.0]
    assert kernel_state.tolist() == python_state
    twin_state = [1, 2, 3, 4]
    assert [uniform_reference(twin_state) for _ in range(2)] == [(11520 >> 11) * 2.0 ** -53, 0.0]
    with pytest.raises(ValueError):
        seed_state(-1)


def test_one_event_sequences_hand_computed():
    cells, matrix = isolated([[0.0, 0.0], [0.1, 0.0]], [0, 1])
    assert matrix.to_csr()[0, 1] == pytest.approx(math.atan(0.5))
    ac, stats = run(cells, matrix, cells.centres[1], 5)
    # Each sequence: one event 0 -> 1 (east), terminal, r = 1: V_0 <- V_0 + 0.4 (1 - V_0).
    assert stats.events == 5 and stats.sequences == 5 and stats.mean_sequence_length == 1.0
    assert stats.ends == {"goal": 5, "loop": 0, "dead_end": 0, "length": 0, "budget": 0}
    assert ac.V[0] == pytest.approx(1 - 0.6 ** 5)
    assert ac.Q[0, 0] == pytest.approx(1 - 0.6 ** 5)
    assert ac.V[1] == 0 and (ac.Q[:, 1:] == 0).all()


def test_sequences_end_at_the_goal():
    cells, matrix = isolated(CHAIN, [0, 1, 2, 3])
    ac, stats = run(cells, matrix, cells.centres[3], 301)
    assert stats.events == 301
    assert stats.ends["goal"] >= stats.sequences - 1
    assert stats.ends["goal"] + stats.ends["budget"] == stats.sequences
    # The value decays by gamma per step away from the goal, all actions east.
    assert ac.V[2] > ac.V[1] > ac.V[0] > 0 and ac.V[3] == 0
    assert (ac.greedy_actions()[:3] == 0).all()


def test_sequences_end_at_a_dead_end():
    cells, matrix = isolated([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]], [0, 1, 2])
    _, stats = run(cells, matrix, FAR, 300)
    assert stats.ends["dead_end"] >= stats.sequences - 1 and stats.ends["goal"] == 0
    assert stats.ends["dead_end"] + stats.ends["budget"] == stats.sequences


def test_loops_end_a_sequence_and_are_neither_counted_nor_learned():
    cells, matrix = isolated(RING, [0, 1, 2, 3, 0])
    # gamma = 0 and V = 1 everywhere: every learned event from i does V_i <- 0.6 V_i,
    # so V_i = 0.6^(number of events learned from i).
    ac = ActorCritic(4, LearningConfig(gamma=0.0))
    ac.V[:] = 1.0
    stats = replay(matrix, cells, ac, FAR, 30, ReplayConfig(), seed=5)
    # Each sequence visits the 4 cells (3 events) and ends drawing its start again.
    assert stats.events == 30 and stats.sequences == 10
    assert stats.ends == {"goal": 0, "loop": 9, "dead_end": 0, "length": 0, "budget": 1}
    learned = np.log(ac.V) / np.log(0.6)
    np.testing.assert_allclose(learned, np.round(learned), atol=1e-9)
    assert np.round(learned).sum() == 30  # 39 if the 9 loop events had been learned


def test_sequences_end_after_max_sequence_events():
    cells, matrix = isolated(RING, [0, 1, 2, 3, 0])
    _, stats = run(cells, matrix, FAR, 20, max_sequence_events=2)
    assert stats.sequences == 10 and stats.mean_sequence_length == 2.0
    assert stats.ends == {"goal": 0, "loop": 0, "dead_end": 0, "length": 9, "budget": 1}


def test_budget_counts_events():
    cells, matrix = isolated(RING, [0, 1, 2, 3, 0])
    _, stats = run(cells, matrix, FAR, 7)
    assert stats.events == 7 and stats.sequences == 3
    assert stats.ends == {"goal": 0, "loop": 2, "dead_end": 0, "length": 0, "budget": 1}
    _, none = run(cells, matrix, FAR, 0)
    assert none.events == none.sequences == 0


def test_no_startable_cell_returns_at_once():
    cells, matrix = isolated([[0.0, 0.0], [0.1, 0.0]], [0])  # no step: empty path matrix
    ac, stats = run(cells, matrix, FAR, 10**9)
    assert stats.events == stats.sequences == 0 and sum(stats.ends.values()) == 0
    cells, matrix = isolated([[0.0, 0.0], [0.1, 0.0]], [0, 1])
    _, stats = run(cells, matrix, cells.centres[0], 10**9)  # the only row is the goal cell's
    assert stats.events == 0 and (ac.V == 0).all()


def set_strength(matrix, i, j, value):
    lo, hi = matrix.indptr[i], matrix.indptr[i + 1]
    matrix.values[lo + int(np.flatnonzero(matrix.indices[lo:hi] == j)[0])] = value


def test_action_is_the_heading_closest_to_the_displacement():
    angles = np.radians([0, 20, 25, 45, 90, 135, 180, 200, 250, 315, 340])
    centres = np.vstack([[0.0, 0.0], 0.1 * np.stack([np.cos(angles), np.sin(angles)], axis=1)])
    cells = PlaceCells(centres, np.full(len(centres), 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for j in range(1, len(centres)):
        set_strength(matrix, 0, j, 1.0)
    tables = replay_tables(matrix, cells, FAR, 1e-4)
    lo, hi = tables.row_ptr[0], tables.row_ptr[1]
    assert tables.targets[lo:hi].tolist() == list(range(1, len(centres)))
    assert tables.actions[lo:hi].tolist() == [0, 0, 1, 1, 2, 3, 4, 4, 6, 7, 0]


def test_alias_tables_give_the_softmax_probabilities():
    weights = np.exp(np.array([0.3, 1.2, 0.0001, 2.5, 0.7]))
    keep, alias = alias_table_reference(weights)
    implied = keep.copy()
    np.add.at(implied, alias, 1.0 - keep)
    np.testing.assert_allclose(implied / len(weights), weights / weights.sum(), atol=1e-12)


def test_targets_are_drawn_with_softmax_probabilities():
    # Cell 0 with targets east, north, west at c = 0, ln 2, ln 3: probabilities 1/6, 2/6, 3/6.
    cells = PlaceCells([[0, 0], [0.1, 0], [0, 0.1], [-0.1, 0]], np.full(4, 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for j, c in ((1, 1e-3), (2, 1e-3 + math.log(2)), (3, 1e-3 + math.log(3))):
        set_strength(matrix, 0, j, c)
    # V_target = 1, gamma = 1, alpha_V = 0: every event from 0 has delta = 1, so
    # Q_0a / alpha_Q counts the draws of each action.
    ac = ActorCritic(4, LearningConfig(gamma=1.0, alpha_v=0.0, alpha_q=1e-6))
    ac.V[1:] = 1.0
    replay(matrix, cells, ac, FAR, 60_000, ReplayConfig(), seed=11)
    counts = ac.Q[0, [0, 2, 4]] / 1e-6
    np.testing.assert_allclose(counts, [10_000, 20_000, 30_000], rtol=0.03)


@pytest.fixture(scope="module")
def scripted():
    """The uniform grid and a path matrix from a scripted L-shaped path to the goal."""
    cells = PlaceCells.uniform(PlaceCellConfig(), (-1.1, 1.1, -1.5, 1.5))
    matrix = PathMatrix(cells, BOUNDARY)
    centre = lambda col, row: cells.centres[row * 20 + col]  # noqa: E731
    corner, goal = centre(2, 20), centre(15, 20)
    legs = [np.linspace(centre(2, 2), corner, 27), np.linspace(corner, goal, 20)[1:]]
    matrix.update_along(cells, np.vstack(legs))  # steps of 0.074 m and 0.079 m
    return cells, matrix, goal


def test_scripted_path_sequences_reach_the_goal_and_greedy_actions_follow_it(scripted):
    cells, matrix, goal = scripted
    ac, stats = run(cells, matrix, goal, 100_000)
    assert stats.ends["goal"] == stats.sequences - stats.ends["budget"]
    greedy = ac.greedy_actions()
    in_goal = cells.fields_containing(goal)
    vertical = [row * 20 + 2 for row in range(2, 20)]
    horizontal = [20 * 20 + col for col in range(2, 15) if not in_goal[20 * 20 + col]]
    assert set(greedy[vertical]) <= {1, 2, 3}  # north, or 45 degrees either side
    assert set(greedy[horizontal]) <= {7, 0, 1}  # east, or 45 degrees either side
    assert (greedy[vertical] == 2).mean() > 0.5 and (greedy[horizontal] == 0).mean() > 0.5


def test_same_seed_same_weights_other_seed_other_weights(scripted):
    cells, matrix, goal = scripted
    a, _ = run(cells, matrix, goal, 5_000, seed=3)
    b, _ = run(cells, matrix, goal, 5_000, seed=3)
    c, _ = run(cells, matrix, goal, 5_000, seed=4)
    assert np.array_equal(a.V, b.V) and np.array_equal(a.Q, b.Q)
    assert not np.array_equal(a.V, c.V) and not np.array_equal(a.Q, c.Q)


@pytest.fixture(scope="module")
def random_walk():
    """A path matrix from a 2,000-step random walk on the uniform grid, a goal on the walk."""
    cells, matrix, points = random_walk_matrix(2000)
    return cells, matrix, points[1000]


def kernel_and_reference(random_walk, rule, masked, cfg, **kwargs):
    """20,000 events of the kernel and of the plain-Python reference on the random walk,
    from V rising 0 -> 0.5 (so that learning happens from the start), with the actions
    of a random mask free or every action; returns ((ac, stats) kernel, (ac, stats) ref)."""
    cells, matrix, goal = random_walk
    free = np.random.default_rng(5).random((len(cells), 8)) < 0.7 if masked else None
    results = []
    for fn in (replay, replay_reference):
        ac = ActorCritic(len(cells), LearningConfig(actor_rule=rule))
        ac.V[:] = np.linspace(0, 0.5, len(cells))
        results.append((ac, fn(matrix, cells, ac, goal, 20_000, cfg, 9, free=free, **kwargs)))
    return results


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("bound, bound_rule", [(0.0, "clip"), (0.05, "clip"), (0.05, "shift")])
def test_kernel_equals_reference_exactly(random_walk, rule, masked, bound, bound_rule):
    cells = random_walk[0]
    cfg = ReplayConfig(actor_bound=bound, bound_rule=bound_rule)
    (ka, ks), (ra, rs) = kernel_and_reference(random_walk, rule, masked, cfg)
    assert ks.events == rs.events == 20_000
    assert (ks.sequences, ks.ends) == (rs.sequences, rs.ends)
    assert np.array_equal(ka.V, ra.V) and np.array_equal(ka.Q, ra.Q)
    assert ks.ends["loop"] > 0 and ks.ends["goal"] > 0
    assert len(set(np.diff(cells.centre_activations().indptr))) > 1  # rows of several lengths
    if bound:
        assert np.abs(ka.Q).max() == pytest.approx(bound, abs=1e-15)
    else:
        assert np.abs(ka.Q).max() > 0.05


def test_the_shift_rule_by_hand():
    Q = np.zeros((2, 8))
    Q[1] = [10.4, 9.5, 0.0, -9.8, 10.0 - 1e-9, -10.0, 3.0, 0.0]  # action 0 just rose past 10
    shift_row(Q, 1, 10.0)
    np.testing.assert_allclose(Q[1], [10.0, 9.1, -0.4, -10.0, 9.6 - 1e-9, -10.0, 2.6, -0.4])
    assert not Q[0].any()  # only the cell's own row
    row = [-10.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # below the bound: clipped, not shifted
    shift_row_reference(row, 10.0)
    assert row == [-10.0] + [0.0] * 7


def test_shifting_keeps_the_best_replayed_action_unique(random_walk):
    """Clipping lets every action that leads up the value gradient reach the bound, so a
    cell's preferences tie; shifting keeps them in the order replay taught them."""
    cells, matrix, goal = random_walk
    ties = {}
    for bound_rule in ("clip", "shift"):
        ac = ActorCritic(len(cells), LearningConfig())
        replay(matrix, cells, ac, goal, 200_000, ReplayConfig(actor_bound=1.0,
                                                               bound_rule=bound_rule), 9)
        at_bound = (ac.Q >= 1.0 - 1e-12).sum(axis=1)
        ties[bound_rule] = int((at_bound >= 2).sum())
        assert at_bound.max() >= 1  # replay reached the bound
    assert ties["clip"] > 10 and ties["shift"] == 0


def test_packed_tables_hold_every_weight_and_pair(random_walk):
    cells, matrix, goal = random_walk
    tables = replay_tables(matrix, cells, goal, ReplayConfig().threshold)
    free = np.ones((len(cells), 8), dtype=bool)
    packed = packed_tables(tables, free)
    width, lengths = int(packed.width), np.diff(tables.act_ptr)
    assert packed.act_code.dtype == np.uint16  # a grid: few distinct weights
    for i in range(len(cells)):
        row = slice(i * width, i * width + lengths[i])
        lo, hi = tables.act_ptr[i], tables.act_ptr[i + 1]
        assert np.array_equal(packed.weights[packed.act_code[row]], tables.act_p[lo:hi])
        assert np.array_equal(packed.act_idx[row], tables.act_idx[lo:hi])
        assert packed.cell[i] >> np.uint64(56) == lengths[i]
    targets = packed.slot[1::2] & np.uint64(2**27 - 1)  # the kept outcomes
    assert np.array_equal(targets, tables.targets)


def test_packed_tables_refuse_what_their_fields_cannot_hold(random_walk, monkeypatch):
    cells, matrix, goal = random_walk
    tables = replay_tables(matrix, cells, goal, ReplayConfig().threshold)
    monkeypatch.setattr(replay_kernel, "_COUNT_BITS", 2)
    with pytest.raises(ValueError, match="pairs from one cell, more than its 2-bit field"):
        packed_tables(tables, np.ones((len(cells), 8), dtype=bool))


def test_kernel_with_32_bit_weight_codes_equals_reference(random_walk, monkeypatch):
    # An irregular layout can have more than 2^16 distinct weights: the codes are then
    # uint32, the same kernel compiled for them.
    cells, matrix, goal = random_walk
    narrow, calls = replay_kernel.packed_tables, []

    def uint32_codes(tables, free, reverse):
        calls.append(1)
        packed = narrow(tables, free, reverse)
        return packed._replace(act_code=packed.act_code.astype(np.uint32))

    monkeypatch.setattr(replay_kernel, "packed_tables", uint32_codes)
    results = []
    for fn in (replay, replay_reference):
        ac = ActorCritic(len(cells), LearningConfig())
        ac.V[:] = np.linspace(0, 0.5, len(cells))
        fn(matrix, cells, ac, goal, 5_000, ReplayConfig(actor_bound=0.05), 9)
        results.append(ac)
    assert calls == [1]  # the kernel ran on uint32 codes
    assert np.array_equal(results[0].V, results[1].V)
    assert np.array_equal(results[0].Q, results[1].Q)


def test_the_kernels_draw_is_the_references():
    # The reference: x = u n, slot min(int(x), n - 1), kept when x - slot < keep. The
    # kernel: slot int(x), kept when x is below keep_thresholds(keep, slot).
    rng = np.random.default_rng(2)
    top = np.concatenate([[0, 1, 2**52, 2**53 - 2, 2**53 - 1], rng.integers(0, 2**53, 10_000)])
    for n in [1, 2, 3, 5, 7, 16, 17, 1000, 2**20 + 1]:
        x = top.astype(np.float64) * 2.0 ** -53 * n
        slot = np.minimum(x.astype(np.int64), n - 1)
        assert np.array_equal(x.astype(np.int64), slot)  # u n < n: the clamp never acts
        fraction = x - slot
        for keep in (fraction, np.nextafter(fraction, 2.0), np.nextafter(fraction, -1.0),
                     rng.random(len(x)), np.zeros(len(x)), np.ones(len(x))):
            keep = np.clip(keep, 0.0, 1.0)  # ties, either side of them, any, the extremes
            assert np.array_equal(x < keep_thresholds(keep, slot), fraction < keep)


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
def test_replay_event_uses_the_online_update(rule):
    # Two overlapping cells, one step 0 -> 1: the only replayable pair is 0 -> 1.
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.16, 0.16], 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)))
    matrix.update_along(cells, np.linspace([0.0, 0.0], [0.1, 0.0], 3))
    learning = LearningConfig(actor_rule=rule)
    for goal, terminal in ((FAR, False), (np.array([0.2, 0.0]), True)):  # (0.2, 0): field 1 only
        replayed = ActorCritic(2, learning)
        online = ActorCritic(2, learning)
        for ac in (replayed, online):
            ac.V[:] = [0.2, 0.7]
            ac.Q[:] = [[0.1, -0.3, 0, 0, 0.5, 0, 0, 0], [0, 0, 0, 0.2, 0, 0, 0, 0]]
        stats = replay(matrix, cells, replayed, goal, 1, ReplayConfig(), seed=0)
        assert stats.events == 1
        centre = cells.centre_activations()
        s = centre.indices[:2], centre.normalised[:2]  # both cells are active at each centre
        s_next = centre.indices[2:], centre.normalised[2:]
        online.update(*s, 0, float(terminal), *s_next, terminal=terminal)
        np.testing.assert_allclose(replayed.V, online.V, rtol=0, atol=1e-14)
        np.testing.assert_allclose(replayed.Q, online.Q, rtol=0, atol=1e-14)


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
def test_an_action_blocked_at_the_replayed_centre_teaches_the_critic_only(rule):
    # The one replayable pair 0 -> 1 heads east (action 0): blocked, V learns and Q does not.
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.16, 0.16], 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)))
    matrix.update_along(cells, np.linspace([0.0, 0.0], [0.1, 0.0], 3))
    learning = LearningConfig(actor_rule=rule)
    east_blocked = np.ones((2, 8), dtype=bool)
    east_blocked[0, 0] = False
    taught = {}
    for name, free in (("all", None), ("open", np.ones((2, 8), dtype=bool)),
                       ("blocked", east_blocked)):
        ac = ActorCritic(2, learning)
        ac.V[:] = [0.2, 0.7]
        replay(matrix, cells, ac, FAR, 1, ReplayConfig(), seed=0, free=free)
        taught[name] = ac
    assert np.array_equal(taught["open"].Q, taught["all"].Q)
    assert taught["all"].Q[:, 0].min() > 0  # delta > 0: the step east is reinforced ...
    assert not taught["blocked"].Q.any()  # ... unless it is blocked there
    np.testing.assert_array_equal(taught["blocked"].V, taught["all"].V)


# ------------------------------------------------------------------ reverse replay
def test_reverse_replay_carries_the_goal_value_down_a_chain_in_one_sequence():
    cells, matrix = isolated(CHAIN, [0, 1, 2, 3])
    ac = ActorCritic(4, LearningConfig())
    # Seed 1's first start is cell 3, the goal's: events 2 -> 3 (terminal), 1 -> 2, 0 -> 1,
    # each learning from the value the event before it has just set; the budget ends it.
    stats = replay(matrix, cells, ac, cells.centres[3], 3, ReplayConfig(), seed=1, reverse=True)
    assert stats.sequences == 1
    assert stats.ends == {"goal": 0, "loop": 0, "dead_end": 0, "length": 0, "budget": 1}
    np.testing.assert_allclose(ac.V, [0.4 * 0.95 * 0.152, 0.4 * 0.95 * 0.4, 0.4, 0.0])
    assert (ac.Q[:3, 0] == ac.V[:3]).all() and not ac.Q[:, 1:].any()  # all east
    forward, _ = run(cells, matrix, cells.centres[3], 3, seed=1)
    assert forward.V[0] == 0  # three forward events do not carry it to cell 0


def test_reverse_tables_hold_each_cells_predecessors_and_no_step_out_of_the_goal():
    cells = PlaceCells([[0, 0], [0.1, 0], [0, 0.1], [-0.1, 0]], np.full(4, 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for i, c in ((1, 0.5), (2, 0.3), (3, 0.1)):
        set_strength(matrix, i, 0, c)  # cells east, north and west of 0 lead into it
    set_strength(matrix, 0, 1, 0.2)
    tables = replay_tables(matrix, cells, cells.centres[1], 1e-4, reverse=True)
    lo, hi = tables.row_ptr[0], tables.row_ptr[1]
    assert tables.targets[lo:hi].tolist() == [2, 3]  # 1 holds the goal: no step out of it
    assert tables.actions[lo:hi].tolist() == [6, 0]  # 2 -> 0 heads south, 3 -> 0 east
    assert not tables.terminal[lo:hi].any()
    lo, hi = tables.row_ptr[1], tables.row_ptr[2]
    assert tables.targets[lo:hi].tolist() == [0] and tables.terminal[lo:hi].all()
    assert tables.startable.tolist() == [0, 1]  # the goal's cell 1 included


def test_reverse_draws_predecessors_with_softmax_probabilities():
    # Cells east, north, west of 0 lead into it at c = 0, ln 2, ln 3: 1/6, 2/6, 3/6. V_0 = 1,
    # gamma = 1, alpha_V = 0: each event into 0 has delta = 1 and adds alpha_Q to the
    # predecessor's action toward 0 (west, south, east).
    cells = PlaceCells([[0, 0], [0.1, 0], [0, 0.1], [-0.1, 0]], np.full(4, 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for i, c in ((1, 1e-3), (2, 1e-3 + math.log(2)), (3, 1e-3 + math.log(3))):
        set_strength(matrix, i, 0, c)
    ac = ActorCritic(4, LearningConfig(gamma=1.0, alpha_v=0.0, alpha_q=1e-6))
    ac.V[0] = 1.0
    stats = replay(matrix, cells, ac, FAR, 60_000, ReplayConfig(), seed=11, reverse=True)
    assert stats.events == stats.sequences == 60_000  # only 0 has predecessors
    counts = [ac.Q[1, 4], ac.Q[2, 6], ac.Q[3, 0]]
    np.testing.assert_allclose(np.array(counts) / 1e-6, [10_000, 20_000, 30_000], rtol=0.03)


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("transition", ["centres", "one-step"])
def test_reverse_kernel_equals_reference_exactly(random_walk, rule, masked, transition):
    cfg = ReplayConfig(transition=transition, actor_bound=0.05)
    (ka, ks), (ra, rs) = kernel_and_reference(random_walk, rule, masked, cfg, step=0.08,
                                              reverse=True)
    assert ks.events == rs.events == 20_000 and ks.ends["goal"] == 0
    assert (ks.sequences, ks.ends) == (rs.sequences, rs.ends) and ks.ends["loop"] > 0
    assert np.array_equal(ka.V, ra.V) and np.array_equal(ka.Q, ra.Q)


# --------------------------------------------------- draws that follow the actor
def test_following_the_policy_draws_by_strength_plus_preference():
    # Cell 0 with targets east, north, west at c = 1e-3 and the actor's preferences at
    # its centre ln 1, ln 2, ln 3 for those actions: probabilities 1/6, 2/6, 3/6 (the
    # paper's draw would give 1/3 each). V_target = 1, gamma = 1, alpha_V = 0: each event
    # has delta = 1, so the rise of Q_0a over alpha_Q counts the draws of action a.
    cells = PlaceCells([[0, 0], [0.1, 0], [0, 0.1], [-0.1, 0]], np.full(4, 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for j in (1, 2, 3):
        set_strength(matrix, 0, j, 1e-3)
    ac = ActorCritic(4, LearningConfig(gamma=1.0, alpha_v=0.0, alpha_q=1e-7))
    ac.V[1:] = 1.0
    before = np.log([1.0, 2.0, 3.0])
    ac.Q[0, [0, 2, 4]] = before
    replay(matrix, cells, ac, FAR, 60_000, ReplayConfig(follow_policy=True), seed=11)
    counts = (ac.Q[0, [0, 2, 4]] - before) / 1e-7
    np.testing.assert_allclose(counts, [10_000, 20_000, 30_000], rtol=0.03)


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("transition", ["centres", "one-step"])
def test_following_the_policy_kernel_equals_reference_exactly(random_walk, rule, masked,
                                                               transition):
    cfg = ReplayConfig(transition=transition, follow_policy=True)
    (ka, ks), (ra, rs) = kernel_and_reference(random_walk, rule, masked, cfg, step=0.08)
    assert ks.events == rs.events == 20_000 and ks.ends["goal"] > 0
    assert (ks.sequences, ks.ends) == (rs.sequences, rs.ends)
    assert np.array_equal(ka.V, ra.V) and np.array_equal(ka.Q, ra.Q)
    assert np.abs(ka.Q).max() > 1.0  # preferences large enough to steer the draws


def test_following_the_policy_is_forward_replay_only(random_walk):
    cells, matrix, goal = random_walk
    ac = ActorCritic(len(cells), LearningConfig())
    with pytest.raises(ValueError, match="forward"):
        replay(matrix, cells, ac, goal, 10, ReplayConfig(follow_policy=True), 0, reverse=True)
