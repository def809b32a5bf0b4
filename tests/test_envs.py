"""pcnav/MazeNav-v0: the Gymnasium contract, determinism, the mask, rewards and rendering."""

import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pcnav  # noqa: F401  (registers the environment)
from pcnav.config import RobotConfig, footprint_of
from pcnav.envs.maze_nav import EnvError, MazeNavEnv
from pcnav.errors import PcnavError
from pcnav.sim.planner import optimal_path

REPO = Path(__file__).resolve().parents[1]
M104 = REPO / "worlds" / "M104.toml"
M204 = REPO / "worlds" / "M204.toml"
BODY = RobotConfig(shape="body")


@pytest.fixture
def make():
    """gym.make that closes every environment it made at the end of the test."""
    made = []

    def _make(**kwargs):
        made.append(gym.make("pcnav/MazeNav-v0", **kwargs))
        return made[-1]

    yield _make
    for env in made:
        env.close()


@pytest.mark.parametrize("kwargs", [
    {"world": str(M104), "render_mode": "rgb_array"},
    {"place_cells": True},
    {"world": str(M204), "robot": BODY, "place_cells": True},
])
def test_passes_the_gymnasium_env_checker_without_a_warning(make, kwargs):
    env = make(**kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def rollout(env, seed: int, steps: int) -> list:
    """(obs, reward, terminated, truncated, info) of a masked random policy, resetting at ends."""
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    record = [(obs, info)]
    for _ in range(steps):
        step = env.step(env.action_space.sample(mask=info["action_mask"]))
        record.append(step)
        obs, info = step[0], step[-1]
        if step[2] or step[3]:
            obs, info = env.reset()
            record.append((obs, info))
    return record


def test_the_same_seed_gives_the_same_rollout_and_another_seed_another(make):
    a, b, c = (make(world=str(M104), place_cells=True, max_actions=150) for _ in range(3))
    first, second = rollout(a, 7, 400), rollout(b, 7, 400)
    assert gym.utils.env_checker.data_equivalence(first, second, exact=True)
    assert any(len(s) == 2 for s in first[1:])  # the cap was hit: resets are in the record
    assert not gym.utils.env_checker.data_equivalence(first, rollout(c, 8, 400), exact=True)


def test_dynamic_rollouts_are_deterministic_too(make):
    dynamic = RobotConfig(motion="dynamic", shape="body")
    a, b = (make(world=str(M104), robot=dynamic) for _ in range(2))
    first, second = rollout(a, 11, 40), rollout(b, 11, 40)
    assert gym.utils.env_checker.data_equivalence(first, second, exact=True)


@pytest.mark.parametrize("robot", [RobotConfig(), BODY], ids=["point", "body"])
def test_a_masked_random_policy_never_touches_a_wall_kinematic(make, robot):
    env = make(world=str(M204), robot=robot)
    env.action_space.seed(3)
    obs, info = env.reset(seed=3)
    contacts = blocked = goals = 0
    visited = set()
    for _ in range(5000):
        obs, reward, terminated, truncated, info = env.step(
            env.action_space.sample(mask=info["action_mask"]))
        contacts += info["contacts"]
        blocked += info["blocked"]
        goals += terminated
        visited.add(tuple(np.round(info["true_pose"][:2], 3)))
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            obs, info = env.reset()
    assert (contacts, blocked) == (0, 0)
    # It got somewhere, not stuck in a corner: thousands of places, and the goal (twice
    # with this seed, the step cap being 4000).
    assert goals >= 1 and len(visited) > 1000


def test_a_masked_random_policy_never_touches_a_wall_dynamic(make):
    env = make(world=str(M204), robot=RobotConfig(motion="dynamic", shape="body"))
    env.action_space.seed(5)
    obs, info = env.reset(seed=5, options={"start": 3})
    contacts, moved = 0, 0.0
    for _ in range(250):
        before = info["true_pose"][:2]
        obs, _, terminated, truncated, info = env.step(
            env.action_space.sample(mask=info["action_mask"]))
        contacts += info["contacts"]
        moved = max(moved, float(np.hypot(*(info["true_pose"][:2] - before))))
        assert not (terminated or truncated or info["blocked"])
    assert contacts == 0
    assert moved == pytest.approx(0.08, abs=0.005)  # the wheels really drove


def test_following_the_optimal_path_ends_at_the_goal_with_reward_1(make):
    env = make(world=str(M104), robot=BODY)
    world = env.unwrapped.world
    path = optimal_path(world, world.starts[1], footprint_of(BODY), 0.08)
    obs, info = env.reset(seed=0, options={"start": 2})
    np.testing.assert_allclose(obs, [*world.starts[1], 0.0], atol=1e-6)
    moves = np.diff(path, axis=0)
    actions = np.round(np.arctan2(moves[:, 1], moves[:, 0]) / (np.pi / 4)).astype(int) % 8
    for k, action in enumerate(actions):
        assert info["action_mask"][action] == 1
        obs, reward, terminated, truncated, info = env.step(action)
        np.testing.assert_allclose(obs[:2], path[k + 1], atol=1e-5)
        last = k == len(actions) - 1
        assert (reward, terminated, truncated) == (float(last), last, False)
    assert info["actions"] == len(actions)


def test_the_cap_truncates_without_reward(make):
    env = make(max_actions=5)
    obs, info = env.reset(seed=0, options={"start": 1})
    for k in range(1, 6):
        obs, reward, terminated, truncated, info = env.step(2)  # north, away from the goal
        assert (reward, terminated, truncated) == (0.0, False, k == 5)


def test_a_masked_action_is_not_executed(make):
    env = make()
    obs, info = env.reset(seed=0, options={"start": 1})  # 0.10 m from the east wall
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].shape == (8,)
    assert info["action_mask"][0] == 0
    after, reward, terminated, truncated, info = env.step(0)
    assert info["blocked"] and info["contacts"] == 0 and info["actions"] == 1
    np.testing.assert_array_equal(after, obs)


def test_place_cell_observation_is_the_normalised_activations_at_the_pose(make):
    env = make(place_cells=True)
    obs, info = env.reset(seed=0, options={"start": 3})
    obs, *_ = env.step(1)
    cells = env.unwrapped.cells
    idx, _, p = cells.activations(obs["pose"][:2].astype(float))
    expected = np.zeros(len(cells), dtype=np.float32)
    expected[idx] = p
    np.testing.assert_allclose(obs["place_cells"], expected, rtol=1e-5)
    assert obs["place_cells"].shape == (560,) and obs["place_cells"].sum() == pytest.approx(1.0)


def test_reset_options_choose_the_start_and_swap_the_world(make):
    env = make()
    for k in (1, 2, 3, 4):
        obs, info = env.reset(options={"start": k})
        assert info["start"] == k
        np.testing.assert_allclose(obs[:2], env.unwrapped.world.starts[k - 1])
    assert env.unwrapped.world.name == "M000"
    env.reset(options={"world": str(M204), "start": 1})
    assert env.unwrapped.world.name == "M204"
    drawn = {env.reset(seed=s)[1]["start"] for s in range(20)}
    assert drawn == {1, 2, 3, 4}  # the default start is drawn from the seeded generator
    assert env.unwrapped.world.name == "M204"  # and the world stays


@pytest.mark.parametrize("options, message", [
    ({"start": 0}, "options['start'] 0: must be an integer in 1..4"),
    ({"start": 5}, "options['start'] 5: must be an integer in 1..4"),
    ({"start": 1.0}, "options['start'] 1.0"),
    ({"speed": 2}, "options['speed']: unknown option"),
    ({"world": "nowhere.toml"}, "nowhere.toml: no such file"),
])
def test_bad_reset_options_are_one_line_errors(make, options, message):
    env = make()
    with pytest.raises(PcnavError, match="^" + message.replace("[", r"\[").replace("(", r"\(")):
        env.reset(options=options)


def test_a_world_of_another_arena_is_refused(tmp_path):
    small = tmp_path / "small.toml"
    small.write_text('name = "small"\narena = [-0.5, 0.5, -0.5, 0.5]\ngoal = [0.2, 0.3]\n'
                     'starts = [[0.3, -0.3]]\nwalls = []\n')
    with MazeNavEnv() as env:
        with pytest.raises(EnvError, match="arena"):
            env.reset(options={"world": str(small)})


def test_render_draws_the_top_view(make):
    env = make(world=str(M104), render_mode="rgb_array")
    env.reset(seed=0, options={"start": 4})
    first = env.render()
    assert first.ndim == 3 and first.shape[2] == 3 and first.dtype == np.uint8
    assert first.shape[0] > 200 and first.shape[1] > 200
    env.step(2)
    env.step(2)
    second = env.render()
    assert second.shape == first.shape and (second != first).any()  # the robot moved
    plain = make()
    plain.reset(seed=0)
    assert plain.render() is None  # no render_mode, no picture


def test_close_twice_is_fine_and_anything_after_close_is_an_error():
    env = MazeNavEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.close()
    env.close()
    for call in (env.reset, lambda: env.step(1), env.render, env.action_masks):
        with pytest.raises(EnvError, match=r"MazeNavEnv: \w+\(\) after close\(\)"):
            call()


@pytest.mark.parametrize("order", ["import pcnav; import gymnasium as gym",
                                   "import gymnasium as gym; import pcnav"])
def test_gym_make_works_after_import_pcnav_in_either_order(order):
    code = (f"{order}\nimport sys\nenv = gym.make('pcnav/MazeNav-v0')\n"
            "print(env.spec.max_episode_steps, type(env.unwrapped).__name__)")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["4000", "MazeNavEnv"]


def test_import_pcnav_registers_as_gymnasium_documents_and_works_without_it():
    """``import pcnav`` registers the environment (``gym.register_envs(pcnav)`` only says
    so); without the gym extra it imports all the same, and leaves no import hook."""
    code = ("import sys\nfinders = len(sys.meta_path)\nimport pcnav\n"
            "added = len(sys.meta_path) - finders\nimport gymnasium as gym\n"
            "gym.register_envs(pcnav)\nprint('pcnav/MazeNav-v0' in gym.registry, added)\n"
            "import importlib; sys.modules['gymnasium'] = None; importlib.reload(pcnav)\n"
            "print('without gymnasium')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    (registered, added), without = (line.split() for line in done.stdout.splitlines())
    assert (registered, added, without) == ("True", "0", ["without", "gymnasium"])


def test_the_registration_sets_a_time_limit(make):
    env = make(max_episode_steps=3)
    assert env.spec.max_episode_steps == 3
    env.reset(seed=0, options={"start": 1})
    for k in range(1, 4):
        *_, terminated, truncated, info = env.step(2)  # north, away from the goal
        assert (terminated, truncated) == (False, k == 3)
    assert info["actions"] == 3  # the TimeLimit truncated, the env's own cap is 4000


def test_action_masks_is_the_info_mask_and_a_masked_policy_never_is_blocked(make):
    """The protocol of sb3-contrib's MaskablePPO: through the wrappers of gym.make it
    calls ``get_wrapper_attr("action_masks")()`` for an (n_actions,) 0/1 mask and only
    takes actions where it is 1."""
    env = make(world=str(M104))
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=0, options={"start": 1})
    masks = env.get_wrapper_attr("action_masks")
    assert masks()[0] == 0  # east is blocked at start 1
    for _ in range(300):
        mask = masks()
        assert mask.shape == (env.action_space.n,) and mask.dtype == np.int8
        np.testing.assert_array_equal(mask, info["action_mask"])
        action = int(rng.choice(np.flatnonzero(mask)))
        obs, reward, terminated, truncated, info = env.step(action)
        assert not info["blocked"]
        if terminated or truncated:
            obs, info = env.reset()


@pytest.mark.parametrize("action", [True, False, np.bool_(True), 8, -1, 1.0, "1"])
def test_an_action_that_is_not_an_integer_0_to_7_is_refused(action):
    env = MazeNavEnv()
    env.reset(seed=0)
    with pytest.raises(EnvError, match="must be an integer in 0..7"):
        env.step(action)
    env.close()


def test_stepping_with_no_episode_running_is_an_error():
    env = MazeNavEnv(max_actions=1)
    with pytest.raises(EnvError, match="before the first reset"):
        env.step(1)
    env.reset(seed=0, options={"start": 1})
    *_, truncated, _ = env.step(2)
    assert truncated
    with pytest.raises(EnvError, match="call reset"):
        env.step(2)
    env.reset(seed=0)
    env.step(2)  # a new episode steps again
    env.close()


def _resident_mb() -> float:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * 4096 / 1e6


@pytest.mark.skipif(not Path("/proc/self/statm").is_file(), reason="reads /proc (Linux)")
def test_resets_that_switch_worlds_keep_memory_flat():
    env = MazeNavEnv(world=str(M104))
    worlds = [str(M104), str(M204)]
    for i in range(20):
        env.reset(seed=i, options={"world": worlds[i % 2]})
    before = _resident_mb()
    for i in range(1000):  # reloading the walls each time grew this by ~16 MB
        env.reset(seed=i, options={"world": worlds[i % 2]})
    assert _resident_mb() - before < 2.0
    env.close()


def test_the_readme_example_runs_from_any_folder(tmp_path):
    done = subprocess.run([sys.executable, str(REPO / "examples/random_policy.py")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    actions, outcome, reward = done.stdout.strip().split(", ")
    assert outcome in ("goal reached", "capped")
    assert reward == ("reward 1.0" if outcome == "goal reached" else "reward 0.0")
    assert 0 < int(actions.split()[0]) <= 4000


def test_stepping_after_a_time_limit_of_gym_make_is_an_error(make):
    env = make(max_episode_steps=2)
    env.reset(seed=0, options={"start": 1})
    env.step(2)
    assert env.step(2)[4]["actions"] == 2  # truncated by the TimeLimit
    with pytest.raises(EnvError, match="call reset"):
        env.step(2)
    env.reset(seed=0)
    env.step(2)  # a new episode runs


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"robot": "body"}, "^robot 'body': must be a pcnav.config.RobotConfig"),
    ({"max_actions": 2.5}, "^max_actions 2.5: must be a whole number"),
    ({"max_actions": True}, "^max_actions True: must be a whole number"),
    ({"max_actions": float("nan")}, "^max_actions nan: must be a whole number"),
    ({"max_actions": 0}, "^max_actions 0: must be a whole number >= 1"),
    ({"world": 104}, "^world 104: must be a world file"),
    ({"config": 3}, "^config 3: must be"),
])
def test_misuse_of_the_constructor_is_one_line_naming_the_argument(kwargs, message):
    with pytest.raises(EnvError, match=message) as err:
        MazeNavEnv(**kwargs)
    assert "\n" not in str(err.value)


def test_misuse_of_reset_is_one_line_naming_the_argument():
    env = MazeNavEnv()
    try:
        for kwargs, message in (({"options": [1]}, "^options \\[1\\]: must be a dict"),
                                ({"seed": -1}, "^seed -1: must be a whole number"),
                                ({"seed": 1.5}, "^seed 1.5: must be a whole number")):
            with pytest.raises(EnvError, match=message):
                env.reset(**kwargs)
    finally:
        env.close()


def test_a_bundled_world_is_accepted_by_name(make, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outside the repository
    env = make(world="M104")
    assert env.unwrapped.world.name == "M104"
    env.reset(seed=0, options={"world": "M204"})
    assert env.unwrapped.world.name == "M204"


def test_a_scan_matching_robot_steps_in_the_env_and_is_seeded(make):
    """localization = 'scan_match' in the env: the scanner's generator comes from the
    env's seed, so the same seed gives the same episode, and the pose stays on the robot."""
    robot = RobotConfig(motion="dynamic", shape="body", localization="scan_match",
                        wheel_slip=0.02, encoder_noise=0.02)
    runs = []
    for _ in range(2):
        env = make(robot=robot, max_actions=5)
        obs, info = env.reset(seed=3)
        steps = [obs]
        for _ in range(5):
            obs, _, terminated, truncated, info = env.step(
                int(np.flatnonzero(info["action_mask"])[0]))
            steps.append(obs)
            if terminated or truncated:
                break
        sim = env.unwrapped._sim
        assert np.hypot(*(sim.pose()[:2] - sim.true_pose()[:2])) < 0.01
        runs.append(np.array(steps))
    np.testing.assert_array_equal(runs[0], runs[1])
