"""The compiled online step (pcnav.core.online) against its numpy reference: whole
episodes with the same actions and bit-identical V, Q, path matrix and familiarity."""

import dataclasses

import numpy as np
import pytest
from sweep_helpers import stored_tiny_run, without_seconds

from pcnav.config import Config, LearningConfig, RobotConfig
from pcnav.core import numpy_arithmetic
from pcnav.core.actor_critic import ActorCritic, Familiarity
from pcnav.core.experience import ExperienceBuffer
from pcnav.core.online import CompiledStep, ReferenceStep
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.strategies import new_path_matrix
from pcnav.experiment.trial import run_episode
from pcnav.sim.simulator import Simulator
from pcnav.sim.worldgen import generate_world

pytestmark = pytest.mark.skipif(not numpy_arithmetic.available(),
                                reason="numpy's exp, arctan and BLAS not reachable from numba")


def test_the_compiled_step_knows_every_learning_key():
    """A new [learning] key changes the online step: mirror it in CompiledStep (and add a
    case below), then here."""
    known = {"gamma", "alpha_v", "alpha_q", "actor_rule", "momentum", "momentum_same",
             "momentum_adjacent", "momentum_other", "familiarity", "inhibitor"}
    assert {f.name for f in dataclasses.fields(LearningConfig)} == known


def test_numpy_arithmetic_reproduces_numpy():
    rng = np.random.default_rng(3)
    scratch = np.zeros(5, dtype=np.int64)
    for n in range(0, 200, 7):
        x = rng.uniform(-30.0, 5.0, n)
        out = np.empty(n)
        for which, reference in ((numpy_arithmetic.EXP, np.exp),
                                 (numpy_arithmetic.ARCTAN, np.arctan)):
            numpy_arithmetic.ufunc(numpy_arithmetic.ADDRESSES, which, x, out, n, scratch)
            assert np.array_equal(out, reference(x))
        y, q = rng.standard_normal(n), rng.standard_normal((max(n, 1), 8))
        assert numpy_arithmetic.dot(numpy_arithmetic.ADDRESSES, x, y, n) == np.dot(x, y)
        assert numpy_arithmetic.pairwise_sum(x, n) == x.sum()
        product = np.empty(8)
        numpy_arithmetic.vector_matrix(numpy_arithmetic.ADDRESSES, x, q[:n].copy(), n, product)
        assert np.array_equal(product, x @ q[:n])


WORLD = generate_world(8, seed=2)
CASES = {
    "paper": ({}, {}),
    "no momentum": ({"momentum": False}, {}),
    "policy-gradient": ({"actor_rule": "policy-gradient"}, {}),
    "familiarity": ({}, {"familiarity": True}),
    "policy-gradient + familiarity": ({"actor_rule": "policy-gradient", "momentum": False},
                                      {"familiarity": True}),
    "footprint inhibitor, body": ({"inhibitor": "footprint"}, {"shape": "body"}),
    "johnson-redish": ({}, {"rule": "johnson-redish"}),
    "line-of-sight fields": ({}, {"fields": "line_of_sight"}),
}


@pytest.fixture(scope="module")
def simulators():
    sims = {shape: Simulator(WORLD, RobotConfig(shape=shape)) for shape in ("point", "body")}
    yield sims
    for sim in sims.values():
        sim.close()


def episodes(simulators, learning: dict, other: dict, compiled: bool):
    """Three episodes of 400 actions with one learner (V and Q carried over, some learned
    away from zero by hand so the policy is not uniform); returns what they left."""
    shape = other.get("shape", "point")
    cfg = Config().replace("learning", **learning).replace("robot", shape=shape) \
        .replace("place_cells", fields=other.get("fields", "disc"))
    cells = PlaceCells.for_world(cfg.place_cells, WORLD)
    assert cells.line_of_sight == ("fields" in other)
    learner = ActorCritic(len(cells), cfg.learning)
    rng = np.random.default_rng(11)
    learner.Q[:] = rng.normal(0.0, 2.0, learner.Q.shape)
    if other.get("rule") == "johnson-redish":
        path_matrix = PathMatrix(cells, WORLD.segments(), 0.12, rule="johnson-redish",
                                 inhibitor=False)
    else:
        path_matrix = new_path_matrix(cells, WORLD, cfg)
    experience, counts, paths = ExperienceBuffer(5000), [], []
    for start in WORLD.starts[:3]:
        familiarity = Familiarity(len(cells)) if other.get("familiarity") else None
        record = run_episode(simulators[shape], cells, learner, path_matrix, WORLD, start, 400,
                             rng, experience, familiarity=familiarity, compiled=compiled)
        paths.append(record["true_xy"])
        counts.append(None if familiarity is None else familiarity.n)
    return paths, learner, path_matrix, experience, counts


@pytest.mark.parametrize("case", CASES)
def test_compiled_episodes_equal_the_reference(simulators, case):
    learning, other = CASES[case]
    ref = episodes(simulators, learning, other, compiled=False)
    new = episodes(simulators, learning, other, compiled=True)
    for a, b in zip(ref[0], new[0], strict=True):
        assert np.array_equal(a, b)  # the same actions
    assert sum(len(p) for p in ref[0]) > 300
    assert np.array_equal(ref[1].V, new[1].V) and np.array_equal(ref[1].Q, new[1].Q)
    assert np.array_equal(ref[2].values, new[2].values)
    assert (ref[2].values != 0).sum() > 100
    for name in ("s_idx", "s_p", "t_idx", "t_p", "actions", "rewards", "terminal"):
        assert np.array_equal(getattr(ref[3], name), getattr(new[3], name))
    for a, b in zip(ref[4], new[4], strict=True):
        assert (a is None and b is None) or np.array_equal(a, b)


def test_the_steps_agree_step_by_step_off_the_lattice():
    """Random positions (not the robot's lattice), states with no active cell included."""
    cfg = LearningConfig(actor_rule="policy-gradient")
    cells = PlaceCells.uniform(Config().place_cells, WORLD.arena)
    pair = []
    for step_class in (ReferenceStep, CompiledStep):
        learner = ActorCritic(len(cells), cfg)
        learner.Q[:] = np.random.default_rng(1).normal(0.0, 1.0, learner.Q.shape)
        pm = PathMatrix(cells, WORLD.segments(), 0.3)
        step = step_class(cells, learner, pm, Familiarity(len(cells)))
        draws = np.random.default_rng(2)
        xy = np.array([0.0, 0.0])
        step.start(xy)
        actions, previous = [], None
        for _ in range(300):
            mask = draws.random(8) < 0.7
            mask[draws.integers(8)] = True
            actions.append(step.act(draws, mask, previous))
            xy = np.clip(xy + draws.uniform(-0.1, 0.1, 2), [-1.3, -1.7], [1.3, 1.7])
            step.learn(actions[-1], xy, bool(draws.random() < 0.05))
            previous = actions[-1]
        pair.append((actions, learner.V, learner.Q, pm.values))
    (a0, v0, q0, c0), (a1, v1, q1, c1) = pair
    assert a0 == a1 and len(set(a0)) == 8
    assert np.array_equal(v0, v1) and np.array_equal(q0, q1) and np.array_equal(c0, c1)


def test_a_step_too_long_for_the_path_matrix_is_refused_alike():
    cells = PlaceCells.uniform(Config().place_cells, WORLD.arena)
    messages = []
    for step_class in (ReferenceStep, CompiledStep):
        step = step_class(cells, ActorCritic(len(cells), LearningConfig()),
                          PathMatrix(cells, WORLD.segments(), 0.08))
        step.start([0.0, 0.0])
        step.act(np.random.default_rng(0), np.ones(8, dtype=bool), None)
        with pytest.raises(ValueError, match="the step is too long") as err:
            step.learn(0, [0.5, 0.0], False)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


def test_pcnav_run_stores_the_same_episodes_compiled_or_not(tmp_path, monkeypatch):
    compiled = without_seconds(stored_tiny_run(tmp_path / "compiled") / "episodes.csv")
    monkeypatch.setattr(numpy_arithmetic, "available", lambda: False)
    reference = without_seconds(stored_tiny_run(tmp_path / "reference") / "episodes.csv")
    assert compiled == reference and len(compiled) > 10
