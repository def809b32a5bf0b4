"""Episodes and trials (pcnav.experiment.trial): the records, the protocol, the seeds."""

import numpy as np
import pytest
from sweep_helpers import write_tiny_experiment

from pcnav.config import load_config
from pcnav.experiment.trial import Session, extra_step_ratio, trial_seed


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    config = write_tiny_experiment(tmp_path_factory.mktemp("tiny"))
    cfg = load_config(config, ["protocol.max_actions=300"])
    session = Session(cfg)
    yield session, cfg.protocol.worlds[0]
    session.close()


def test_extra_step_ratio_by_hand():
    assert extra_step_ratio(32, 32) == 0.0
    assert extra_step_ratio(48, 32) == 0.5
    assert extra_step_ratio(4000, 13) == pytest.approx(306.6923, abs=1e-4)


def test_trial_follows_the_protocol(session):
    session, world = session
    result = session.run_trial(world, 1000, 0)
    optimal = session.optimal_actions(world)
    goal = session.world(world).goal
    assert [e.start for e in result.episodes] == [1, 2, 3, 4]
    assert len(result.replays) == 3  # after episodes 1, 2 and 3 only
    assert all(r["events"] <= 1000 for r in result.replays)
    for e, m in zip(result.episodes, optimal, strict=True):
        assert e.optimal_actions == m and e.actions >= m  # nothing beats the planner
        assert e.extra_step_ratio == pytest.approx(e.actions / m - 1)
        assert e.true_xy.shape == (e.actions + 1, 2) and e.contacts == 0
        np.testing.assert_allclose(e.true_xy, e.odometry_xy)  # kinematic: exact pose
        steps = np.linalg.norm(np.diff(e.true_xy, axis=0), axis=1)
        np.testing.assert_allclose(steps, 0.08, atol=1e-9)
        at_goal = np.linalg.norm(e.true_xy[-1] - goal) < 0.1
        assert e.reached_goal == at_goal and e.capped == (not at_goal)
        assert e.actions <= 300 and (e.actions == 300 or not e.capped)
    # the learner starts every trial from zero and keeps learning across episodes
    values = result.snapshot["value_per_episode"]
    assert values.shape == (4, len(session.cells(world).centres))
    assert not values[0].any() and values[1].any()
    if result.episodes[0].reached_goal:
        np.testing.assert_array_equal(result.snapshot["greedy_per_episode"][1],
                                      result.snapshot["greedy"])


def test_a_trial_reruns_alone_identically_and_seeds_differ(session):
    session, world = session
    first = session.run_trial(world, 1000, 1)
    session.run_trial(world, 0, 2)  # something else in between
    again = session.run_trial(world, 1000, 1)
    for a, b in zip(first.episodes, again.episodes, strict=True):
        assert a.row() | {"seconds": 0} == b.row() | {"seconds": 0}
        np.testing.assert_array_equal(a.true_xy, b.true_xy)
    other = session.run_trial(world, 1000, 3)
    assert [e.actions for e in other.episodes] != [e.actions for e in first.episodes]
    seeds = {trial_seed(0, "tiny", b, t).generate_state(1)[0] for b in (0, 1000) for t in (0, 1)}
    assert len(seeds) == 4
