"""The remedy for robots locked in place after replay: [learning] familiarity (and
[replay] free_actions, the mask replay teaches the actor by).

The lock: two positions one step apart whose preferred free actions lead to each other.
Replay leaves preference gaps far larger than online learning can undo in one episode,
so the robot shuttles between them until the cap. Dividing the preferences by
1 + F(s), F the state's familiarity in the episode, breaks any such cycle.
"""

import numpy as np
import pytest
from sweep_helpers import write_tiny_experiment

from pcnav.config import LearningConfig, RobotConfig, load_config
from pcnav.core.actor_critic import ActorCritic, Familiarity, masked_softmax
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.experiment.trial import Session, run_episode
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import World

ALL_FREE = np.ones(8, dtype=bool)
NORTH, SOUTH = 2, 6


def test_familiarity_by_hand():
    f = Familiarity(3)
    a = (np.array([0, 1]), np.array([0.75, 0.25]))
    b = (np.array([1, 2]), np.array([0.5, 0.5]))
    assert f.visit(*a) == 0.0  # nowhere visited yet
    assert f.visit(*b) == pytest.approx(0.5 * 0.25)
    assert f.visit(*a) == pytest.approx(0.75 * 0.75 + 0.25 * (0.25 + 0.5))
    np.testing.assert_allclose(f.n, [1.5, 1.0, 0.5])


def test_policy_divides_the_preferences_by_one_plus_familiarity():
    ac = ActorCritic(1, LearningConfig(momentum=False))
    ac.Q[0] = [5.0, 1.0, -2.0, 0.0, 3.0, 9.0, 0.5, -1.0]
    one_cell = (np.array([0]), np.array([1.0]))
    mask = np.array([True, False, True, True, True, False, True, True])
    np.testing.assert_array_equal(ac.policy(*one_cell, mask, None, 0.0),
                                  masked_softmax(ac.Q[0], mask))  # 0: the paper's policy
    np.testing.assert_allclose(ac.policy(*one_cell, mask, None, 3.0),
                               masked_softmax(ac.Q[0] / 4.0, mask), rtol=1e-12)
    far = ac.policy(*one_cell, mask, None, 1e9)
    np.testing.assert_allclose(far, mask / mask.sum(), atol=1e-8)  # tends to uniform


@pytest.fixture(scope="module")
def locked():
    """A 0.8 m arena with a wall between the start A = (-0.08, 0) and the goal, place
    cells every 0.08 m, and actor weights as replay leaves them next to such a wall:
    the cells below y = 0.04 prefer north, those above prefer south (gap 20), so A
    prefers the step north to B = (-0.08, 0.08) and B the step back to A."""
    world = World("lock", (-0.4, 0.4, -0.4, 0.4), np.array([[0.0, -0.2, 0.0, 0.2]]),
                  np.array([[-0.08, 0.0]]), np.array([0.25, 0.0]), 0.1, 0.01)
    g = np.linspace(-0.4, 0.4, 11)
    centres = np.stack([a.ravel() for a in np.meshgrid(g, g)], axis=1)
    cells = PlaceCells(centres, np.full(len(centres), 0.16), 0.001)
    near = np.linalg.norm(centres - [-0.08, 0.04], axis=1) < 0.2
    sim = Simulator(world, RobotConfig())
    yield world, cells, near, sim
    sim.close()


def locked_episode(locked, seed, familiarity):
    world, cells, near, sim = locked
    learner = ActorCritic(len(cells), LearningConfig())
    learner.Q[near & (cells.centres[:, 1] < 0.04), NORTH] = 20.0
    learner.Q[near & (cells.centres[:, 1] > 0.04), SOUTH] = 20.0
    learner.V[near] = 0.5  # online TD drains these, but cannot undo the gap
    path_matrix = PathMatrix(cells, world.segments(), 0.12)
    return run_episode(sim, cells, learner, path_matrix, world, world.starts[0], 1000,
                       np.random.default_rng(seed),
                       familiarity=Familiarity(len(cells)) if familiarity else None)


@pytest.mark.parametrize("seed", range(5))
def test_the_two_position_lock_holds_without_familiarity_and_breaks_with_it(locked, seed):
    stuck = locked_episode(locked, seed, familiarity=False)
    assert stuck["capped"] and stuck["actions"] == 1000
    tail = np.round(stuck["true_xy"][-200:], 6)
    assert len(np.unique(tail, axis=0)) == 2  # shuttling between A and B
    freed = locked_episode(locked, seed, familiarity=True)
    assert freed["reached_goal"] and freed["actions"] < 500


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    config = write_tiny_experiment(tmp_path_factory.mktemp("tiny"))
    paper = Session(load_config(config, ["protocol.max_actions=300"]))
    remedy = Session(load_config(config, ["protocol.max_actions=300",
                                          "learning.familiarity=true",
                                          "replay.free_actions=true"]))
    yield paper, remedy, paper.cfg.protocol.worlds[0]
    paper.close()
    remedy.close()


def test_the_remedy_acts_only_once_replay_has_taught_the_actor(sessions):
    paper, remedy, world = sessions
    for trial in range(3):  # RB = 0: the paper's model, draw for draw
        a, b = paper.run_trial(world, 0, trial), remedy.run_trial(world, 0, trial)
        for x, y in zip(a.episodes, b.episodes, strict=True):
            np.testing.assert_array_equal(x.true_xy, y.true_xy)
    changed = False
    for trial in range(3):  # RB > 0: episode 1 (before any replay) is the paper's too
        a, b = paper.run_trial(world, 1000, trial), remedy.run_trial(world, 1000, trial)
        np.testing.assert_array_equal(a.episodes[0].true_xy, b.episodes[0].true_xy)
        changed |= any(x.actions != y.actions for x, y in zip(a.episodes[1:], b.episodes[1:],
                                                               strict=True))
    assert changed  # and the episodes after replay do use it


def test_free_actions_are_the_robots_own_mask_at_each_centre(sessions):
    paper, _, world = sessions
    free = paper.free_actions(world)
    cells = paper.cells(world)
    assert free.shape == (len(cells), 8) and free.dtype == bool
    sim = paper.simulator(world)
    inside = np.flatnonzero((np.abs(cells.centres) < 0.45).all(axis=1))  # not on the boundary
    for i in inside:
        sim.reset(cells.centres[i])
        np.testing.assert_array_equal(free[i], sim.action_mask())
    # tiny.toml's wall runs from (-0.2, -0.1) to (0.2, -0.1): just above it, south is blocked
    above = np.flatnonzero((np.abs(cells.centres[:, 0]) < 0.15)
                           & (cells.centres[:, 1] > -0.1) & (cells.centres[:, 1] < -0.02))
    assert len(above) and not free[above, SOUTH].any()
