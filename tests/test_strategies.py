"""Replay strategies: each does what its name says on a small scripted case.

Most cases use *isolated* cells (centres 0.1 m apart, radius 0.04 m, visited by
0.1 m steps from centre to centre): only one cell is active at each centre (P = 1)
and a step i -> j gives c_ij = atan(1/2) > 0, so expectations are hand-computable.
"""

import math
import typing
from types import SimpleNamespace

import numpy as np
import pytest
from scripted import FAR, isolated, random_walk_matrix

from pcnav.config import STRATEGIES, Config, LearningConfig, ReplayConfig, ReplayStrategy
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.experience import ExperienceBuffer, experience_replay
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.prioritized import prioritized_sweeping
from pcnav.core.replay import replay, replay_reference, replay_tables
from pcnav.core.strategies import (
    RUNS,
    inhibitor_clearance,
    new_experience_buffer,
    new_path_matrix,
    run_replay,
)

CHAIN = [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0]]


def set_strength(matrix, i, j, value):
    lo, hi = matrix.indptr[i], matrix.indptr[i + 1]
    matrix.values[lo + int(np.flatnonzero(matrix.indices[lo:hi] == j)[0])] = value


def fan():
    """Cell 0 with targets east, north, west at c = 0.5, 0.3, 0.1; V = 1 at the targets,
    gamma = 1, alpha_V = 0: every event from 0 has delta = 1, so Q_0a / alpha_Q counts
    the events with action a."""
    cells = PlaceCells([[0, 0], [0.1, 0], [0, 0.1], [-0.1, 0]], np.full(4, 0.04), 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), max_step=0.1)
    for j, c in ((1, 0.5), (2, 0.3), (3, 0.1)):
        set_strength(matrix, 0, j, c)
    ac = ActorCritic(4, LearningConfig(gamma=1.0, alpha_v=0.0, alpha_q=1e-6))
    ac.V[1:] = 1.0
    return cells, matrix, ac


def strategy_replay(strategy, cells, matrix, ac, goal, budget, seed=0, experience=None,
                    **replay_cfg):
    cfg = ReplayConfig(strategy=strategy, **replay_cfg)
    return run_replay(cfg, matrix, experience, cells, ac, goal, budget, seed, step=0.08)


def test_strategies_are_the_configs_each_declared_once_and_run():
    assert tuple(STRATEGIES) == ("path-matrix", "none", "max-connection", "johnson-redish",
                                 "experience", "prioritized", "reverse")
    assert typing.get_args(ReplayStrategy) == tuple(STRATEGIES)
    assert list(RUNS) == list(STRATEGIES)  # a run for every declared strategy, no other
    assert Config().replay.strategy == "path-matrix"
    needs = {name: (s.buffer, s.matrix_rule, "shift" in s.bound_rules)
             for name, s in STRATEGIES.items()}
    assert needs == {"path-matrix": (False, "paper", True), "none": (False, "paper", True),
                     "max-connection": (False, "paper", True),
                     "johnson-redish": (False, "johnson-redish", True),
                     "experience": (True, "paper", False), "prioritized": (False, "paper", False),
                     "reverse": (False, "paper", True)}


def test_none_replays_nothing():
    cells, matrix = isolated(CHAIN, [0, 1, 2, 3])
    ac = ActorCritic(4, LearningConfig())
    ac.V[:] = [0.1, 0.2, 0.3, 0.4]
    stats = strategy_replay("none", cells, matrix, ac, cells.centres[3], 10_000)
    assert stats.events == stats.sequences == 0
    assert ac.V.tolist() == [0.1, 0.2, 0.3, 0.4] and not ac.Q.any()


def test_max_connection_always_follows_the_strongest_connection():
    cells, matrix, ac = fan()
    stats = strategy_replay("max-connection", cells, matrix, ac, FAR, 3000)
    # Only cell 0 is startable; each sequence is 0 -> 1 (east), then a dead end at 1.
    assert stats.events == stats.sequences == 3000
    assert ac.Q[0, 0] / 1e-6 == pytest.approx(3000) and ac.Q[0, [2, 4]].tolist() == [0, 0]
    # The paper's rule draws all three targets from the same matrix.
    cells, matrix, ac = fan()
    strategy_replay("path-matrix", cells, matrix, ac, FAR, 3000)
    assert (ac.Q[0, [0, 2, 4]] > 0).all()


def test_strongest_only_keeps_one_connection_per_row():
    cells, matrix, _ = fan()
    reduced = matrix.strongest_only()
    assert reduced.to_csr().nnz == 1 and reduced.to_csr()[0, 1] == 0.5
    assert matrix.to_csr().nnz == 3  # the original is untouched


def test_johnson_redish_rule_hand_computed():
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.1, 0.1], 0.001)
    matrix = PathMatrix(cells, np.zeros((0, 4)), rule="johnson-redish")
    matrix.update_along(cells, np.array([[0.02, 0.0], [0.06, 0.0]]))
    a_t, a_t1, b_t, b_t1 = (0.001 ** e for e in (0.04, 0.36, 0.64, 0.16))
    csr = matrix.to_csr()
    assert csr[0, 1] == pytest.approx(math.atan(a_t1 * (b_t1 - b_t)))
    assert csr[1, 0] == pytest.approx(math.atan(b_t1 * (a_t1 - a_t)))
    with pytest.raises(ValueError):
        PathMatrix(cells, np.zeros((0, 4)), rule="hebb")


def test_johnson_redish_has_no_obstacle_inhibitor_and_replays_through_walls():
    cells = PlaceCells([[0.0, 0.0], [0.1, 0.0]], [0.1, 0.1], 0.001)
    wall = np.array([[0.05, -0.1, 0.05, 0.1]])  # between the two centres
    path = np.linspace([0.0, 0.0], [0.1, 0.0], 6)
    goal = np.array([0.19, 0.0])  # in cell 1's field only
    learned = {}
    world = SimpleNamespace(map_segments=lambda: wall, map_walls=lambda: wall,
                            wall_thickness=0.01)
    for strategy in ("path-matrix", "johnson-redish"):
        cfg = Config().replace("replay", strategy=strategy).replace("robot", step=0.08 / 1.5)
        matrix = new_path_matrix(cells, world, cfg)
        matrix.update_along(cells, path)
        ac = ActorCritic(2, LearningConfig())
        stats = strategy_replay(strategy, cells, matrix, ac, goal, 10)
        learned[strategy] = (matrix.to_csr()[0, 1], stats.events, ac.V[0])
    assert learned["path-matrix"] == (0.0, 0, 0.0)  # O_01 = 0: nothing to replay
    c01, events, v0 = learned["johnson-redish"]
    assert c01 > 0 and events == 10 and v0 > 0


def test_experience_buffer_keeps_the_last_transitions():
    buffer = ExperienceBuffer(3)
    for k in range(5):
        buffer.append(np.array([k]), np.array([1.0]), k, 0.0, np.array([k + 1]),
                      np.array([1.0]), False)
    assert len(buffer) == 3 and buffer.appended == 5
    assert sorted(buffer.arrays()[3].tolist()) == [2, 3, 4]  # actions of the kept ones
    wide = ExperienceBuffer(2000)  # grows in rows and width as transitions arrive
    for k in range(1500):
        n = 1 + k % 40
        wide.append(np.arange(n), np.full(n, 1 / n), k % 8, 0.0, np.arange(2), np.ones(2) / 2,
                    False)
    s_idx, s_p, s_len = wide.arrays()[:3]
    assert len(wide) == 1500 and s_len[39] == 40 and s_p[39, :40].sum() == pytest.approx(1)
    assert s_len[1499] == 1500 % 40 and s_p[1499, s_len[1499]:].sum() == 0


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("terminal", [False, True])
def test_experience_event_is_the_online_update_of_the_stored_transition(rule, terminal):
    learning = LearningConfig(actor_rule=rule)
    s = np.array([0, 1]), np.array([0.3, 0.7])
    s_next = np.array([1, 2]), np.array([0.6, 0.4])
    replayed, online = ActorCritic(3, learning), ActorCritic(3, learning)
    for ac in (replayed, online):
        ac.V[:] = [0.2, 0.7, 0.5]
        ac.Q[:2, :3] = [[0.1, -0.3, 0.2], [0.0, 0.4, -0.1]]
    buffer = ExperienceBuffer(10)
    buffer.append(*s, 5, float(terminal), *s_next, terminal)
    stats = strategy_replay("experience", None, None, replayed, FAR, 1, experience=buffer)
    online.update(*s, 5, float(terminal), *s_next, terminal=terminal)
    assert stats.events == 1
    np.testing.assert_allclose(replayed.V, online.V, rtol=0, atol=1e-14)
    np.testing.assert_allclose(replayed.Q, online.Q, rtol=0, atol=1e-14)


def test_experience_draws_transitions_uniformly():
    # Four transitions from cell 0 with actions 0, 2, 4, 6 into cells with V = 1;
    # gamma = 1, alpha_V = 0: delta = 1 for every draw, so Q_0a / alpha_Q counts draws.
    buffer = ExperienceBuffer(100)
    for k, a in enumerate((0, 2, 4, 6)):
        buffer.append(np.array([0]), np.array([1.0]), a, 0.0, np.array([k + 1]),
                      np.array([1.0]), False)
    ac = ActorCritic(5, LearningConfig(gamma=1.0, alpha_v=0.0, alpha_q=1e-6))
    ac.V[1:] = 1.0
    experience_replay(buffer, ac, 40_000, seed=2)
    np.testing.assert_allclose(ac.Q[0, [0, 2, 4, 6]] / 1e-6, 10_000, rtol=0.03)
    assert experience_replay(ExperienceBuffer(5), ac, 100, seed=0).events == 0  # empty


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("bound", [0.0, 0.05])
def test_experience_kernel_equals_reference(rule, bound):
    rng = np.random.default_rng(1)
    buffer = ExperienceBuffer(500)
    for _ in range(800):  # wraps around
        k, m = rng.integers(1, 12, 2)
        idx, nxt = np.sort(rng.choice(50, k, replace=False)), np.sort(rng.choice(50, m, False))
        p, q = rng.random(k), rng.random(m)
        goal = bool(rng.random() < 0.05)
        buffer.append(idx, p / p.sum(), int(rng.integers(8)), float(goal), nxt, q / q.sum(),
                      goal)
    results = []
    for reference in (False, True):
        ac = ActorCritic(50, LearningConfig(actor_rule=rule))
        ac.V[:] = np.linspace(0, 0.5, 50)
        experience_replay(buffer, ac, 5000, seed=7, bound=bound, reference=reference)
        results.append(ac)
    assert np.array_equal(results[0].V, results[1].V)
    assert np.array_equal(results[0].Q, results[1].Q)


def test_prioritized_sweeps_back_from_the_goal_largest_delta_first():
    cells, matrix = isolated(CHAIN, [0, 1, 2, 3])
    goal = cells.centres[3]

    def values(budget, **cfg):
        ac = ActorCritic(4, LearningConfig())
        stats = strategy_replay("prioritized", cells, matrix, ac, goal, budget, **cfg)
        return ac, stats

    # Queue at first: only 2 -> 3 (|delta| = 1, the goal); V elsewhere is 0.
    ac, stats = values(1)
    assert ac.V.tolist() == [0, 0, pytest.approx(0.4), 0] and ac.Q[2, 0] == pytest.approx(0.4)
    # Then 2 -> 3 again (|delta| 0.6 > 0.95 * 0.4 for its re-queued predecessor 1 -> 2) ...
    ac, _ = values(2)
    assert ac.V[2] == pytest.approx(0.64) and ac.V[1] == 0
    # ... then 1 -> 2 (0.95 * 0.64 = 0.608 > 0.36).
    ac, _ = values(3)
    assert ac.V[1] == pytest.approx(0.4 * 0.95 * 0.64) and ac.V[0] == 0
    # Enough events: converged (every |delta| <= theta) before the budget, values
    # decaying by gamma per cell from the goal, every greedy action east.
    ac, stats = values(10_000, priority_threshold=1e-9)
    assert stats.converged and stats.events < 10_000
    np.testing.assert_allclose(ac.V[:3], [0.95 ** 2, 0.95, 1.0], atol=1e-8)
    assert (ac.greedy_actions()[:3] == 0).all()


@pytest.fixture(scope="module")
def random_walk():
    cells, matrix, points = random_walk_matrix(1500)
    return cells, matrix, points[700]


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
@pytest.mark.parametrize("step, bound", [(None, 0.0), (0.08, 0.05)])
def test_prioritized_kernel_equals_reference(random_walk, rule, step, bound):
    cells, matrix, goal = random_walk
    tables = replay_tables(matrix, cells, goal, 1e-4, step)
    results = []
    for reference in (False, True):
        ac = ActorCritic(len(cells), LearningConfig(actor_rule=rule))
        stats = prioritized_sweeping(tables, ac, 400, 1e-6, bound, reference=reference)
        results.append((ac, stats))
    (ka, ks), (ra, rs) = results
    assert ks.events == rs.events == 400
    assert np.array_equal(ka.V, ra.V) and np.array_equal(ka.Q, ra.Q)
    assert (ka.V > 0).sum() > 10  # the sweep spread beyond the goal's neighbours


def test_one_step_transitions_end_one_step_from_the_centre(random_walk):
    cells, matrix, goal = random_walk
    centres = replay_tables(matrix, cells, goal, 1e-4)
    one_step = replay_tables(matrix, cells, goal, 1e-4, step=0.08)
    rows = np.repeat(np.arange(len(cells)), np.diff(centres.row_ptr))
    centre = cells.centre_activations()
    for m in (0, len(rows) // 2, len(rows) - 1):
        i, j, a = rows[m], centres.targets[m], centres.actions[m]
        row = centres.next_row[m]
        lo, hi = centres.next_ptr[row], centres.next_ptr[row + 1]
        assert centres.next_idx[lo:hi].tolist() == centre.indices[
            centre.indptr[j]:centre.indptr[j + 1]].tolist()
        xy = cells.centres[i] + 0.08 * np.array([math.cos(a * math.pi / 4),
                                                 math.sin(a * math.pi / 4)])
        idx, _, p = cells.activations(xy)
        row = one_step.next_row[m]
        lo, hi = one_step.next_ptr[row], one_step.next_ptr[row + 1]
        assert one_step.next_idx[lo:hi].tolist() == idx.tolist()
        np.testing.assert_array_equal(one_step.next_p[lo:hi], p)
    ac = ActorCritic(len(cells), LearningConfig())
    with pytest.raises(ValueError, match="one-step"):
        replay(matrix, cells, ac, goal, 10, ReplayConfig(transition="one-step"), seed=0)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_spends_the_budget_in_events(random_walk, strategy):
    cells, matrix, goal = random_walk
    cfg = ReplayConfig(strategy=strategy, priority_threshold=0.0)
    buffer = new_experience_buffer(cfg)
    assert (buffer is not None) == (strategy == "experience")
    if buffer is not None:
        for a, b in zip(range(0, 60), range(1, 61), strict=True):
            buffer.append(np.array([a]), np.array([1.0]), 0, float(b == 60), np.array([b]),
                          np.array([1.0]), b == 60)
    ac = ActorCritic(len(cells), LearningConfig())
    stats = run_replay(cfg, matrix, buffer, cells, ac, goal, 3000, seed=1, step=0.08)
    assert stats.events == (0 if strategy == "none" else 3000)
    assert (ac.V != 0).any() == (strategy != "none")


@pytest.mark.parametrize("rule", ["td", "policy-gradient"])
def test_actor_bound_clips_replayed_actor_weights(random_walk, rule):
    cells, matrix, goal = random_walk
    cfg = ReplayConfig(actor_bound=0.05, transition="one-step")
    results = []
    for fn in (replay, replay_reference):
        ac = ActorCritic(len(cells), LearningConfig(actor_rule=rule))
        ac.V[:] = np.linspace(0, 0.5, len(cells))
        fn(matrix, cells, ac, goal, 20_000, cfg, 3, step=0.08)
        results.append(ac)
    assert np.array_equal(results[0].V, results[1].V)
    assert np.array_equal(results[0].Q, results[1].Q)
    q = results[0].Q
    assert np.abs(q).max() == 0.05 and (np.abs(q) == 0.05).sum() > 10
    unbounded = ActorCritic(len(cells), LearningConfig(actor_rule=rule))
    unbounded.V[:] = np.linspace(0, 0.5, len(cells))
    replay(matrix, cells, unbounded, goal, 20_000, ReplayConfig(transition="one-step"), 3,
           step=0.08)
    assert np.abs(unbounded.Q).max() > 0.1


def test_footprint_inhibitor_keeps_replay_a_body_width_from_interior_walls_only():
    # A wall tip 0.06 m beside the segment between two centres, and the arena's boundary
    # 0.05 m beside it on the other side: the body (reach 0.07 m + half a 0.01 m wall)
    # loses the pair to the tip, the point robot and the centre-line rule keep it, and
    # the boundary never cuts.
    cells = PlaceCells([[0.0, 0.0], [0.2, 0.0]], [0.12, 0.12], 0.001)
    tip = np.array([[0.1, 0.06, 0.1, 0.3]])
    boundary = np.array([[-0.5, -0.05, 0.5, -0.05]])
    world = SimpleNamespace(map_segments=lambda: np.vstack([boundary, tip]),
                            map_walls=lambda: tip, wall_thickness=0.01)
    kept = {}
    for shape in ("point", "body"):
        for inhibitor in ("centre-line", "footprint"):
            cfg = Config().replace("robot", shape=shape).replace("learning", inhibitor=inhibitor)
            kept[shape, inhibitor] = bool(new_path_matrix(cells, world, cfg).inhibitor.all())
    assert kept == {("point", "centre-line"): True, ("point", "footprint"): True,
                    ("body", "centre-line"): True, ("body", "footprint"): False}
    assert inhibitor_clearance(Config().replace("learning", inhibitor="footprint"), 0.01) == 0.005
    body = Config().replace("robot", shape="body").replace("learning", inhibitor="footprint")
    assert inhibitor_clearance(body, 0.01) == pytest.approx(0.05 + 0.02 + 0.005)
