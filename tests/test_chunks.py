"""Replay kernels run in chunks (so that a signal can stop a long phase between two):
any chunk size gives the same events, V and Q bit for bit, as one call."""

import numpy as np
import pytest
from scripted import random_walk_matrix

from pcnav.config import LearningConfig
from pcnav.core.actor_critic import ActorCritic
from pcnav.core.chunks import chunks
from pcnav.core.experience import ExperienceBuffer, experience_replay
from pcnav.core.prioritized import prioritized_sweeping
from pcnav.core.replay import replay_tables

SIZES = [1, 7, 1000, 10**9]  # 10**9: the whole budget in one call


def test_chunks_cover_the_budget_in_order():
    assert list(chunks(10, 4)) == [4, 4, 2]
    assert list(chunks(0, 4)) == [] and list(chunks(3, 10**9)) == [3]


@pytest.fixture(scope="module")
def random_walk():
    cells, matrix, points = random_walk_matrix(1500)
    return cells, matrix, points[700]


def learners(n, runs):
    """Fresh, identical learners (V a ramp, so that every TD error differs)."""
    out = []
    for _ in range(runs):
        ac = ActorCritic(n, LearningConfig(actor_rule="policy-gradient"))
        ac.V[:] = np.linspace(0, 0.5, n)
        out.append(ac)
    return out


def same(learners_and_stats):
    (first, first_stats), *others = learners_and_stats
    for ac, stats in others:
        assert np.array_equal(ac.V, first.V) and np.array_equal(ac.Q, first.Q)
        assert (stats.events, stats.converged) == (first_stats.events, first_stats.converged)


@pytest.mark.parametrize("budget", [3000, 40])
def test_prioritized_sweeping_in_chunks(random_walk, budget):
    cells, matrix, goal = random_walk
    tables = replay_tables(matrix, cells, goal, 1e-4)
    acs = learners(len(cells), len(SIZES))
    same([(ac, prioritized_sweeping(tables, ac, budget, 1e-3, 0.05, chunk=size))
          for ac, size in zip(acs, SIZES, strict=True)])


def test_experience_replay_in_chunks():
    rng = np.random.default_rng(3)
    buffer = ExperienceBuffer(300)
    for _ in range(300):
        idx = np.sort(rng.choice(50, 5, replace=False))
        p = rng.random(5)
        buffer.append(idx, p / p.sum(), int(rng.integers(8)), 0.0, idx, p / p.sum(), False)
    acs = learners(50, len(SIZES))
    same([(ac, experience_replay(buffer, ac, 5000, seed=4, bound=0.05, chunk=size))
          for ac, size in zip(acs, SIZES, strict=True)])


@pytest.mark.parametrize("transition", ["centres", "one-step"])
def test_path_matrix_replay_in_chunks_is_the_reference_stream(random_walk, transition):
    from pcnav.config import ReplayConfig
    from pcnav.core.replay import replay, replay_reference

    cells, matrix, goal = random_walk
    cfg = ReplayConfig(transition=transition, actor_bound=0.05, max_sequence_events=30)
    acs = learners(len(cells), len(SIZES) + 1)
    runs = [(ac, replay(matrix, cells, ac, goal, 20_000, cfg, seed=5, step=0.08, chunk=size))
            for ac, size in zip(acs, SIZES, strict=False)]
    runs.append((acs[-1], replay_reference(matrix, cells, acs[-1], goal, 20_000, cfg, seed=5,
                                           step=0.08)))
    same(runs)
    assert all(stats.events == 20_000 and stats.ends == runs[0][1].ends
               and stats.sequences == runs[0][1].sequences for _, stats in runs)
    assert runs[0][1].sequences > 500  # chunks of 1 event: one call per sequence
