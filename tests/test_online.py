"""The compiled online step (pcnav.core.online) against its numpy reference and its
Python twin: whole episodes with the same actions, and V, Q, path matrix and
familiarity equal to rounding (bit for bit to the twin)."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from sweep_helpers import stored_tiny_run, without_seconds

from pcnav.config import Config, LearningConfig, RobotConfig
from pcnav.core.actor_critic import ActorCritic, Familiarity
from pcnav.core.arithmetic import dot_at, fma, matvec_at, pairwise_sum
from pcnav.core.experience import ExperienceBuffer
from pcnav.core.online import CompiledStep, ReferenceStep
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.core.strategies import new_path_matrix
from pcnav.experiment import trial
from pcnav.experiment.trial import run_episode
from pcnav.sim.simulator import Simulator
from pcnav.sim.worldgen import generate_world


def assert_close(reference: np.ndarray, compiled: np.ndarray) -> None:
    """Equal to rounding: relative 1e-12 of the largest entry."""
    scale = float(np.abs(reference).max(initial=0.0))
    np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-12 * scale)


def test_the_compiled_step_knows_every_learning_key():
    """A new [learning] key changes the online step: mirror it in CompiledStep (and add a
    case below), then here."""
    known = {"gamma", "alpha_v", "alpha_q", "actor_rule", "momentum", "momentum_same",
             "momentum_adjacent", "momentum_other", "familiarity", "inhibitor"}
    assert {f.name for f in dataclasses.fields(LearningConfig)} == known


@numba.njit
def _compiled_fma(a, b, c):
    return fma(a, b, c)


def test_fma_rounds_once():
    # 0.1 is 3602879701896397 * 2^-55, so 0.1 * 10 - 1 is exactly 2^-54; unfused it is 0
    assert 0.1 * 10.0 - 1.0 == 0.0
    assert fma(0.1, 10.0, -1.0) == _compiled_fma(0.1, 10.0, -1.0) == 2.0 ** -54


def test_the_sums_run_in_the_blas_kernels_order():
    """Hand-computed: 1e16 + 1 rounds to 1e16, so the order shows in the result."""
    x = np.ones(17)
    values = np.ones(17)
    values[0], values[2] = 1e16, -1e16
    at = np.arange(17)
    # ddot: lanes 0 and 2 meet first (1e16 - 1e16 = 0), 14 more ones in the block, then 1
    assert dot_at(x, values, at, 17) == 15.0  # one after the other: 14.0
    assert dot_at(x, values[::-1].copy(), at[::-1].copy(), 17) == 15.0  # values[at[k]]
    # dgemv: (1e16 * 1 + -1e16 * 1 fused) + (1 + 1), then the fifth row
    matrix = np.ones((5, 8))
    matrix[0, 3], matrix[2, 3] = 1e16, -1e16
    out = np.empty(8)
    matvec_at(x, matrix, at[:5], 5, out)
    assert out.tolist() == [5.0, 5.0, 5.0, 3.0, 5.0, 5.0, 5.0, 5.0]  # one after the other: 2.0
    matvec_at(x, matrix, at, 0, out)
    assert not out.any()


def test_the_sums_agree_with_numpy():
    rng = np.random.default_rng(3)
    for n in range(0, 200, 7):
        x = rng.uniform(-30.0, 5.0, n)
        values, matrix = rng.standard_normal(300), rng.standard_normal((300, 8))
        at = rng.choice(300, n, replace=False)
        assert pairwise_sum(x, n) == x.sum()  # numpy's own pairwise sum: no BLAS, no SIMD
        assert_close(np.array([x @ values[at]]), np.array([dot_at(x, values, at, n)]))
        out = np.empty(8)
        matvec_at(x, matrix, at, n, out)
        assert_close(x @ matrix[at], out)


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
        assert np.array_equal(a, b)  # the same actions, so the same path
    assert sum(len(p) for p in ref[0]) > 300
    assert_close(ref[1].V, new[1].V)
    assert_close(ref[1].Q, new[1].Q)
    assert_close(ref[2].values, new[2].values)
    assert (ref[2].values != 0).sum() > 100
    for name in ("s_idx", "t_idx", "actions", "rewards", "terminal"):
        assert np.array_equal(getattr(ref[3], name), getattr(new[3], name))
    for name in ("s_p", "t_p"):
        assert_close(getattr(ref[3], name), getattr(new[3], name))
    for a, b in zip(ref[4], new[4], strict=True):
        assert (a is None and b is None) or (assert_close(a, b) is None)


def off_lattice_steps(step_class) -> dict:
    """300 steps at random positions (not the robot's lattice), states with no active
    cell included, with the policy-gradient actor and familiarity; what they left."""
    cfg = LearningConfig(actor_rule="policy-gradient")
    cells = PlaceCells.uniform(Config().place_cells, WORLD.arena)
    learner = ActorCritic(len(cells), cfg)
    learner.Q[:] = np.random.default_rng(1).normal(0.0, 1.0, learner.Q.shape)
    pm = PathMatrix(cells, WORLD.segments(), 0.3)
    familiarity = Familiarity(len(cells))
    step = step_class(cells, learner, pm, familiarity)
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
    return {"actions": np.array(actions), "V": learner.V, "Q": learner.Q, "values": pm.values,
            "familiarity": familiarity.n}


def test_the_steps_agree_step_by_step_off_the_lattice():
    reference, compiled = off_lattice_steps(ReferenceStep), off_lattice_steps(CompiledStep)
    assert np.array_equal(reference["actions"], compiled["actions"])
    assert len(set(reference["actions"])) == 8
    for name in ("V", "Q", "values", "familiarity"):
        assert_close(reference[name], compiled[name])


def test_the_compiled_step_equals_its_python_twin(tmp_path):
    """The same kernels run as plain Python (NUMBA_DISABLE_JIT=1) give the same bits."""
    out = tmp_path / "twin.npz"
    script = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
              "import numpy as np, test_online as t; "
              f"np.savez({str(out)!r}, **t.off_lattice_steps(t.CompiledStep))")
    subprocess.run([sys.executable, "-c", script], check=True,
                   env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    twin, compiled = np.load(out), off_lattice_steps(CompiledStep)
    for name, value in compiled.items():
        assert np.array_equal(twin[name], value), name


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
    monkeypatch.setattr(trial, "CompiledStep", ReferenceStep)
    reference = without_seconds(stored_tiny_run(tmp_path / "reference") / "episodes.csv")
    assert compiled == reference and len(compiled) > 10
