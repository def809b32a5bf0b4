"""Odometry noise: off by default and bit-identical then, growing error with the noise
level, seeded determinism (robot, runner, Gymnasium env), kinematic refusal, the sweep."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from test_scene import cluttered_world

from pcnav.config import Config, RobotConfig, load_config
from pcnav.errors import ConfigError, PcnavError
from pcnav.experiment.trial import Session, TrialRun, noise_rng, trial_seed
from pcnav.sim.simulator import Simulator

DYNAMIC = RobotConfig(motion="dynamic", shape="body")
REPO = Path(__file__).resolve().parents[1]
OPEN = cluttered_world(0)
SQUARE = [0, 2, 4, 6] * 8
"""32 actions around a 0.16 m square: a noiseless robot ends where it began."""


def drive(sim, actions, rng=None, xy=(0.0, 0.0)):
    """(len(actions) + 1, 6) true pose | odometry pose after reset and each action."""
    sim.reset(xy, rng=rng)
    poses = [np.concatenate([sim.true_pose(), sim.pose()])]
    for a in actions:
        sim.step(a)
        poses.append(np.concatenate([sim.true_pose(), sim.pose()]))
    return np.array(poses)


def odometry_error(poses):
    """Distance between the true and the odometry position at the end (m)."""
    return float(np.hypot(*(poses[-1, :2] - poses[-1, 3:5])))


def test_noise_is_off_by_default_and_zero_noise_draws_nothing():
    assert (DYNAMIC.wheel_slip, DYNAMIC.encoder_noise) == (0.0, 0.0)
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    with Simulator(OPEN, DYNAMIC) as plain, Simulator(
            OPEN, dataclasses.replace(DYNAMIC, wheel_slip=0.0, encoder_noise=0.0)) as zero:
        assert not plain.noisy
        # Bit-identical: the same trajectory, to the last bit, with or without a generator.
        np.testing.assert_array_equal(drive(plain, SQUARE[:12]), drive(zero, SQUARE[:12], rng))
    assert rng.bit_generator.state == state


@pytest.mark.parametrize("kind", ["wheel_slip", "encoder_noise"])
def test_odometry_error_grows_with_the_noise_level(kind):
    """Mean final odometry error over 4 seeds after 32 actions; measured ~1.8 mm at 0 (the
    physics' own slip), then slip ~18 / ~70 mm and encoder noise ~4 / ~16 mm at 2 % / 10 %."""
    errors = {}
    for level in (0.0, 0.02, 0.10):
        with Simulator(OPEN, dataclasses.replace(DYNAMIC, **{kind: level})) as sim:
            errors[level] = np.mean([odometry_error(drive(sim, SQUARE, np.random.default_rng(s)))
                                     for s in range(4)])
    assert errors[0.0] < 0.004
    assert errors[0.02] > 1.3 * errors[0.0]
    assert errors[0.10] > 2.0 * errors[0.02]
    assert errors[0.10] < 0.5  # lost, but not absurdly: the square is 0.16 m wide


def test_same_seed_same_trajectory_other_seed_another():
    noisy = dataclasses.replace(DYNAMIC, wheel_slip=0.05, encoder_noise=0.05)
    with Simulator(OPEN, noisy) as a, Simulator(OPEN, noisy) as b:
        assert a.noisy
        first = drive(a, SQUARE[:10], np.random.default_rng(3))
        np.testing.assert_array_equal(first, drive(b, SQUARE[:10], np.random.default_rng(3)))
        other = drive(b, SQUARE[:10], np.random.default_rng(4))
        assert np.abs(first - other).max() > 1e-3
        # reset() without a generator keeps the current one: the stream continues.
        a.reset((0.0, 0.0), rng=np.random.default_rng(3))
        a.step(0)
        a.reset((0.0, 0.0))
        a.step(0)
        assert not np.array_equal(a.pose(), first[1, 3:])


def test_a_noisy_robot_needs_a_generator():
    with Simulator(OPEN, dataclasses.replace(DYNAMIC, encoder_noise=0.01)) as sim:
        with pytest.raises(PcnavError, match="noise generator"):
            sim.step(0)


@pytest.mark.parametrize("kind", ["wheel_slip", "encoder_noise"])
def test_the_kinematic_robot_refuses_noise(kind):
    with pytest.raises(ConfigError, match=f"^robot config: robot.{kind}, robot.motion: "
                       "odometry noise needs robot.motion = \"dynamic\""):
        Simulator(OPEN, RobotConfig(shape="body", **{kind: 0.01}))


def test_out_of_range_noise_is_a_config_error():
    with pytest.raises(ConfigError, match="wheel_slip: must be <= 0.25"):
        Config().replace("robot", wheel_slip=0.5)
    with pytest.raises(ConfigError, match="encoder_noise: must be >= 0"):
        Config().replace("robot", encoder_noise=-0.1)


def test_the_trial_noise_stream_is_separate_and_reproducible():
    seq = trial_seed(0, "M204", 0, 3)
    learner_draw = np.random.default_rng(seq).random()
    a, b = noise_rng(seq).random(4), noise_rng(trial_seed(0, "M204", 0, 3)).random(4)
    np.testing.assert_array_equal(a, b)
    assert np.random.default_rng(seq).random() == learner_draw  # untouched
    assert not np.array_equal(a, noise_rng(trial_seed(0, "M204", 0, 4)).random(4))


def test_a_noisy_trial_is_reproducible(tmp_path):
    from sweep_helpers import write_tiny_experiment

    from pcnav.config import load_config

    cfg = load_config(write_tiny_experiment(tmp_path), [
        "robot.motion='dynamic'", "robot.shape='body'", "robot.wheel_slip=0.05",
        "robot.encoder_noise=0.05", "protocol.max_actions=15"])
    world = cfg.protocol.worlds[0]
    runs = []
    for trial in (0, 0, 1):
        session = Session(cfg)
        try:
            result = session.run_trial(world, 0, trial)
        finally:
            session.close()
        runs.append(np.concatenate([np.concatenate([e.true_xy, e.odometry_xy], axis=1)
                                    for e in result.episodes]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0].shape != runs[2].shape or not np.array_equal(runs[0], runs[2])
    assert np.abs(runs[0][:, :2] - runs[0][:, 2:]).max() > 0  # odometry left the true path


def test_a_noisy_environment_is_seeded_by_reset():
    from pcnav.envs.maze_nav import MazeNavEnv

    robot = dataclasses.replace(DYNAMIC, wheel_slip=0.05)
    rollouts = []
    for seed in (1, 1, 2):
        env = MazeNavEnv(robot=robot, max_actions=6)  # the open arena M000
        try:
            obs, info = env.reset(seed=seed, options={"start": 1})
            trace = [obs]
            for _ in range(6):
                action = int(np.flatnonzero(info["action_mask"])[0])
                obs, _, _, _, info = env.step(action)
                trace.append(obs)
            rollouts.append(np.array(trace))
        finally:
            env.close()
    np.testing.assert_array_equal(rollouts[0], rollouts[1])
    assert not np.array_equal(rollouts[0], rollouts[2])
    assert math.isfinite(rollouts[0].sum())


@pytest.mark.parametrize("robot", [RobotConfig(shape="body"), DYNAMIC],
                         ids=["kinematic", "dynamic"])
def test_a_cornered_robot_gets_the_action_with_the_most_room_and_drives_only_that(robot):
    """Off the lattice a dynamic robot can end with no free action (seen on M204 after 637
    noiseless actions, ~5 mm of drift); any robot then gets the heading with the most
    room."""
    from pcnav.sim.world import World

    walls = np.array([[0.95, 1.2, 0.95, 1.5], [0.9, 1.28, 1.1, 1.28]])
    pocket = World("pocket", (-1.1, 1.1, -1.5, 1.5), walls, np.zeros((0, 2)),
                   np.array([0.5, 1.0]), 0.1, 0.01)
    xy = (1.025, 1.355)  # 0.07 m from the east, west and south faces, 0.14 m from the north
    with Simulator(pocket, robot) as sim:
        sim.reset(xy)
        assert np.flatnonzero(sim.action_mask()).tolist() == [2]  # north
        north = sim.free_distances()[2]
        assert north < 0.08 + 0.07  # less room than a step needs
        assert sim.step(2) == 0  # so the robot drives only the room it has
        moved = sim.true_pose()[1] - xy[1]
        assert moved == pytest.approx(north - 0.07, abs=0.005) and moved < 0.08 - 0.005


def test_the_kinematic_body_trial_that_once_ended_cornered_runs_through():
    """Kinematic body robot, M104, RB = 0, trial 34 of experiments/table1_dynamic.toml as it
    then was (the settings below): in episode 2, 0.6 mm from the arena's west wall,
    PyBullet's ray along that wall reported a hit at distance 0, so no action was free and
    the sweep stopped on 'no free action'. The robot now takes the action with the most
    room."""
    cfg = load_config(REPO / "experiments" / "table1_dynamic.toml", [
        'learning.familiarity=false', 'learning.inhibitor="footprint"',
        'replay.free_actions=false', 'replay.bound_rule="clip"', 'robot.side_margin=0.02',
        'robot.motion="kinematic"'])
    run = TrialRun(Session(cfg), str(REPO / "worlds" / "M104.toml"), budget=0, trial=34)
    run.episode(0)
    run.replay()
    record = run.episode(1)
    assert record["contacts"] == 0 and record["actions"] > 0


def test_the_noise_sweep_runs_one_sweep_per_level_and_tabulates_them(tmp_path):
    import csv
    import statistics

    from sweep_helpers import TINY_CONFIG, write_tiny_experiment

    from pcnav.cli.main import main
    from pcnav.experiment.store import ResultStore
    from pcnav.studies.noise_sweep import noise_rows, plot_noise_sweep

    config = TINY_CONFIG.replace("budgets = [0, 1000]", "budgets = [1000]").replace(
        "max_actions = 60", "max_actions = 20").replace(
        'motion = "kinematic"\nshape = "point"',
        'motion = "dynamic"\nshape = "body"\nnoise_levels = [0.0, 0.1]')
    path = write_tiny_experiment(tmp_path, config)
    out = tmp_path / "noise"
    argv = ["noise-sweep", str(path), "--out", str(out), "--workers", "1", "--trials", "1",
            "--no-progress"]
    assert main(argv) == 0
    for level, folder in ((0.0, "noise_0"), (0.1, "noise_10")):
        with ResultStore(out / folder / "results.sqlite") as store:
            robot = store.trial_config("tiny", 1000, 0)["robot"]
            assert (robot["wheel_slip"], robot["encoder_noise"]) == (level, level)
    rows = list(csv.DictReader((out / "odometry_noise.csv").open()))
    assert [(r["level"], r["episodes"]) for r in rows] == [("0.0", "3"), ("0.1", "3")]
    for r, folder in zip(rows, ("noise_0", "noise_10"), strict=True):
        with ResultStore(out / folder / "results.sqlite") as store:
            ratios = [e["extra_step_ratio"] for e in store.episode_rows() if e["episode"] >= 2]
        assert [float(r[f"ratio_{k}"]) for k in ("q1", "median", "q3")] == pytest.approx(
            statistics.quantiles(ratios, n=4, method="inclusive"), abs=1e-12)
    # Noiseless odometry drifts by millimetres; 10 % noise by more.
    assert float(rows[0]["error_median"]) < 0.01
    assert float(rows[1]["error_median"]) > float(rows[0]["error_median"])
    assert "| tiny | 1e3 | odometry | 10 % |" in (out / "odometry_noise.md").read_text()
    fig, axes = plot_noise_sweep(noise_rows(out, [0.0, 0.1]))
    (ratio_line,), (error_line,) = axes[0].get_lines(), axes[1].get_lines()
    assert ratio_line.get_xdata().tolist() == error_line.get_xdata().tolist() == [0.0, 10.0]
    assert ratio_line.get_ydata().tolist() == [float(r["ratio_median"]) for r in rows]
    assert error_line.get_ydata().tolist() == [float(r["error_median"]) for r in rows]
    assert ratio_line.get_label() == "odometry: tiny, RB=1e3"
    assert (out / "odometry_noise.png").read_bytes()[:4] == b"\x89PNG"
    assert main(argv + ["--tables-only"]) == 0  # from the stored results alone
    # With the localizers: the odometry level's folders are reused, the others added, and
    # scan matching holds the pose at 10 % noise, the perfect fix at 0.
    assert main(argv + ["--localization", "odometry", "--localization", "scan_match",
                        "--localization", "true_pose"]) == 0
    rows = list(csv.DictReader((out / "odometry_noise.csv").open()))
    assert [(r["localization"], r["level"]) for r in rows] == [
        (loc, level) for loc in ("odometry", "scan_match", "true_pose") for level in ("0.0", "0.1")]
    by = {(r["localization"], r["level"]): float(r["error_median"]) for r in rows}
    assert by["scan_match", "0.1"] < 0.01 < by["odometry", "0.1"]
    assert by["true_pose", "0.1"] == 0.0
    assert (out / "noise_10_scan_match" / "results.sqlite").is_file()


def test_a_noise_sweep_needs_levels_and_dynamic_motion(tmp_path, capsys):
    from sweep_helpers import write_tiny_experiment

    from pcnav.cli.main import main

    path = write_tiny_experiment(tmp_path)  # kinematic, no levels
    out = str(tmp_path / "o")
    assert main(["noise-sweep", str(path), "--out", out, "--no-progress"]) == 2
    assert "noise_levels: must list" in capsys.readouterr().err
    assert main(["noise-sweep", str(path), "--out", out, "--level", "0.01"]) == 2
    assert "with --level 0.01: robot.noise_levels, robot.motion: odometry noise needs " \
        'robot.motion = "dynamic"' in capsys.readouterr().err
    assert main(["noise-sweep", str(path), "--out", out, "--level", "lots"]) == 2
    assert "--level 'lots': not a number" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
